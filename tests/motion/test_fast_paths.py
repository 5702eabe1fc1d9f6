"""The fast evaluations of the torques against the per-sample Pinocchio reference: the
batched numpy dynamics on any motion, the path interpolation on straight moves."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import InputError
from cmrobot.motion import closed_loop_torques, point_to_point
from cmrobot.motion.batch_dynamics import check_against_pinocchio

from .conftest import loaded_robot

CONFIGS = list(cmrobot.CONFIGURATIONS)
START, END = np.radians([0, 0, 30, -20]), np.radians([-120, 35, 20, 60])


@pytest.mark.parametrize("config", CONFIGS)
def test_the_batched_newton_euler_is_pinocchios_rnea(config):
    """Random states (not closed: the tree's RNEA alone); round-off of ~1e2 N m sums, 1e-10 N m."""
    robot = loaded_robot(config)
    rng = np.random.default_rng(7)
    q = rng.uniform(-3, 3, size=(20, robot.model.nq))
    assert check_against_pinocchio(robot, q, rng.normal(size=q.shape), rng.normal(size=q.shape)) < 1e-10


@pytest.mark.parametrize("config", CONFIGS)
def test_batch_and_path_torques_are_the_pinocchio_torques(config):
    """A time-synchronised move (not straight: batch) and a phase-synchronised one (straight:
    path), at 100 Hz so that the reference stays cheap. Tolerance 1e-9 of the peak torque:
    the batch is the same arithmetic in another order (1e-13 measured); the path
    interpolation converges geometrically (33 Chebyshev points: ~1e-13 measured, and its
    own error estimate below 1e-9 of the peak)."""
    robot = loaded_robot(config)
    timed = point_to_point(robot, START, END, host=True, rate_hz=100.0, synchronization="time")
    phased = point_to_point(robot, START, END, host=True, rate_hz=100.0)
    for move, fast in ((timed, "batch"), (phased, "path")):
        reference = closed_loop_torques(robot, move, method="pinocchio")
        result = closed_loop_torques(robot, move)
        assert result.method == fast
        peak = np.abs(reference.torque_nm).max()
        np.testing.assert_allclose(result.torque_nm, reference.torque_nm, rtol=0, atol=1e-9 * peak)
        assert result.error_estimate_nm <= 1e-9 * peak


def test_path_needs_a_straight_motion_and_results_depend_on_the_inputs_only():
    robot = loaded_robot("D")
    timed = point_to_point(robot, START, END, host=True, rate_hz=100.0, synchronization="time")
    with pytest.raises(InputError, match="straight line"):
        closed_loop_torques(robot, timed, method="path")
    with pytest.raises(InputError, match="auto, path, batch, pinocchio"):
        closed_loop_torques(robot, timed, method="fast")
    phased = point_to_point(robot, START, END, host=True, rate_hz=100.0)
    first = closed_loop_torques(robot, phased).torque_nm
    closed_loop_torques(robot, timed)  # another motion in between
    np.testing.assert_array_equal(closed_loop_torques(robot, phased).torque_nm, first)
