"""The robot cache: robots rebuilt from plain data, one object per key, shared by threads.

Robots and Pinocchio objects are not sent to worker processes; a block carries the
configuration name and parameters, and the worker calls :func:`robot_for`, which builds
the robot once and then returns it from the process's cache (:data:`ROBOTS`). The library,
the executors' workers and the service all use this one cache class (the service keeps an
instance of its own, sized by its settings).

* **Keys**: the configuration, a SHA-256 digest of the parameter set (names and values,
  ``3`` and ``3.0`` alike) and the closure tolerance -- everything that changes the model.
* **One object per key**: concurrent first requests of a key wait for one build (other keys
  build meanwhile); a build that fails is not kept. A robot keeps no state between calls
  and its Pinocchio data are per thread (:class:`~cmrobot.rigid.robot.Robot`), so the one
  object may serve every thread at once.
* **Bounded**: at most ``size`` robots, the least recently used dropped first (a fit's
  evaluations each bring new parameters; a map reuses one robot for all its blocks).
* **Derived objects** (a second level keyed the same way): what a sweep builds from a robot
  and keeps for its blocks, e.g. the dynamics map's beam model and assembler, under
  ``(robot key, what, options)`` (:meth:`RobotCache.derived`), bounded alike.
"""

from __future__ import annotations

import hashlib
import numbers
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from typing import TypeVar

from cmrobot.errors import InputError, ModelError, ParameterError
from cmrobot.rigid.loader import load
from cmrobot.rigid.robot import Robot

__all__ = ["MAX_CACHED_DERIVED", "MAX_CACHED_ROBOTS", "ROBOTS", "RobotCache", "params_digest", "robot_for", "robot_key",
           "urdf_sha256"]

#: Robots the process's cache keeps (least recently used dropped first).
MAX_CACHED_ROBOTS = 8
#: Derived objects (beam models and their assemblers, ...) the process's cache keeps.
MAX_CACHED_DERIVED = 8

T = TypeVar("T")
_MISSING = object()


def urdf_sha256(robot: Robot) -> str:
    """SHA-256 of the robot's URDF text: equal digests, identical models."""
    return hashlib.sha256(robot.urdf.encode("utf-8")).hexdigest()


def params_digest(params: Mapping[str, float] | None) -> str:
    """SHA-256 of a parameter set: its names and values (as floats: ``3`` and ``3.0`` are
    the same parameter), in name order.

    Raises:
        ParameterError: a value that is not a number (or None, "the default").
    """
    parts = []
    for name, value in sorted(dict(params or {}).items()):
        if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
            raise ParameterError(f"parameters {dict(params)!r} must map names to numbers: {name} = {value!r}")
        parts.append(f"{name}={'None' if value is None else repr(float(value))}")
    return hashlib.sha256(";".join(parts).encode("utf-8")).hexdigest()


def robot_key(config: str, params: Mapping[str, float] | None = None, tol_m: float = 1e-10,
              payload=None) -> tuple:
    """The cache key of ``load(config, tol_m=tol_m, payload=payload, **params)``: (configuration,
    :func:`params_digest`, tol_m [m], payload (a frozen, hashable
    :class:`~cmrobot.rigid.payload.Payload`, or None), the section mesh in force
    (:func:`cmrobot.fem.section_solver.current_section_mesh`: a robot's beam model, built on
    first use and kept with it, is of the mesh it was asked under))."""
    from cmrobot.fem.section_solver import current_section_mesh

    return str(config), params_digest(params), float(tol_m), payload, current_section_mesh()


class _Entry:
    """One key: its value once built, and the lock its first build holds."""

    __slots__ = ("lock", "value", "sha256")

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.value = _MISSING
        self.sha256: str | None = None


class RobotCache:
    """Thread-safe, bounded LRU cache of robots keyed by :func:`robot_key` (module docstring).

    Args:
        size: Robots kept; the least recently used is dropped beyond it (a caller still
            holding it keeps using it).
        derived_size: Derived objects kept (:meth:`derived`).
    """

    def __init__(self, size: int = MAX_CACHED_ROBOTS, *, derived_size: int = MAX_CACHED_DERIVED) -> None:
        for name, value in (("size", size), ("derived_size", derived_size)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"cache {name} = {value!r} must be an integer >= 1")
        self.size = size
        self.derived_size = derived_size
        self._lock = threading.Lock()
        self._robots: OrderedDict[tuple, _Entry] = OrderedDict()
        self._derived: OrderedDict[tuple, _Entry] = OrderedDict()

    # -- the one mechanism: build once per key, LRU-bounded --------------------------------
    def _entry(self, table: OrderedDict, key: tuple, size: int) -> _Entry:
        with self._lock:
            entry = table.get(key)
            if entry is None:
                entry = table[key] = _Entry()
                while len(table) > size:
                    table.popitem(last=False)
            else:
                table.move_to_end(key)
        return entry

    def _value(self, table: OrderedDict, key: tuple, size: int, build: Callable[[], T]) -> tuple[_Entry, T]:
        entry = self._entry(table, key, size)
        value = entry.value
        if value is _MISSING:
            with entry.lock:  # concurrent first requests of this key wait for one build
                value = entry.value
                if value is _MISSING:
                    try:
                        value = entry.value = build()
                    except BaseException:
                        with self._lock:  # a build that fails is not kept
                            if table.get(key) is entry:
                                del table[key]
                        raise
        return entry, value

    # -- robots ------------------------------------------------------------------------------
    def get(self, config: str, params: Mapping[str, float] | None = None, *, tol_m: float = 1e-10,
            expect_sha256: str | None = None, payload=None) -> Robot:
        """The robot ``load(config, tol_m=tol_m, payload=payload, allow_overload=True, **params)``,
        built once per key.

        Args:
            config: ``"A"``-``"D"``.
            params: Parameter overrides (SI units, angles in deg), e.g. ``robot.params``.
            tol_m: Closure tolerance [m].
            expect_sha256: :func:`urdf_sha256` of the robot the caller has; a worker whose
                rebuilt model differs (another cmrobot version installed there) fails with
                ModelError instead of computing other numbers.
            payload: The box on the gripper (part of the key), e.g. ``robot.payload``; the
                caller checked its rating.

        Raises:
            ParameterError: a parameter value that is not a number (and whatever ``load`` raises).
        """
        params = dict(params or {})
        key = robot_key(config, params, tol_m, payload)
        entry, robot = self._value(self._robots, key, self.size,
                                   lambda: load(config, tol_m=tol_m, payload=payload, allow_overload=True, **params))
        if expect_sha256 is not None:
            digest = entry.sha256
            if digest is None:
                digest = entry.sha256 = urdf_sha256(robot)
            if digest != expect_sha256:
                raise ModelError(
                    f"the robot rebuilt here from configuration {config!r} and its parameters has another URDF "
                    f"(sha256 {digest[:12]}...) than the caller's ({expect_sha256[:12]}...): install the same cmrobot "
                    f"version on every worker"
                )
        return robot

    def loaded(self, config: str, params: Mapping[str, float] | None = None, *, tol_m: float = 1e-10,
               payload=None) -> bool:
        """Whether the robot of this key is built already (a cache hit; the LRU order is left alone)."""
        key = robot_key(config, params, tol_m, payload)
        with self._lock:
            entry = self._robots.get(key)
        return entry is not None and entry.value is not _MISSING

    def keys(self) -> list[tuple[str, str, float]]:
        """The robots' keys (:func:`robot_key`), least recently used first."""
        with self._lock:
            return list(self._robots)

    # -- objects built from a robot ----------------------------------------------------------
    def derived(self, robot: Robot, what: str, options: Hashable, build: Callable[[], T]) -> T:
        """``build()``, once per (robot key of ``robot``, ``what``, ``options``): an object a
        sweep builds from a robot and keeps for its blocks (it must not change afterwards:
        every thread shares it).

        Args:
            robot: The robot it is built from (its configuration, parameters and tolerance key it).
            what: What it is (e.g. ``"dynamics-map worker"``).
            options: Everything else that shapes it (hashable, e.g. a tuple of plain values).
        """
        key = (robot_key(robot.config, robot.params, robot.solver.tol_m, robot.payload), str(what), options)
        try:
            hash(key)
        except TypeError as exc:
            raise InputError(f"options {options!r} of a cached {what!r} must be hashable (plain values in a tuple)") from exc
        return self._value(self._derived, key, self.derived_size, build)[1]

    def derived_keys(self) -> list[tuple]:
        """The derived objects' keys, least recently used first."""
        with self._lock:
            return list(self._derived)

    def clear(self) -> None:
        """Forget every robot and derived object (the next request builds again)."""
        with self._lock:
            self._robots.clear()
            self._derived.clear()


#: The process's robot cache: :func:`robot_for`, the map blocks on executors' workers and the
#: service's map jobs use it.
ROBOTS = RobotCache()


def robot_for(config: str, params: Mapping[str, float] | None = None, *, tol_m: float = 1e-10,
              expect_sha256: str | None = None, payload=None) -> Robot:
    """The robot ``load(config, tol_m=tol_m, payload=payload, allow_overload=True, **params)``
    from the process's cache (:data:`ROBOTS`; :meth:`RobotCache.get` explains the arguments)."""
    return ROBOTS.get(config, params, tol_m=tol_m, expect_sha256=expect_sha256, payload=payload)
