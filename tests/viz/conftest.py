"""Fixtures of the viz tests: robots A-D (compiled once per session) and a pose of each."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

import cmrobot

# This folder is named "viz" and has no __init__.py. Under pytest's default "prepend"
# import mode tests/ is put on sys.path (for tests/conftest.py), so a plain "import viz"
# can find tests/viz as a *namespace* package and shadow the real one (an editable
# install's finder runs after the path finder). The project uses --import-mode=importlib,
# which leaves sys.path alone; for the other modes: a regular package anywhere on sys.path
# wins over namespace portions, so the repository is appended to sys.path and a namespace
# "viz" that may already have been imported is dropped.
_REPO = str(Path(__file__).resolve().parents[2])
if _REPO not in sys.path:
    sys.path.append(_REPO)
if "viz" in sys.modules and getattr(sys.modules["viz"], "__file__", None) is None:
    for _name in [m for m in sys.modules if m == "viz" or m.startswith("viz.")]:
        del sys.modules[_name]
import viz  # noqa: E402

_TESTS = Path(__file__).resolve().parent
assert getattr(viz, "__file__", None) and Path(viz.__file__).resolve().parent != _TESTS, "tests/viz shadows the viz package"

#: Host angles [deg] of the test pose (inside the workspace of every configuration).
HOST_DEG = (0.0, 10.0, 40.0, 0.0)


@functools.lru_cache(maxsize=None)
def _robot(config: str):
    return cmrobot.load(config)


@functools.lru_cache(maxsize=None)
def _pose(config: str, host_deg: tuple):
    robot = _robot(config)
    robot.solver.reset()
    return robot.solve(np.radians(host_deg), host=True)


@pytest.fixture(scope="session")
def robot_pose():
    """``robot_pose(config, host_deg=HOST_DEG) -> (robot, pose)``, cached."""

    def make(config: str, host_deg=HOST_DEG):
        return _robot(config), _pose(config, tuple(float(v) for v in host_deg))

    return make


@pytest.fixture(scope="session")
def all_robot_poses(robot_pose):
    """[(robot, pose)] of A, B, C, D at :data:`HOST_DEG`."""
    return [robot_pose(c) for c in cmrobot.CONFIGURATIONS]
