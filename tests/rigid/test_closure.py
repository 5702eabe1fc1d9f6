"""Closed-loop kinematics over the whole workspace: the paper's relations (eq. 1-4) hold,
agreement with an analytic reduction of the ideal parallelograms, non-ideal loops
against an independent circle-intersection solution, and Pinocchio's own constraint
models as a second residual/Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import cmrobot
import cmrobot.rigid.workspace

TOL_M = 1e-10


def host_samples(n: int = 40, seed: int = 20261213) -> np.ndarray:
    """Random host angles [rad] inside the workspace (own seeded generator), plus the four corners."""
    lim = np.radians(cmrobot.rigid.workspace.PAPER_HOST_LIMITS_DEG)
    rng = np.random.default_rng(seed)
    random = lim[:, 0] + rng.random((n, 4)) * (lim[:, 1] - lim[:, 0])
    corners = np.array([[0.0, a, b, 0.0] for a in lim[1] for b in lim[2]])
    return np.vstack([random, corners])


def angle(v, yaw: float) -> float:
    """Angle [rad] of a vector to the horizontal in the arm plane at base yaw ``yaw``."""
    forward = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    return float(np.arctan2(v[2], v @ forward))


def parallel(u, v) -> float:
    """|sin| of the angle between two vectors (0 when parallel)."""
    return float(np.linalg.norm(np.cross(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v)))


def test_loops_close_over_a_workspace_grid(any_robot):
    grid = any_robot.workspace.grid(21, kind="host", theta1_rad=0.3, theta4_rad=0.2)
    worst = 0.0
    for i, j in grid.serpentine():
        pose = any_robot.solve(grid.theta_rad[i, j])
        worst = max(worst, pose.residual_m)
    assert worst <= TOL_M


def test_paper_relations_hold_everywhere(any_robot):
    """Eq. (1)-(4): equal lengths, parallel members, vertical members, A12A13 horizontal."""
    p = any_robot.params
    for host in host_samples():
        pose = any_robot.solve(host, host=True)
        P = any_robot.frame_positions(pose)
        d = lambda a, b, P=P: np.linalg.norm(P[b] - P[a])  # noqa: E731
        v = lambda a, b, P=P: P[b] - P[a]  # noqa: E731
        # eq. (1)
        np.testing.assert_allclose(d("A2", "A3"), d("A4", "A7"), atol=1e-9)
        np.testing.assert_allclose(d("A2", "A4"), d("A3", "A7"), atol=1e-9)
        np.testing.assert_allclose(d("A6", "A9"), d("A8", "A10"), atol=1e-9)
        np.testing.assert_allclose(d("A9", "A12"), d("A10", "A11"), atol=1e-9)
        for a, b in (("A2", "A3"), ("A4", "A7"), ("A9", "A10"), ("A12", "A11")):
            np.testing.assert_allclose(v(a, b)[:2], 0.0, atol=1e-9, err_msg=f"{a}{b} not vertical")  # phi = pi/2
        np.testing.assert_allclose(v("A12", "A13")[2], 0.0, atol=1e-9)  # end member horizontal
        assert parallel(v("A6", "A9"), v("A8", "A10")) < 1e-9  # phi2 = phi3
        assert parallel(v("A9", "A12"), v("A10", "A11")) < 1e-9  # phi5 = phi7
        np.testing.assert_allclose(angle(v("A6", "A9"), host[0]), host[1] + np.radians(p["big_arm_zero_deg"]), atol=1e-9)
        np.testing.assert_allclose(
            angle(v("A9", "A12"), host[0]), host[1] + host[2] + np.radians(p["big_arm_zero_deg"] + p["elbow_zero_deg"]), atol=1e-9
        )
        if any_robot.config in "BCD":  # eq. (2)
            np.testing.assert_allclose(d("B1", "B3"), d("A6", "A9") + p["b_pivot_offset_m"], atol=1e-9)
            np.testing.assert_allclose(d("B1", "B2"), d("A9", "B3"), atol=1e-9)
            assert parallel(v("B1", "B3"), v("A6", "A9")) < 1e-9  # phi9 = phi2
            assert parallel(v("B2", "B1"), v("A9", "B3")) < 1e-9  # phi8: crank follows the forearm lever
        if any_robot.config in "CD":  # eq. (3), on the big arm's tail A6A5 (see docs/mechanism.md)
            np.testing.assert_allclose(d("A5", "A6"), d("C1", "C2"), atol=1e-9)
            np.testing.assert_allclose(d("C2", "A5"), d("C1", "A6"), atol=1e-9)
            assert parallel(v("C1", "C2"), v("A6", "A9")) < 1e-9  # phi12 = phi2
            assert parallel(v("C2", "A5"), v("C1", "A6")) < 1e-9
            np.testing.assert_allclose(v("C2", "A5")[:2], 0.0, atol=1e-9)  # the coupler stays vertical
        if any_robot.config == "D":  # eq. (4)
            np.testing.assert_allclose(d("D1", "D2"), d("I", "D3"), atol=1e-9)
            np.testing.assert_allclose(d("D1", "D2"), d("J", "D4"), atol=1e-9)
            np.testing.assert_allclose(d("D2", "D3"), d("A6", "A9"), atol=1e-9)
            np.testing.assert_allclose(d("H", "D4"), d("A9", "A12"), atol=1e-9)
            assert parallel(v("D1", "D2"), v("I", "D3")) < 1e-9
            assert parallel(v("I", "H"), v("J", "D4")) < 1e-9


def test_same_host_angles_put_A13_at_the_same_place(robots):
    for host in host_samples(25):
        ends = {c: cmrobot.forward_kinematics(r, host, host=True) for c, r in robots.items()}
        for c in "BCD":
            np.testing.assert_allclose(ends[c].position_m, ends["A"].position_m, atol=1e-9)
            np.testing.assert_allclose(ends[c].yaw_rad, ends["A"].yaw_rad, atol=1e-9)
        wrapped = np.angle(np.exp(1j * (ends["A"].yaw_rad - host[0] - host[3])))
        np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)


def analytic_q(robot, host) -> dict[str, float]:
    """Passive angles of the ideal parallelograms by hand: every member keeps its
    zero-pose direction plus the rotation of the member it is parallel to."""
    t1, t2, t3, t4 = host
    fa = t2 + t3  # absolute rotation of the forearm from the zero pose
    ratio = robot.params["d_bevel_ratio"]
    q = {
        "J_yaw": t1, "J_shoulder": t2, "J_elbow": t3, "J_lev_rod1": t2, "J_elbow_plate": -t2,
        "J_lev_rod2": fa, "J_wrist": -fa, "J_gripper": t4,
        "J_b_crank": fa, "J_b_rod": t2 - fa, "J_c_crank": t2, "J_c_rod": -t2,
        "J_d_crank1": t4 / ratio, "J_d_rod1": t2 - t4 / ratio, "J_d_idler": t4 / ratio - t2,
        "J_d_rod2": fa - t4 / ratio, "J_d_crank3": t4 / ratio - fa,
    }
    return {name: value for name, value in q.items() if robot.model.existJointName(name)}


def test_agrees_with_the_analytic_reduction_of_ideal_parallelograms(any_robot):
    for host in host_samples(20):
        pose = any_robot.solve(host, host=True)
        solved = any_robot.joint_values(pose)
        expected = analytic_q(any_robot, host)
        assert set(expected) == set(solved)
        for name, value in expected.items():
            np.testing.assert_allclose(solved[name], value, atol=1e-9, err_msg=name)


def circle_intersections(c1, r1, c2, r2):
    """The two intersections of circles (c1, r1), (c2, r2) in a plane (2-vectors)."""
    d = np.linalg.norm(c2 - c1)
    a = (r1**2 - r2**2 + d**2) / (2 * d)
    h = np.sqrt(r1**2 - a**2)
    mid = c1 + a * (c2 - c1) / d
    perp = np.array([-(c2 - c1)[1], (c2 - c1)[0]]) / d
    return mid + h * perp, mid - h * perp


@pytest.mark.parametrize("delta_m", [0.01, -0.02, 0.05])
def test_non_ideal_leveling_rod_matches_circle_intersection(delta_m):
    """A user lengthening rod A8A10: the solver gives the true four-bar solution. The arm is
    set here (0.42 m, crank 0.22 m): a four-bar that stays assemblable over the whole
    workspace with the rod 2-5 cm off (a 0.1 m crank would not allow +5 cm)."""
    geometry = {"big_arm_length_m": 0.42, "leveling_crank_m": 0.22}
    length = geometry["big_arm_length_m"] + delta_m
    robot = cmrobot.load("A", lev_rod1_length_m=length, **geometry)
    for host in host_samples(8):
        pose = robot.solve(host, host=True)
        assert pose.residual_m <= TOL_M
        yaw = host[0]
        R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        full = robot.frame_positions(pose)
        plane = {k: np.array([(R.T @ v[:2])[1], v[2]]) for k, v in full.items()}
        candidates = circle_intersections(plane["A3"], length, plane["A9"], robot.params["leveling_crank_m"])
        # the assembly branch is the one with A10 above the elbow
        expected = max(candidates, key=lambda c: c[1])
        np.testing.assert_allclose(plane["A10"], expected, atol=1e-9)
        # non-ideal: the plate is no longer vertical, unlike the mimic/ideal answer
        assert abs(plane["A10"][0] - plane["A9"][0]) > 1e-4


def test_non_ideal_chain_B_offset_pivot():
    """B2 moved off the shoulder axis (the paper's L_A6B1 != 0 read as a real offset)."""
    robot = cmrobot.load("B", b_pivot_offset_m=0.05)
    p = robot.params
    for host in host_samples(8):
        theta = robot.workspace.from_host(host)
        pose = robot.solve(theta)
        full = robot.frame_positions(pose)
        yaw = theta[0]
        R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        plane = {k: np.array([(R.T @ v[:2])[1], v[2]]) for k, v in full.items()}
        candidates = circle_intersections(plane["B1"], p["b_rod_length_m"], plane["A9"], p["b_crank_length_m"])
        got = plane["B3"]
        assert min(np.linalg.norm(c - got) for c in candidates) < 1e-9


def test_pinocchio_constraint_models_agree(any_robot):
    """Pinocchio's PointAnchor residuals vanish at our solution, and its constraint
    Jacobian has the same null space (the admissible motions) as ours."""
    model, data = any_robot.model, any_robot.model.createData()
    datas = [cm.createData() for cm in any_robot.constraint_models]
    for host in host_samples(6):
        pose = any_robot.solve(host, host=True)
        pin.forwardKinematics(model, data, pose.q)
        pin.computeJointJacobians(model, data, pose.q)
        for cm, cd in zip(any_robot.constraint_models, datas):
            cm.calc(model, data, cd)
            np.testing.assert_allclose(cd.constraint_position_error, 0.0, atol=1e-9)
        jac_pin = pin.getConstraintsJacobian(model, data, any_robot.constraint_models, datas)
        ours = any_robot.solver.jacobian(pose.q)
        _, s, vt = np.linalg.svd(ours)
        rank = int((s > 1e-9 * s[0]).sum())
        null = vt[rank:].T
        np.testing.assert_allclose(jac_pin @ null, 0.0, atol=1e-9)
        assert null.shape[1] == 4  # four actuated DOF remain


def test_closure_jacobian_matches_finite_differences(any_robot):
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = rng.uniform(-0.5, 0.5, any_robot.model.nq)
        jac = any_robot.solver.jacobian(q)
        eps = 1e-7
        fd = np.column_stack(
            [(any_robot.solver.residual(q + eps * e) - any_robot.solver.residual(q - eps * e)) / (2 * eps) for e in np.eye(len(q))]
        )
        np.testing.assert_allclose(jac, fd, atol=1e-7)


def test_loops_that_cannot_close_raise_closure_error():
    robot = cmrobot.load("A", lev_rod1_length_m=2.5)
    with pytest.raises(cmrobot.ClosureError) as info:
        robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]), host=True)
    assert info.value.residual_m > 1e-3
    assert len(info.value.theta_rad) == 4
    assert "1.0e-10" in str(info.value)


def test_continuation_is_independent_of_the_path(any_robot):
    """A pose reached by a long sweep equals the same pose solved cold (to the joint-angle
    accuracy a 1e-10 m gap implies on 0.1 m cranks)."""
    grid = any_robot.workspace.grid(15)
    last = None
    for i, j in grid.serpentine():
        last = any_robot.solve(grid.theta_rad[i, j], guess=last)  # each pose continues from the one before
    cold = any_robot.solve(last.theta_rad)
    np.testing.assert_allclose(last.q, cold.q, atol=2e-9)


def test_vectorised_frame_positions_match_pinocchio(any_robot):
    from cmrobot.rigid.batch import BatchFramePositions

    model = any_robot.model
    frames = [model.getFrameId(n) for n in any_robot.point_names()]
    batch = BatchFramePositions(model, frames)
    assert batch.supported
    qs = np.random.default_rng(12).uniform(-np.pi, np.pi, (25, model.nq))
    positions = batch.positions(qs)
    data = model.createData()
    for q, got in zip(qs, positions):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(got, [data.oMf[f].translation for f in frames], atol=1e-12)
    # every body's world placement too (move_response's kinematics)
    rotations, origins = batch.placements(qs)
    for q, rot, org in zip(qs[:5], rotations, origins):
        pin.forwardKinematics(model, data, q)
        np.testing.assert_allclose(rot, [p.rotation for p in data.oMi], atol=1e-12)
        np.testing.assert_allclose(org, [p.translation for p in data.oMi], atol=1e-12)
    # the vectorised closure gaps equal the per-pose Pinocchio ones
    gaps = any_robot.solver.gaps(qs)
    np.testing.assert_allclose(gaps, [any_robot.solver.gap(q) for q in qs], rtol=1e-9, atol=1e-15)


def test_solve_near_does_not_depend_on_the_order_of_the_sweep(robots):
    """Closing each pose from one reference pose (not from its neighbour) gives the same
    configuration, bit for bit, whatever order the poses come in; the result is closed (to
    the tolerance) and agrees with a Newton solve (1e-9 rad: both closed to 1e-10 m on links
    of ~0.5 m)."""
    robot = robots["D"]
    solver = robot.solver
    rng = np.random.default_rng(11)
    box = robot.workspace.host_lower_rad, robot.workspace.host_upper_rad
    hosts = box[0] + (box[1] - box[0]) * rng.random((6, 4))
    thetas = robot.workspace.from_host(hosts)
    reference = solver.solve(thetas[0])
    forward = [solver.solve_near(t, reference).q for t in thetas]
    backward = [solver.solve_near(t, reference).q for t in thetas[::-1]][::-1]
    for a, b, theta in zip(forward, backward, thetas):
        assert np.array_equal(a, b)
        assert solver.gap(a) <= solver.tol_m
        np.testing.assert_allclose(a, robot.solve(theta, check_workspace=False).q, atol=1e-9)
    with pytest.raises(cmrobot.InputError, match="solved pose"):
        solver.solve_near(thetas[0], thetas[0])
