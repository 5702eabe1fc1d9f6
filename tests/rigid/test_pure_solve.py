"""``Robot.solve`` is a function of its arguments: no state is left between calls, so the
answers do not depend on what was solved before, in which order, after which failure, or in
which thread; a warm start is passed explicitly (``guess=pose``).

Every comparison here is bit for bit (``assert_array_equal``): the same arguments run the
same IEEE operations, so anything short of identity is state leaking between calls."""

from __future__ import annotations

import concurrent.futures

import numpy as np
import pytest

import cmrobot

N_POSES = 400
N_THREADS = 8


def _broken_rod_robot():
    """A levelling rod of A longer than its parallelogram side by 0.9 of the crank: the loop
    closes only for the lower big-arm angles of the workspace (the upper ones raise ClosureError)."""
    p = cmrobot.resolve_params()
    return cmrobot.load("A", lev_rod1_length_m=p["big_arm_length_m"] + 0.9 * p["leveling_crank_m"])


def _mixed_requests(robot, n: int, seed: int) -> list[dict]:
    """Seeded random poses inside the workspace, every other one given as motor angles,
    every fifth continuing from a fixed neighbouring pose (a warm start), and every
    seventh outside the workspace (a WorkspaceError)."""
    rng = np.random.default_rng(seed)
    ws = robot.workspace
    hosts = ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * rng.random((n, 4))
    anchor = robot.solve(0.5 * (ws.host_lower_rad + ws.host_upper_rad), host=True)
    requests = []
    for k, host in enumerate(hosts):
        if k % 7 == 3:
            host = host.copy()
            host[2] = ws.host_upper_rad[2] + 0.2  # past the forearm limit
        as_host = k % 2 == 0
        requests.append({"theta_rad": host if as_host else ws.from_host(host), "host": as_host,
                         "guess": anchor if k % 5 == 1 else None})
    return requests


def _answer(robot, request: dict):
    """What a caller gets: the closed configuration and the end point (or the error's type)."""
    try:
        pose = robot.solve(request["theta_rad"], host=request["host"], guess=request["guess"])
    except cmrobot.CMRobotError as exc:
        return type(exc).__name__
    position, yaw = robot.end_effector(pose)
    return pose.q, position, yaw, pose.residual_m, pose.iterations


def _assert_same(a, b):
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_threads_sharing_one_robot_answer_as_a_serial_loop_does():
    robot = cmrobot.load("D")
    requests = _mixed_requests(robot, N_POSES, seed=20261222)
    serial = [_answer(robot, r) for r in requests]
    assert sum(isinstance(a, str) for a in serial) == len(range(3, N_POSES, 7))  # the outside ones, and only they
    with concurrent.futures.ThreadPoolExecutor(max_workers=N_THREADS) as pool:
        threaded = list(pool.map(lambda r: _answer(robot, r), requests))
    for a, b in zip(serial, threaded):
        _assert_same(a, b)


def test_the_order_of_the_solves_does_not_matter():
    robot = cmrobot.load("C")
    requests = _mixed_requests(robot, 60, seed=7)
    first = [_answer(robot, r) for r in requests]
    order = np.random.default_rng(8).permutation(len(requests))
    shuffled = {int(k): _answer(robot, requests[k]) for k in order}
    backwards = [_answer(robot, r) for r in requests[::-1]][::-1]
    for k, a in enumerate(first):
        _assert_same(a, shuffled[k])
        _assert_same(a, backwards[k])


def test_a_failed_solve_leaves_nothing_behind():
    """A pose whose loop cannot close (ClosureError), a pose outside the workspace
    (WorkspaceError) or a non-finite one (InputError) in between changes no later answer."""
    robot = _broken_rod_robot()
    ws = robot.workspace
    low = [0.0, ws.host_lower_rad[1] + 0.01, 0.5 * (ws.host_lower_rad[2] + ws.host_upper_rad[2]), 0.0]
    other = [0.3, ws.host_lower_rad[1] + 0.05, ws.host_lower_rad[2] + 0.1, 0.2]
    high = [0.0, ws.host_upper_rad[1] - 0.01, ws.host_upper_rad[2] - 0.01, 0.0]  # the rod is too long here
    alone = robot.solve(low, host=True)
    robot.solve(other, host=True)
    with pytest.raises(cmrobot.ClosureError):
        robot.solve(high, host=True)
    after_closure_error = robot.solve(low, host=True)
    with pytest.raises(cmrobot.WorkspaceError):
        robot.solve([0.0, 2.0, 0.5, 0.0], host=True)
    with pytest.raises(cmrobot.InputError):
        robot.solve([0.0, np.nan, 0.5, 0.0], host=True, check_workspace=False)
    after_the_others = robot.solve(low, host=True)
    for pose in (after_closure_error, after_the_others):
        np.testing.assert_array_equal(pose.q, alone.q)
        assert (pose.residual_m, pose.iterations) == (alone.residual_m, alone.iterations)


def test_a_warm_start_is_explicit_and_depends_on_its_guess_only():
    """``guess=pose`` continues from that pose, whatever was solved in between; a sweep
    continuing pose to pose gives the same bits run twice, and closes its poses."""
    robot = cmrobot.load("D")
    grid = robot.workspace.grid(9)
    order = grid.serpentine()

    def sweep():
        pose, qs = None, []
        for i, j in order:
            pose = robot.solve(grid.theta_rad[i, j], guess=pose)
            qs.append(pose.q)
            robot.solve(grid.theta_rad[0, 0] * 0.5 + grid.theta_rad[i, j] * 0.5)  # unrelated work in between
        return np.array(qs), pose

    first, last = sweep()
    again, _ = sweep()
    np.testing.assert_array_equal(first, again)
    assert last.is_closed()
    target = grid.theta_rad[order[0]]
    np.testing.assert_array_equal(robot.solve(target, guess=last).q, robot.solve(target, guess=last.state).q)
    # a configuration vector as the guess: closed at its own angles, then continued from
    np.testing.assert_array_equal(robot.solve(target, guess=last.q).q, robot.solve(target, guess=last.q.copy()).q)


def test_a_guess_of_another_model_is_refused():
    pose = cmrobot.load("A").solve([0.0, 0.2, 0.7, 0.0])
    with pytest.raises(cmrobot.InputError, match="another model"):
        cmrobot.load("D").solve([0.0, 0.2, 0.7, 0.0], guess=pose.state)


def test_threads_sharing_a_robot_whose_solves_fail_answer_as_a_serial_loop_does():
    """8 threads, 400 poses of the broken-rod robot over its whole workspace: the upper ones
    cannot close (ClosureError) and fail in between the others on every thread; every
    answer, failure or pose, is the serial loop's, bit for bit."""
    robot = _broken_rod_robot()
    ws = robot.workspace
    rng = np.random.default_rng(20261223)
    hosts = ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * rng.random((N_POSES, 4))
    requests = [{"theta_rad": host, "host": True, "guess": None} for host in hosts]
    serial = [_answer(robot, r) for r in requests]
    failed = sum(a == "ClosureError" for a in serial)
    assert 0 < failed < N_POSES  # failures and poses mixed
    with concurrent.futures.ThreadPoolExecutor(max_workers=N_THREADS) as pool:
        threaded = list(pool.map(lambda r: _answer(robot, r), requests))
    for a, b in zip(serial, threaded):
        _assert_same(a, b)
