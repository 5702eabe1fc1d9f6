"""inertia_batch against the single-pose composite_inertia where the sweep needs Newton between
its verified runs (a non-ideal loop: the placements of those poses are computed anew, not
reused), and with poses outside the workspace among the others."""

from __future__ import annotations

import numpy as np

import cmrobot
from cmrobot.inertia.batch import inertia_batch
from cmrobot.inertia.composite import composite_inertia


def test_non_ideal_loop_every_pose_is_the_single_pose_answer():
    robot = cmrobot.load("A", lev_rod1_length_m=0.44, big_arm_length_m=0.42, leveling_crank_m=0.22)
    ws = robot.workspace
    hosts = ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * np.random.default_rng(4).random((30, 4))
    hosts[7, 2] = ws.host_upper_rad[2] + 0.3  # outside: named, NaN, the others answered
    batch = inertia_batch(robot, hosts, host=True, about_point_m=(0.1, 0.0, 0.2))
    assert [index for index, _ in batch.errors] == [7]
    assert np.all(np.isnan(batch.inertia_tensor_kgm2[7])) and np.all(np.isnan(batch.com_m[7]))
    for k in (0, 3, 8, 15, 29):
        single = composite_inertia(robot, theta_rad=hosts[k], host=True, about_point_m=(0.1, 0.0, 0.2))
        # both closed to the closure tolerance (1e-10 m on ~0.2-1 m links) from different starts
        # (the sweep's neighbour, the cold start): the tensors agree to ~1e-10 relative; 1e-9 allowed
        scale = np.abs(single.inertia_tensor_kgm2).max()
        np.testing.assert_allclose(batch.inertia_tensor_kgm2[k], single.inertia_tensor_kgm2, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(batch.com_m[k], single.com_m, rtol=0, atol=1e-10)
    assert batch.closure_residual_m <= robot.solver.tol_m


def test_the_vectorised_sum_over_bodies_is_pinocchios_crba_to_round_off():
    """At the same closed configurations the batch's R I R^T + parallel-axis sum (principal axes,
    the placements of the closure pass) equals Pinocchio's composite rigid-body inertia, pose by
    pose (the fallback of a model that is not all revolute): 1e-13 relative allows ~500 ulp on a
    sum over 18 bodies; measured ~3e-16."""
    from cmrobot.inertia.batch import _com, _inertia_about, _spatial_inertias
    from cmrobot.inertia.composite import fixed_inertia
    from cmrobot.inertia.maps import _tensor_about
    from cmrobot.rigid.closure import close_sequence_placed

    robot = cmrobot.load("D")
    ws = robot.workspace
    hosts = ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * np.random.default_rng(6).random((200, 4))
    sweep = close_sequence_placed(robot.solver, ws.from_host(hosts))
    point = np.array([0.1, -0.2, 0.3])
    mass, com, tensor = _inertia_about(robot, sweep.q, point, True, (sweep.rotation, sweep.origin))
    spatial = _spatial_inertias(robot, sweep.q) + fixed_inertia(robot).matrix()
    expected = _tensor_about(spatial, point)
    np.testing.assert_allclose(tensor, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    np.testing.assert_allclose(com, _com(spatial), rtol=0, atol=1e-13)
    np.testing.assert_allclose(mass, spatial[0, 0, 0], rtol=1e-14)
