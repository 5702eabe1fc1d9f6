"""robot_for: robots rebuilt from (configuration, parameters), cached per thread, checked
against the caller's URDF digest."""

from __future__ import annotations

import threading

import pytest

import cmrobot
from cmrobot.errors import ModelError
from cmrobot.rigid import cache
from cmrobot.rigid.cache import robot_for, urdf_sha256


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


def test_each_thread_has_its_own_robot():
    mine = robot_for("C")
    theirs = []
    thread = threading.Thread(target=lambda: theirs.append(robot_for("C")))
    thread.start()
    thread.join()
    assert theirs[0] is not mine and theirs[0].urdf == mine.urdf


def test_the_least_recently_used_robot_is_dropped(monkeypatch):
    monkeypatch.setattr(cache, "MAX_CACHED_ROBOTS", 2)
    a = robot_for("A", {"motor4_mass_kg": 3.0})
    b = robot_for("A", {"motor4_mass_kg": 3.5})
    assert robot_for("A", {"motor4_mass_kg": 3.0}) is a  # used again: now the most recent
    robot_for("A", {"motor4_mass_kg": 4.0})  # drops 3.5, the least recent
    assert robot_for("A", {"motor4_mass_kg": 3.0}) is a
    assert robot_for("A", {"motor4_mass_kg": 3.5}) is not b  # rebuilt


def test_parameters_must_be_plain_numbers():
    with pytest.raises(cmrobot.ParameterError, match="must map names to numbers"):
        robot_for("A", {"motor4_mass_kg": [3.0]})
