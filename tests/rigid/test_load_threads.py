"""cmrobot.load from several threads at once gives each thread the robot it asked for
(Xacro keeps global state while it runs: the library serialises it)."""

from __future__ import annotations

import concurrent.futures

import numpy as np

import cmrobot
from cmrobot.rigid import template


def test_concurrent_first_loads_give_the_right_robots():
    template.model_template.cache_clear()  # first loads: the threads race to run Xacro
    requests = [(c, {"motor4_mass_kg": 3.0 + k}) for k in range(3) for c in "ABCD"]
    with concurrent.futures.ThreadPoolExecutor(max_workers=8) as pool:
        robots = list(pool.map(lambda item: cmrobot.load(item[0], **item[1]), requests))
    for (config, params), robot in zip(requests, robots):
        alone = cmrobot.load(config, **params)
        assert robot.config == config and robot.model.nq == alone.model.nq
        for a, b in zip(robot.model.inertias, alone.model.inertias):
            np.testing.assert_array_equal(a.matrix(), b.matrix())  # the same numbers: no cross-talk


def test_a_copy_shares_the_model_but_solves_on_its_own():
    robot = cmrobot.load("D", motor3_mass_kg=12.0)
    twin = robot.copy()
    assert twin.model is robot.model and twin.params == robot.params and twin.urdf == robot.urdf
    assert twin.data is not robot.data and twin.solver is not robot.solver
    robot.solve(np.radians([0.0, 20.0, 60.0, 0.0]), host=True)  # leaves nothing behind
    twin_pose = twin.solve(np.radians([0.0, 5.0, 30.0, 0.0]), host=True)
    alone = robot.solve(np.radians([0.0, 5.0, 30.0, 0.0]), host=True)
    np.testing.assert_array_equal(twin_pose.q, alone.q)  # both from the same cold start: the same bits
