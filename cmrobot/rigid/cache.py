"""Robots rebuilt from plain data and kept per thread: what the workers of a sweep use.

Robots and Pinocchio objects are not sent to worker processes; a block carries the
configuration name and parameters, and the worker calls :func:`robot_for`, which builds
the robot once and then returns it from a cache. A robot holds mutable state (its closure
solver's continuation, Pinocchio data), so the cache is per thread: a Dask worker with
several threads builds one robot per thread and no two blocks share one at a time.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Mapping

from cmrobot.errors import ModelError, ParameterError
from cmrobot.rigid.loader import load
from cmrobot.rigid.robot import Robot

__all__ = ["MAX_CACHED_ROBOTS", "robot_for", "urdf_sha256"]

#: Robots kept per thread (least recently used dropped first): a fit's evaluations each
#: bring new parameters, a map reuses one robot for all its blocks.
MAX_CACHED_ROBOTS = 8

_local = threading.local()


def urdf_sha256(robot: Robot) -> str:
    """SHA-256 of the robot's URDF text: equal digests, identical models."""
    return hashlib.sha256(robot.urdf.encode("utf-8")).hexdigest()


def robot_for(config: str, params: Mapping[str, float] | None = None, *, tol_m: float = 1e-10,
              expect_sha256: str | None = None) -> Robot:
    """The robot ``load(config, tol_m=tol_m, **params)``, built once per thread and cached.

    Args:
        config: ``"A"``-``"D"``.
        params: Parameter overrides (SI units, angles in deg), e.g. ``robot.params``.
        tol_m: Closure tolerance [m].
        expect_sha256: :func:`urdf_sha256` of the robot the caller has; a worker whose
            rebuilt model differs (another cmrobot version installed there) fails with
            ModelError instead of computing other numbers.

    Returns:
        The cached robot.
    """
    params = dict(params or {})
    try:
        key = (str(config), tuple(sorted(params.items())), float(tol_m))
        hash(key)
    except TypeError as exc:
        raise ParameterError(f"parameters {params!r} must map names to numbers") from exc
    cache: OrderedDict = _local.__dict__.setdefault("robots", OrderedDict())
    entry = cache.get(key)
    if entry is None:
        robot = load(config, tol_m=tol_m, **params)
        entry = cache[key] = (robot, urdf_sha256(robot))
        while len(cache) > MAX_CACHED_ROBOTS:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    robot, digest = entry
    if expect_sha256 is not None and digest != expect_sha256:
        raise ModelError(
            f"the robot rebuilt here from configuration {config!r} and its parameters has another URDF "
            f"(sha256 {digest[:12]}...) than the caller's ({expect_sha256[:12]}...): install the same cmrobot "
            f"version on every worker"
        )
    return robot
