"""close_sequence_placed: the configurations of close_sequence, bit for bit, with every body's
world placement at each of them (those the closure was verified with, reused by the batched
inertia), checked against Pinocchio's forward kinematics -- for ideal parallelograms (every pose
closed by the predictor) and for a non-ideal loop (Newton closes poses between the runs)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import cmrobot
from cmrobot.rigid.closure import close_sequence, close_sequence_placed

#: Pinocchio and the batched kinematics compose the same rotations in another order: the
#: placements agree to round-off on unit rotations and ~1 m positions (1e-12 allows ~20 ulp x 18 joints).
PLACEMENT_ATOL = 1e-12


def host_poses(robot, n: int, seed: int) -> np.ndarray:
    ws = robot.workspace
    return ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * np.random.default_rng(seed).random((n, 4))


def check_placements(robot, sweep, every: int) -> None:
    model, data = robot.model, robot.model.createData()
    assert sweep.rotation.shape == (model.njoints, len(sweep.q), 3, 3)
    assert sweep.origin.shape == (model.njoints, len(sweep.q), 3)
    for k in range(0, len(sweep.q), every):
        pin.forwardKinematics(model, data, sweep.q[k])
        np.testing.assert_allclose(sweep.rotation[:, k], [p.rotation for p in data.oMi], rtol=0, atol=PLACEMENT_ATOL)
        np.testing.assert_allclose(sweep.origin[:, k], [p.translation for p in data.oMi], rtol=0, atol=PLACEMENT_ATOL)


@pytest.mark.parametrize("config", ["A", "D"])
def test_ideal_loops_the_same_configurations_and_their_placements(config):
    robot = cmrobot.load(config)
    thetas = robot.workspace.from_host(host_poses(robot, 300, seed=5))
    qs, worst = close_sequence(robot.solver, thetas)
    sweep = close_sequence_placed(robot.solver, thetas)
    assert np.array_equal(sweep.q, qs) and sweep.worst_gap_m == worst
    assert worst <= robot.solver.tol_m
    check_placements(robot, sweep, every=23)


def test_non_ideal_loop_newton_poses_get_their_placements_too():
    """The lengthened levelling rod of tests/rigid/test_closure.py: the predictor is not exact,
    so poses are closed by Newton between verified runs; their placements are computed anew."""
    robot = cmrobot.load("A", lev_rod1_length_m=0.44, big_arm_length_m=0.42, leveling_crank_m=0.22)
    solver = robot.solver
    thetas = robot.workspace.from_host(host_poses(robot, 40, seed=8))
    first = solver.solve(thetas[0])
    predicted = solver.predict_many(thetas[1:], first.state)
    assert np.any(solver.gaps(predicted) > solver.tol_m)  # this sweep does need Newton
    qs, worst = close_sequence(solver, thetas)
    sweep = close_sequence_placed(solver, thetas)
    assert np.array_equal(sweep.q, qs) and sweep.worst_gap_m == worst
    check_placements(robot, sweep, every=1)
