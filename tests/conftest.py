"""Shared fixtures: robots are compiled once per session (xacro is the slow part).

cmrobot is imported inside the fixtures, so that ``pytest tests/fem`` needs no more than
numpy and scipy (the FEM layer's own dependencies).
"""

from __future__ import annotations

import functools

import pytest

#: The configurations, host first (cmrobot.CONFIGURATIONS; literal here, see above).
CONFIGURATIONS = ("A", "B", "C", "D")


@functools.lru_cache(maxsize=None)
def _robot(config: str):
    import cmrobot

    return cmrobot.load(config)


@pytest.fixture(params=CONFIGURATIONS)
def any_robot(request):
    """Each configuration A-D in turn (fresh solver state)."""
    robot = _robot(request.param)
    robot.solver.reset()
    return robot


@pytest.fixture
def robots():
    """Dict config -> robot for A-D."""
    out = {c: _robot(c) for c in CONFIGURATIONS}
    for robot in out.values():
        robot.solver.reset()
    return out
