"""toppra straight segments of A13: on the line, at rest at both ends, within the speed,
acceleration and torque limits, and time-optimal (some limit is reached)."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import InputError, KinematicsError
from cmrobot.motion import closed_loop_torques, drive_limits
from cmrobot.motion.cartesian import cartesian_segment
from cmrobot.rigid.payload import Payload

GUESS = np.radians([0.0, 15.0, 45.0, 0.0])


@pytest.fixture(scope="module")
def lowering():
    robot = cmrobot.load("D", payload=Payload(20.0, box_m=(0.4, 0.3, 0.25)))
    start = cmrobot.forward_kinematics(robot, GUESS, host=True).position_m
    end = start + np.array([0.0, 0.0, -0.10])
    return robot, start, end, cartesian_segment(robot, start, end, host_guess_rad=GUESS)


def test_a13_follows_the_straight_line_from_rest_to_rest(lowering):
    """Between the IK waypoints (every 5 mm) the motor path is a cubic spline: A13 leaves the
    line by ~2 um (measured); 20 um allowed. Ends exact (IK to 1e-9 m)."""
    robot, start, end, move = lowering
    u = (end - start) / np.linalg.norm(end - start)
    for k in range(0, move.n_samples, 10):
        e = cmrobot.forward_kinematics(robot, move.theta_rad[k]).position_m - start
        assert np.linalg.norm(e - (e @ u) * u) < 2e-5
    np.testing.assert_allclose(cmrobot.forward_kinematics(robot, move.theta_rad[-1]).position_m, end, atol=1e-8)
    np.testing.assert_allclose(move.theta_dot_rad_s[[0, -1]], 0.0, atol=1e-9)


def test_the_segment_keeps_the_limits_and_reaches_one(lowering):
    """toppra enforces the limits at its grid points (collocation): between them the sampled
    motion may exceed them by its discretisation error, here 1 % at most."""
    robot, _, _, move = lowering
    limits = drive_limits(robot.params)
    speed = np.abs(move.theta_dot_rad_s).max(axis=0) / limits.joint_max_speed_rad_s
    accel = np.abs(move.theta_ddot_rad_s2).max(axis=0) / limits.max_accel_rad_s2
    torques = closed_loop_torques(robot, move)
    shaft = torques.torque_nm + limits.rotor_inertia_kgm2 * limits.reducer_ratio**2 * move.theta_ddot_rad_s2
    torque = np.abs(shaft).max(axis=0) / limits.joint_peak_torque_nm
    assert speed.max() <= 1.01 and accel.max() <= 1.01 and torque.max() <= 1.01
    assert max(speed.max(), accel.max(), torque.max()) >= 0.99  # time-optimal: a limit is active


def test_bad_segments_are_refused():
    robot = cmrobot.load("D")
    start = cmrobot.forward_kinematics(robot, GUESS, host=True).position_m
    with pytest.raises(InputError, match="must be finite and distinct"):
        cartesian_segment(robot, start, start)
    with pytest.raises(InputError, match=r"waypoints = 2 must be an integer in \[3, 1000\]"):
        cartesian_segment(robot, start, start + [0, 0, -0.05], waypoints=2)
    with pytest.raises((KinematicsError, cmrobot.WorkspaceError)):
        cartesian_segment(robot, start, start + [0.0, 0.0, 0.5], host_guess_rad=GUESS)  # far above the workspace
