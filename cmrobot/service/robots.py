"""Robots cached per (configuration, parameter overrides, payload), one copy per concurrent request.

A :class:`cmrobot.Robot` keeps state while it computes (Pinocchio ``Data``, the closure
solver's continuation state), so two requests must never use the same one at once. The
cache keeps, per key, the robot :func:`cmrobot.load` made and a pool of copies that share
its Pinocchio ``Model`` (read-only) but each have their own ``Data`` and closure solver; a
request checks one out, uses it alone and gives it back. Every pose is solved from the
solver's fixed start (:meth:`ClosureSolver.reset`), so an answer does not depend on which
copy served it or on what it served before: it equals, to the last bit,
``robot.solver.reset(); robot.solve(theta, host=...)`` on a robot from ``cmrobot.load``.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import cmrobot
from cmrobot.rigid.payload import Payload
from cmrobot.rigid.robot import Pose, Robot
from cmrobot.rigid.workspace import Workspace

__all__ = ["RobotCache", "load_robot", "solve_fresh"]

def load_robot(config: str, params: Mapping[str, float], payload: Payload | None = None, allow_overload: bool = False) -> Robot:
    """``cmrobot.load(config, payload=payload, allow_overload=allow_overload, **params)``
    (thread-safe: the library serialises its one Xacro run per configuration; parameter
    sets are applied numerically, no Xacro)."""
    return cmrobot.load(config, payload=payload, allow_overload=allow_overload, **params)


def solve_fresh(robot: Robot, theta_rad, *, host: bool) -> Pose:
    """Close the loops at ``theta_rad`` [rad] from the solver's fixed start (no continuation)."""
    robot.solver.reset()
    return robot.solve(theta_rad, host=host)


class _Entry:
    """One (configuration, parameters, payload): the loaded robot and its free copies."""

    def __init__(self, config: str, params: dict[str, float], payload: Payload | None = None, allow_overload: bool = False) -> None:
        self.config = config
        self.params = params
        self.payload = payload
        self.allow_overload = allow_overload
        self._load_lock = threading.Lock()
        self._pool_lock = threading.Lock()
        self.robot: Robot | None = None
        self._free: list[Robot] = []

    def load(self) -> Robot:
        with self._load_lock:  # concurrent first requests wait for one load
            if self.robot is None:
                robot = load_robot(self.config, self.params, self.payload, self.allow_overload)
                self._free.append(robot)
                self.robot = robot
            return self.robot

    def acquire(self) -> Robot:
        base = self.load()
        with self._pool_lock:
            if self._free:
                return self._free.pop()
        return base.copy()

    def release(self, robot: Robot) -> None:
        with self._pool_lock:
            self._free.append(robot)


def _key(config: str, params: Mapping[str, float], payload: Payload | None, allow_overload: bool) -> tuple:
    """The cache key (a :class:`Payload` is a frozen dataclass of tuples: hashable)."""
    return (config, tuple(sorted(params.items())), payload, bool(allow_overload))


class RobotCache:
    """LRU cache of robots keyed by (configuration, parameter overrides, payload, allow_overload).

    Args:
        size: Keys kept; the least recently used is dropped beyond it (copies checked out
            at that moment finish their request and are then forgotten).
    """

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._entries: OrderedDict[tuple, _Entry] = OrderedDict()
        self._lock = threading.Lock()

    def _entry(self, config: str, params: Mapping[str, float], payload: Payload | None = None,
               allow_overload: bool = False) -> _Entry:
        key = _key(config, params, payload, allow_overload)
        with self._lock:
            entry = self._entries.get(key)
            if entry is None:
                entry = self._entries[key] = _Entry(config, dict(params), payload, allow_overload)
                while len(self._entries) > self.size:
                    self._entries.popitem(last=False)
            else:
                self._entries.move_to_end(key)
        try:
            entry.load()
        except BaseException:
            with self._lock:  # a parameter set that cannot be loaded is not kept
                if self._entries.get(key) is entry:
                    del self._entries[key]
            raise
        return entry

    @contextmanager
    def robot(self, config: str, params: Mapping[str, float], payload: Payload | None = None,
              allow_overload: bool = False) -> Iterator[Robot]:
        """A robot of ``config`` with ``params`` (and ``payload``) for this request alone (loaded on first use)."""
        entry = self._entry(config, params, payload, allow_overload)
        robot = entry.acquire()
        try:
            yield robot
        finally:
            entry.release(robot)

    def workspace(self, config: str, params: Mapping[str, float] | None = None) -> Workspace:
        """The (immutable) workspace of ``config``."""
        return self._entry(config, params or {}).load().workspace

    def loaded(self, config: str, params: Mapping[str, float], payload: Payload | None = None,
               allow_overload: bool = False) -> bool:
        """Whether the robot of (``config``, ``params``, ``payload``) is loaded already (a cache hit)."""
        with self._lock:
            entry = self._entries.get(_key(config, params, payload, allow_overload))
        return entry is not None and entry.robot is not None

    def keys(self) -> list[tuple]:
        """Cached keys, least recently used first."""
        with self._lock:
            return list(self._entries)
