"""The robot cache: robots rebuilt from (configuration, parameters, tolerance), one object
per key shared by threads, bounded LRU, checked against the caller's URDF digest; the
same cache serves the library (robot_for), the map workers and the service."""

from __future__ import annotations

import concurrent.futures
import threading

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import ModelError
from cmrobot.rigid import cache, loader
from cmrobot.rigid.cache import ROBOTS, RobotCache, params_digest, robot_for, robot_key, urdf_sha256


def test_the_cached_robot_is_the_model_load_builds():
    reference = cmrobot.load("B", motor3_mass_kg=7.5)
    first = robot_for("B", {"motor3_mass_kg": 7.5})
    assert robot_for("B", {"motor3_mass_kg": 7.5}) is first  # built once
    assert first.urdf == reference.urdf and first.params == reference.params
    assert robot_for("B", reference.params, expect_sha256=urdf_sha256(reference)).urdf == reference.urdf
    assert robot_for("B", {"motor3_mass_kg": 8.0}) is not first


def test_another_model_than_the_callers_is_refused():
    other = cmrobot.load("A", motor2_mass_kg=9.0)
    with pytest.raises(ModelError, match="install the same cmrobot version on every worker"):
        robot_for("A", expect_sha256=urdf_sha256(other))


def test_threads_share_one_robot_per_key():
    """The robot keeps no state between calls: a thread asking for it gets the same object."""
    mine = robot_for("C")
    theirs = []
    thread = threading.Thread(target=lambda: theirs.append(robot_for("C")))
    thread.start()
    thread.join()
    assert theirs[0] is mine


def test_keys_follow_what_changes_the_model():
    """A changed parameter, configuration or tolerance is another robot; 3 and 3.0, and the
    order of the parameters, are the same one."""
    local = RobotCache(size=8)
    base = local.get("A", {"motor4_mass_kg": 3.0, "motor3_mass_kg": 6.0})
    assert local.get("A", {"motor3_mass_kg": 6.0, "motor4_mass_kg": 3}) is base
    changed = local.get("A", {"motor4_mass_kg": 3.0, "motor3_mass_kg": 6.5})
    assert changed is not base and changed.params["motor3_mass_kg"] == 6.5
    assert local.get("B", {"motor4_mass_kg": 3.0, "motor3_mass_kg": 6.0}).config == "B"
    looser = local.get("A", {"motor4_mass_kg": 3.0, "motor3_mass_kg": 6.0}, tol_m=1e-9)
    assert looser is not base and looser.solver.tol_m == 1e-9
    assert len(local.keys()) == 4
    assert robot_key("A", {"x": 1}) == robot_key("A", {"x": 1.0}) != robot_key("A", {"x": 1.0 + 1e-15})
    assert params_digest({}) == params_digest(None)


def test_concurrent_gets_build_one_robot_per_key_within_the_bound(monkeypatch):
    """16 threads asking 300 times for 3 keys: one build per key, every thread gets that
    object, and the cache never holds more than its bound."""
    builds = []
    lock = threading.Lock()
    real_load = loader.load

    def counting_load(config, **kwargs):
        with lock:
            builds.append((config, kwargs.get("motor4_mass_kg")))
        return real_load(config, **kwargs)

    monkeypatch.setattr(cache, "load", counting_load)
    local = RobotCache(size=3)
    masses = (3.0, 3.25, 3.5)
    seen_sizes = []

    def ask(k: int):
        robot = local.get("A", {"motor4_mass_kg": masses[k % 3]})
        seen_sizes.append(len(local.keys()))
        return k % 3, robot

    with concurrent.futures.ThreadPoolExecutor(max_workers=16) as pool:
        answers = list(pool.map(ask, range(300)))
    assert sorted(builds) == [("A", m) for m in masses]  # one build per key, however many asked at once
    for k in range(3):
        objects = {id(robot) for key, robot in answers if key == k}
        assert len(objects) == 1
    assert max(seen_sizes) <= 3
    # more keys than room: the bound holds and every answer is the robot of its own key
    many = [3.0 + 0.125 * k for k in range(6)]
    with concurrent.futures.ThreadPoolExecutor(max_workers=16) as pool:
        answers = list(pool.map(lambda k: (many[k % 6], local.get("A", {"motor4_mass_kg": many[k % 6]})), range(120)))
    assert all(robot.params["motor4_mass_kg"] == mass for mass, robot in answers)
    assert len(local.keys()) == 3


def test_the_least_recently_used_robot_is_dropped():
    local = RobotCache(size=2)
    a = local.get("A", {"motor4_mass_kg": 3.0})
    b = local.get("A", {"motor4_mass_kg": 3.5})
    assert local.get("A", {"motor4_mass_kg": 3.0}) is a  # used again: now the most recent
    local.get("A", {"motor4_mass_kg": 4.0})  # drops 3.5, the least recent
    assert len(local.keys()) == 2
    assert local.loaded("A", {"motor4_mass_kg": 3.0}) and not local.loaded("A", {"motor4_mass_kg": 3.5})
    assert local.get("A", {"motor4_mass_kg": 3.0}) is a
    assert local.get("A", {"motor4_mass_kg": 3.5}) is not b  # rebuilt


def test_a_load_that_fails_is_not_kept():
    local = RobotCache(size=2)
    with pytest.raises(cmrobot.ParameterError):
        local.get("A", {"no_such_parameter_m": 1.0})
    assert local.keys() == []


def test_derived_objects_are_built_once_per_robot_key_and_options():
    local = RobotCache(size=2, derived_size=2)
    robot = local.get("A")
    calls = []

    def build(tag):
        calls.append(tag)
        return object()

    first = local.derived(robot, "thing", (1, 2.0), lambda: build("x"))
    assert local.derived(cmrobot.load("A"), "thing", (1, 2.0), lambda: build("y")) is first  # the same key
    assert local.derived(robot, "thing", (1, 3.0), lambda: build("z")) is not first  # other options
    assert calls == ["x", "z"]
    local.derived(robot, "other", (), lambda: build("w"))  # drops (thing, (1, 2.0)), the least recent
    assert len(local.derived_keys()) == 2
    assert local.derived(robot, "thing", (1, 2.0), lambda: build("v")) is not first
    with pytest.raises(cmrobot.InputError, match="hashable"):
        local.derived(robot, "thing", ([1],), object)


def test_parameters_must_be_plain_numbers():
    with pytest.raises(cmrobot.ParameterError, match="must map names to numbers"):
        robot_for("A", {"motor4_mass_kg": [3.0]})
    with pytest.raises(cmrobot.InputError, match="size"):
        RobotCache(size=0)


def test_the_process_cache_is_what_robot_for_uses():
    robot = robot_for("D", {"motor4_mass_kg": 3.75})
    assert ROBOTS.loaded("D", {"motor4_mass_kg": 3.75})
    assert ROBOTS.get("D", {"motor4_mass_kg": 3.75}) is robot
    np.testing.assert_array_equal(robot.solve([0.0, 0.2, 0.7, 0.0]).q, cmrobot.load("D", motor4_mass_kg=3.75).solve([0.0, 0.2, 0.7, 0.0]).q)


def test_a_robot_asked_under_another_section_mesh_is_another_robot():
    """Its beam model is built on first use and kept with it: a robot of the default mesh must
    not be handed out inside a coarser ``section_mesh`` block (nor the other way round)."""
    from cmrobot.fem.section_solver import section_mesh

    fine = robot_for("D", {"big_arm_h_m": 0.1})
    with section_mesh(100):
        coarse = robot_for("D", {"big_arm_h_m": 0.1})
        assert coarse is not fine and robot_for("D", {"big_arm_h_m": 0.1}) is coarse
    assert robot_for("D", {"big_arm_h_m": 0.1}) is fine
