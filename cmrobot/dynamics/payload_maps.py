"""Dynamics maps with a payload axis: one configuration's :func:`~cmrobot.dynamics.maps.dynamics_map`
at several payloads on the gripper, in one run.

Every payload is checked against the robot's rating (``rated_payload_kg``, unless
``allow_overload``) and the whole run's estimated cost is checked before any map starts; the
maps then run one after the other on one executor session (its workers, and the robots and
beam models they keep, started once). A payload changes the mass of the model only, so every
map has the same grid, options and beam model mesh: the maps differ by the payload alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass

from cmrobot.dynamics.maps import (
    DEFAULT_N_MODES,
    MAX_ESTIMATED_S,
    DynamicsMap,
    check_cost,
    dynamics_map,
    estimate_dynamics_map,
)
from cmrobot.errors import InputError
from cmrobot.executors import Executor, Session
from cmrobot.inertia.maps import MapStats
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.rigid.cache import robot_for
from cmrobot.rigid.payload import Payload, check_rated
from cmrobot.rigid.robot import Robot
from cmrobot.rigid.workspace import WorkspaceGrid

__all__ = ["MAX_PAYLOADS", "PayloadDynamicsMaps", "dynamics_maps_by_payload", "payload_axis"]

#: Most payloads of one run.
MAX_PAYLOADS = 16


@dataclass(frozen=True)
class PayloadDynamicsMaps:
    """Dynamics maps of one configuration at several payloads (same grid and options).

    Attributes:
        config: Configuration name.
        payload_kg: The payload masses [kg], in the order given (0: the empty gripper).
        payloads: The payloads (None: the empty gripper), one per mass.
        maps: The map at each payload, one per mass.
    """

    config: str
    payload_kg: tuple[float, ...]
    payloads: tuple[Payload | None, ...]
    maps: tuple[DynamicsMap, ...]

    def map_at(self, payload_kg: float) -> DynamicsMap:
        """The map at ``payload_kg`` [kg] (one of :attr:`payload_kg`)."""
        for mass, dmap in zip(self.payload_kg, self.maps):
            if mass == payload_kg:
                return dmap
        raise InputError(f"payload_kg = {payload_kg!r} kg is not among this run's payloads "
                         f"{', '.join(f'{m:g}' for m in self.payload_kg)} kg")

    def stats(self, name: str) -> tuple[MapStats, ...]:
        """:meth:`DynamicsMap.stats` of quantity ``name`` at each payload, in payload order."""
        return tuple(dmap.stats(name) for dmap in self.maps)


def payload_axis(payloads: Sequence) -> tuple[tuple[float, ...], tuple[Payload | None, ...]]:
    """``(masses [kg], payloads)`` of a payload axis: numbers [kg] (0 or None: the empty
    gripper, else a point mass under the gripper plate) or :class:`Payload` objects; at least
    one, at most :data:`MAX_PAYLOADS`, distinct masses.

    Raises:
        InputError: an empty, too long or repeating axis, or a mass that is no payload.
    """
    if isinstance(payloads, (str, bytes)) or not isinstance(payloads, Sequence):
        raise InputError(f"payloads {payloads!r} must be a sequence of masses [kg] or Payload objects, e.g. (0, 10, 20)")
    if not 1 <= len(payloads) <= MAX_PAYLOADS:
        raise InputError(f"payloads: {len(payloads)} given; give 1 to {MAX_PAYLOADS} masses [kg] (0: the empty gripper)")
    masses, boxes = [], []
    for item in payloads:
        if item is None or (isinstance(item, (int, float)) and not isinstance(item, bool) and item == 0):
            masses.append(0.0)
            boxes.append(None)
        elif isinstance(item, Payload):
            masses.append(item.mass_kg)
            boxes.append(item)
        elif isinstance(item, (int, float)) and not isinstance(item, bool) and math.isfinite(item) and item > 0:
            box = Payload(float(item))  # its own checks: (0, MAX_PAYLOAD_KG] kg
            masses.append(box.mass_kg)
            boxes.append(box)
        else:
            raise InputError(f"payload {item!r} must be a finite mass >= 0 kg (0: the empty gripper) or a Payload")
    if len(set(masses)) != len(masses):
        raise InputError(f"payloads {', '.join(f'{m:g}' for m in masses)} kg repeat a mass; give each payload once")
    return tuple(masses), tuple(boxes)


def dynamics_maps_by_payload(robot: Robot, payloads: Sequence, grid: WorkspaceGrid | int = 41, *,
                             executor: Executor | Session | None = None, allow_overload: bool = False,
                             n_modes: int = DEFAULT_N_MODES, locked: bool = False, theta1_rad: float = 0.0,
                             theta4_rad: float = 0.0, max_estimated_s: float = MAX_ESTIMATED_S,
                             **options) -> PayloadDynamicsMaps:
    """:func:`~cmrobot.dynamics.maps.dynamics_map` of ``robot``'s configuration and parameters
    at every payload of ``payloads`` (module docstring).

    Args:
        robot: The empty robot (``cmrobot.load(config, **params)``, no payload): its
            configuration and parameters.
        payloads: Masses [kg] (0: the empty gripper) or :class:`~cmrobot.rigid.payload.Payload`
            objects (:func:`payload_axis`).
        grid, n_modes, locked, theta1_rad, theta4_rad: As for ``dynamics_map``.
        executor: Where the blocks of every map run; an :class:`~cmrobot.executors.Executor`
            is started once for the whole run.
        allow_overload: Accept payloads above ``rated_payload_kg``.
        max_estimated_s: Refuse a run whose estimated wall time (all maps) exceeds this [s].
        options: Further keyword options of ``dynamics_map`` (excitation, damping,
            truncation_target, threshold_ratio, settle_tolerance_m, progress, rows_per_block).

    Raises:
        InputError: a bad axis, a payload above the rating, a robot that already carries
            one or is not a configuration A-D, a run estimated to cost too much.
    """
    if robot.config not in CONFIGURATIONS or getattr(robot, "payload", None) is not None:
        raise InputError(f"robot {robot.config!r}: give the empty robot of a configuration A-D (cmrobot.load(config, **params), "
                         "no payload); the payloads come from the payload axis")
    for key in ("on_progress", "cancelled", "store_dir"):
        if key in options:
            raise InputError(f"{key}= is an option of one map (dynamics_map), not of a payload axis")
    masses, boxes = payload_axis(payloads)
    for box in boxes:  # every payload's rating before any work
        check_rated(box, robot.params, allow_overload=allow_overload)
    seconds, memory = estimate_dynamics_map(robot, grid, n_modes=n_modes, locked=locked, theta1_rad=theta1_rad, theta4_rad=theta4_rad)
    executor = Executor() if executor is None else executor
    if not isinstance(executor, (Executor, Session)):
        raise InputError(f"executor {executor!r} must be a cmrobot.executors.Executor or an open Session")
    check_cost(f"dynamics maps of configuration {robot.config} at {len(masses)} payloads", seconds * len(masses), memory * len(masses),
               max_estimated_s, workers=executor.parallelism)
    maps = []
    with ExitStack() as stack:
        session = stack.enter_context(executor.session()) if isinstance(executor, Executor) else executor
        for box in boxes:
            loaded = robot if box is None else robot_for(robot.config, robot.params, tol_m=robot.solver.tol_m, payload=box)
            maps.append(dynamics_map(loaded, grid, executor=session, n_modes=n_modes, locked=locked, theta1_rad=theta1_rad,
                                     theta4_rad=theta4_rad, max_estimated_s=max_estimated_s, **options))
    return PayloadDynamicsMaps(robot.config, masses, boxes, tuple(maps))
