"""Shared fixtures: robots are compiled once per session (xacro is the slow part)."""

from __future__ import annotations

import functools

import pytest

import cmrobot


@functools.lru_cache(maxsize=None)
def _robot(config: str):
    return cmrobot.load(config)


@pytest.fixture(params=list(cmrobot.CONFIGURATIONS))
def any_robot(request):
    """Each configuration A-D in turn (fresh solver state)."""
    robot = _robot(request.param)
    robot.solver.reset()
    return robot


@pytest.fixture
def robots():
    """Dict config -> robot for A-D."""
    out = {c: _robot(c) for c in cmrobot.CONFIGURATIONS}
    for robot in out.values():
        robot.solver.reset()
    return out
