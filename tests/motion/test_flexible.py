"""A13's flexible response to a move: the modal solution against Newmark on the full beam
model, rest stays rest, the settling time against the samples, payload and bad input."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import InputError
from cmrobot.motion import Trajectory, point_to_point
from cmrobot.motion.flexible import flexible_response, newmark_reference
from cmrobot.rigid.payload import Payload

START, END = np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30])


@functools.cache
def _robot(config: str, mass_kg: float | None = 20.0):
    return cmrobot.load(config, payload=None if mass_kg is None else Payload(mass_kg, box_m=(0.4, 0.3, 0.25)))


@functools.cache
def _move(config: str):
    return point_to_point(_robot(config), START, END, host=True)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_modal_response_is_newmark_on_the_full_beam_model(config):
    """Same loads, 30 modes integrated exactly vs Newmark (average acceleration, 8 sub-steps
    per 1 ms sample) on every DOF of the beam model: within 1 % of the peak (the issue's bar;
    measured 3e-5 to 8e-5: modal truncation of the quasi-static part and Newmark's period
    error)."""
    response = flexible_response(_robot(config), _move(config), residual_s=1.0)
    reference = newmark_reference(response)
    peak = np.abs(reference).max()
    assert peak > 1e-4  # a real response: 0.1 mm and more
    np.testing.assert_allclose(response.deflection_m, reference, rtol=0, atol=0.01 * peak)


def test_rest_stays_rest():
    """No motion: the structure starts in static equilibrium under gravity and stays there;
    the deflection from the sag is round-off of ~1e-3 m sags (1e-12 m)."""
    robot = _robot("D")
    theta = robot.workspace.from_host(START)
    t = np.arange(200) * 1e-3
    still = Trajectory("D", t, np.tile(theta, (t.size, 1)), np.zeros((t.size, 4)), np.zeros((t.size, 4)))
    response = flexible_response(robot, still, residual_s=0.1)
    np.testing.assert_allclose(response.deflection_m, 0.0, atol=1e-12)
    assert response.settle_s == 0.0


def test_the_settling_time_bounds_the_sampled_residual_and_a_box_rings_longer():
    empty = flexible_response(_robot("D", None), point_to_point(_robot("D", None), START, END, host=True), residual_s=3.0)
    loaded = flexible_response(_robot("D"), _move("D"), residual_s=3.0)
    for r in (empty, loaded):
        after = r.t_s >= r.move_end_s  # from the last sample of the move on
        norm = np.linalg.norm(r.deflection_m[after], axis=1)
        settled = r.t_s[after] >= r.move_end_s + r.settle_s
        assert np.all(norm[settled] <= r.tolerance_m)  # the envelope is an upper bound
        np.testing.assert_allclose(norm.max(), r.peak_residual_m, rtol=1e-12)
    # with the box this move rings beyond 0.1 mm (empty it stays within ~0.05 mm)
    assert loaded.peak_residual_m > max(loaded.tolerance_m, 2 * empty.peak_residual_m) and loaded.settle_s > 0
    assert loaded.frequencies_hz[0] < 0.9 * empty.frequencies_hz[0]  # 20 kg lowers the first mode by > 10 %


@pytest.mark.parametrize(("kwargs", "named"), [
    ({"n_modes": 0}, "n_modes = 0 must be an integer in [1, 200]"),
    ({"tolerance_m": -1.0}, "tolerance_m = -1.0 m must be finite and > 0"),
    ({"residual_s": 100.0}, "residual_s = 100.0 s must be in [0, 30] s"),
])
def test_bad_flexible_input_names_the_value(kwargs, named):
    with pytest.raises(InputError) as info:
        flexible_response(_robot("D"), _move("D"), **kwargs)
    assert named in str(info.value)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_nodal_loads_add_up_to_the_mechanism_momentum_rate(config):
    """At the last sample (where the structure's axes are the world's) the loads on all nodes
    add up to m g - d/dt(linear momentum), the latter from Pinocchio's centre-of-mass
    acceleration of the closed-loop motion (an independent path to the same number). The
    members' consistent mass gives the exact resultant of an affine acceleration field and
    the lumped bodies are exact: round-off, 1e-9 of ~1e3 N."""
    import pinocchio as pin

    from cmrobot.motion import LoopKinematics
    from cmrobot.motion.flexible import move_loads

    robot = cmrobot.load(config, payload=Payload(20.0, box_m=(0.4, 0.3, 0.25), offset_m=(0.05, 0.02, -0.2)))
    move = point_to_point(robot, START, END, host=True)
    moving_kg = sum(robot.model.inertias[j].mass for j in range(1, robot.model.njoints))
    for k in (150, 300, 600):
        part = Trajectory(config, move.t_s[:k], move.theta_rad[:k], move.theta_dot_rad_s[:k], move.theta_ddot_rad_s2[:k])
        load, _ = move_loads(robot, part).loads_full()
        resultant = load[:, -1].reshape(-1, 6)[:, :3].sum(axis=0)
        pose = robot.solve(part.theta_rad[-1])
        loops = LoopKinematics(robot)
        G, P = loops.tangent(pose.q)
        v = G @ part.theta_dot_rad_s[-1]
        a = G @ part.theta_ddot_rad_s2[-1] + loops.drift(pose.q, v, P)
        data = robot.model.createData()
        pin.centerOfMass(robot.model, data, pose.q, v, a)
        expected = moving_kg * robot.model.gravity.linear - data.mass[0] * data.acom[0]
        assert np.abs(data.mass[0] * data.acom[0]).max() > 50.0  # the arm is accelerating
        np.testing.assert_allclose(resultant, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
