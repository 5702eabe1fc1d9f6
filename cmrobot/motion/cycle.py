"""Pallet cycles: every box of a pattern picked, carried, placed once A13 has settled, and
the gripper back at the pick -- times, residual vibration and motor loads of the whole cycle.

Each box is six legs (SI units; "loaded" legs carry the box as the payload):

====== ===================================== ========================= ======
leg    from -> to                            planner                   box
====== ===================================== ========================= ======
lift   pick -> above the pick                straight line (toppra)    loaded
travel above the pick -> above the place     point to point (Ruckig)   loaded
lower  above the place -> place              straight line (toppra)    loaded
retreat place -> above the place             straight line (toppra)    empty
return above the place -> above the pick     point to point (Ruckig)   empty
approach above the pick -> pick              straight line (toppra)    empty
====== ===================================== ========================= ======

with the grip dwell at the pick before the lift, and at the place a *settle wait* (the
flexible response's settling time of A13 to the tolerance after the lower leg: the gripper
releases only then) followed by the release dwell. The lift, the travel and the lower leg
follow each other without a pause, so their flexible responses are chained: each leg
starts with the vibration the leg before left (``flexible_response(..., initial=)``), and
the settle wait is that of the traverse's ringing carried through the lower leg, not of
the lower leg alone. By default (``residual_legs="all"``) the chain is complete: the
ringing at the release carried through the settle wait and the release dwell into the
empty legs (retreat, return, approach), and the approach's through the grip dwell into the
next box's lift (``ModalState.decayed``; at the grip and the release the state is
projected on the modes of the arm with / without the box: displacement and velocity kept);
with ``residual_legs="lower"`` the lift starts from rest and the empty legs get no
response (about half the work; the approach's ringing, which the grip dwell does not let
die out, is dropped). The time of one box is the sum of its six legs, its two dwells and
its wait; cycles per hour = 3600 / (mean time per box), with and without the waits. The
lift and the approach are planned once (the same for every box), and their loads and sets of
modes found once (``flexible_response(reuse=)``: each box integrates them from its own
vibration). Motor loads are over the
whole cycle, dwells and waits included (holding torques).
"""

from __future__ import annotations

import inspect
import math
import numbers
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import CMRobotError, InputError, KinematicsError, ParameterError, SweepCancelled, WorkspaceError
from cmrobot.motion.cartesian import cartesian_segment, line_waypoints
from cmrobot.motion.flexible import DEFAULT_TOLERANCE_M, MAX_RESIDUAL_S, flexible_response
from cmrobot.motion.inverse_dynamics import MotorTorques, closed_loop_torques
from cmrobot.motion.limits import drive_limits, rating_summary
from cmrobot.motion.moves import point_to_point
from cmrobot.motion.pattern import PalletPattern, solve_pattern, solve_pattern_once
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.payload import Payload
from cmrobot.sweep import run_sweep

__all__ = ["LEGS", "CycleBlock", "CycleResult", "MoveResult", "check_cycle_input", "check_cycle_settings", "pallet_cycle", "pallet_cycles"]

#: The legs of one box in order: (name, planner, loaded).
LEGS = (("lift", "cartesian", True), ("travel", "ptp", True), ("lower", "cartesian", True),
        ("retreat", "cartesian", False), ("return", "ptp", False), ("approach", "cartesian", False))
#: Which legs get a flexible response: every leg, or only the lower leg (the one the release waits for).
RESIDUAL_LEGS = ("all", "lower")


@dataclass(frozen=True)
class MoveResult:
    """One leg of one box.

    Attributes:
        box: (row, column, layer), 0-based.
        leg: Leg name (:data:`LEGS`).
        planner: ``"cartesian"`` (toppra straight line) or ``"ptp"`` (Ruckig).
        loaded: Whether the box is carried.
        start_s: Start time within the cycle [s].
        duration_s: Time of the leg [s].
        peak_residual_m: Largest A13 deflection after the leg ends [m] (NaN: not computed).
        settle_s: Time after the leg until A13 stays within the tolerance [s] (NaN: not computed).
    """

    box: tuple[int, int, int]
    leg: str
    planner: str
    loaded: bool
    start_s: float
    duration_s: float
    peak_residual_m: float
    settle_s: float


@dataclass(frozen=True)
class CycleResult:
    """A pallet cycle of one configuration.

    Attributes:
        config: Configuration name.
        pattern: The pallet pattern.
        payload_kg: Mass of the box carried [kg].
        tolerance_m: Settling tolerance of A13 [m].
        moves: Every leg of every box, in time order (:class:`MoveResult`).
        wait_s: The settle wait before each release [s], (n_boxes,).
        box_time_s: Time of each box (legs + dwells + wait) [s], (n_boxes,).
        motors: Per-motor loads over the whole cycle against the ratings (``rating_summary``).
        t_s, theta_rad, torque_nm: The whole cycle sampled (dwells and waits as held poses):
            times [s] (n,), motor angles [rad] (n, 4), joint torques [N m] (n, 4).
        residuals: Per box, A13's |deflection| after the lower leg: (t after the leg [s], |d| [m]).
        settings: Rate, residual legs, modes, segment grid, elapsed time.
    """

    config: str
    pattern: PalletPattern
    payload_kg: float
    tolerance_m: float
    moves: tuple
    wait_s: np.ndarray
    box_time_s: np.ndarray
    motors: dict
    t_s: np.ndarray = field(repr=False)
    theta_rad: np.ndarray = field(repr=False)
    torque_nm: np.ndarray = field(repr=False)
    residuals: tuple = field(default=(), repr=False)
    settings: dict = field(default_factory=dict)

    @property
    def cycle_time_s(self) -> float:
        """Time of the whole pallet [s] (every box, waits included)."""
        return float(self.box_time_s.sum())

    @property
    def cycle_time_without_waits_s(self) -> float:
        """Time of the whole pallet without the settle waits [s]."""
        return float(self.box_time_s.sum() - self.wait_s.sum())

    @property
    def cycles_per_hour(self) -> float:
        """Boxes per hour with the settle waits: 3600 / mean time per box."""
        return 3600.0 / float(self.box_time_s.mean())

    @property
    def cycles_per_hour_without_waits(self) -> float:
        """Boxes per hour if the gripper released at once (no settle wait)."""
        return 3600.0 / float((self.box_time_s - self.wait_s).mean())

    @property
    def within_ratings(self) -> bool:
        """Every motor's peak, RMS torque and speed within its ratings over the cycle."""
        return all(m["within_ratings"] for m in self.motors.values())

    def summary(self) -> dict:
        """JSON-ready summary (SI units)."""
        return {"config": self.config, "payload_kg": self.payload_kg, "tolerance_m": self.tolerance_m,
                "n_boxes": self.pattern.n_boxes, "cycle_time_s": self.cycle_time_s,
                "cycle_time_without_waits_s": self.cycle_time_without_waits_s, "cycles_per_hour": self.cycles_per_hour,
                "cycles_per_hour_without_waits": self.cycles_per_hour_without_waits,
                "mean_box_time_s": float(self.box_time_s.mean()), "mean_wait_s": float(self.wait_s.mean()),
                "max_wait_s": float(self.wait_s.max()), "within_ratings": self.within_ratings, "motors": self.motors,
                "settings": self.settings}


class _Legs:
    """Plans, torques and flexible responses of legs, cached per robot (loaded / empty)."""

    def __init__(self, loaded, empty, *, rate_hz, tolerance_m, n_modes, residual_legs, waypoints, gridpoints) -> None:
        self.robots = {True: loaded, False: empty}
        self.limits = drive_limits(loaded.params)
        self.rate_hz, self.tolerance_m, self.n_modes = rate_hz, tolerance_m, n_modes
        self.residual_legs, self.waypoints, self.gridpoints = residual_legs, waypoints, gridpoints
        self.lines: dict[tuple, np.ndarray] = {}  # (start, end, yaw) -> motor angles at the line's waypoints
        self.recurring: dict[str, object] = {}  # leg -> its first flexible response (the leg recurs, box after box)

    def _waypoints(self, robot, start, end, start_host, yaw) -> np.ndarray:
        """The line's waypoints; a line already solved the other way round (the retreat after
        the lower leg, the approach after the lift) is its waypoints reversed: the kinematics
        do not depend on the payload and the waypoints are symmetric in the path coordinate."""
        key = (tuple(np.asarray(start, float).tolist()), tuple(np.asarray(end, float).tolist()), float(yaw))
        back = (key[1], key[0], key[2])
        if back in self.lines:
            return self.lines[back][::-1].copy()
        thetas = line_waypoints(robot, start, end, yaw_rad=yaw, host_guess_rad=start_host, waypoints=self.waypoints)
        self.lines[key] = thetas
        return thetas

    def plan(self, planner: str, loaded: bool, start, end, start_host, end_host, yaw) -> tuple[Trajectory, MotorTorques]:
        """The leg's trajectory and its motor torques."""
        robot = self.robots[loaded]
        if planner == "cartesian":
            traj = cartesian_segment(robot, start, end, yaw_rad=yaw, waypoints=self.waypoints, gridpoints=self.gridpoints,
                                     rate_hz=self.rate_hz, limits=self.limits,
                                     waypoints_rad=self._waypoints(robot, start, end, start_host, yaw))
        else:
            traj = point_to_point(robot, start_host, end_host, host=True, rate_hz=self.rate_hz, limits=self.limits)
        return traj, closed_loop_torques(robot, traj)

    def respond(self, loaded: bool, traj: Trajectory, initial=None, *, recurring: str | None = None):
        """The leg's flexible response, from the vibration ``initial`` the leg before left at
        its start pose (None: from rest); None for a leg too short to have one. ``recurring``:
        the name of a leg planned once and flown for every box (the lift, the approach): the
        loads and sets of modes of its first response are reused (``flexible_response(reuse=)``)."""
        if traj.n_samples < 3:
            return None
        first = self.recurring.get(recurring) if recurring is not None else None
        flex = flexible_response(self.robots[loaded], traj, n_modes=self.n_modes, tolerance_m=self.tolerance_m, initial=initial,
                                 reuse=first)
        if recurring is not None and first is None:
            self.recurring[recurring] = flex
        return flex


#: Accepted settings of a cycle: settling tolerance [m], sampling rate [Hz], modes, IK waypoints
#: and toppra gridpoints of the straight legs (each leg's size is bounded by them up front).
TOLERANCE_RANGE_M = (1e-9, 1.0)
RATE_RANGE_HZ = (10.0, 10_000.0)
MODES_RANGE = (1, 200)
WAYPOINTS_RANGE = (3, 1000)
GRIDPOINTS_RANGE = (10, 10_000)
#: The settings :func:`check_cycle_settings` checks (keyword options of :func:`pallet_cycle`).
SETTINGS = ("tolerance_m", "rate_hz", "n_modes", "residual_legs", "waypoints", "gridpoints")


def check_cycle_settings(*, tolerance_m, rate_hz, n_modes, residual_legs, waypoints, gridpoints) -> None:
    """InputError naming the first bad setting of a cycle, its value and the allowed range
    (before any robot is built or any box solved)."""
    def number(name: str, value, bounds: tuple, unit: str) -> None:
        ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
        if not (ok and bounds[0] <= value <= bounds[1]):
            raise InputError(f"{name} = {value!r} must be a finite number in [{bounds[0]:g}, {bounds[1]:g}] {unit}".rstrip())

    def integer(name: str, value, bounds: tuple) -> None:
        if not (isinstance(value, numbers.Integral) and not isinstance(value, bool) and bounds[0] <= value <= bounds[1]):
            raise InputError(f"{name} = {value!r} must be an integer in [{bounds[0]}, {bounds[1]}]")

    number("tolerance_m", tolerance_m, TOLERANCE_RANGE_M, "m")
    number("rate_hz", rate_hz, RATE_RANGE_HZ, "Hz")
    integer("n_modes", n_modes, MODES_RANGE)
    integer("waypoints", waypoints, WAYPOINTS_RANGE)
    integer("gridpoints", gridpoints, GRIDPOINTS_RANGE)
    if residual_legs not in RESIDUAL_LEGS:
        raise InputError(f"residual_legs {residual_legs!r} must be one of {', '.join(RESIDUAL_LEGS)}")


def pallet_cycle(config: str, pattern: PalletPattern, *, params: dict | None = None, payload_kg: float | None = None, allow_overload: bool = False,
                 tolerance_m: float = DEFAULT_TOLERANCE_M, rate_hz: float = 500.0, n_modes: int = 20,
                 residual_legs: str = "all", waypoints: int = 7, gridpoints: int = 30, progress: bool | None = None,
                 on_progress=None, cancelled=None) -> CycleResult:
    """The pallet cycle of ``pattern`` for ``robot``'s configuration (see the module docstring).

    Args:
        config: Configuration ``"A"``..``"D"``.
        params: Model parameter overrides (as for :func:`cmrobot.load`; SI units, angles in deg).
        pattern: The pallet pattern (:func:`~cmrobot.motion.pattern.load_pattern`).
        payload_kg: Box mass [kg] overriding the pattern's ``box_mass_kg``.
        allow_overload: Accept a box heavier than ``rated_payload_kg``.
        tolerance_m: Settling tolerance of A13 before the release [m] (default 0.1 mm).
        rate_hz: Sampling rate of the legs [Hz] (default 500).
        n_modes: Modes of the flexible responses (default 20).
        residual_legs: ``"all"`` (default): every leg, chained through the dwells and
            from box to box (the approach's ringing at the next grip included: it does not
            die out in the grip dwell, and leaving it out moves D's cycles per hour by
            4.5 %); each leg's peak residual in the per-move table; ``"lower"``: only the
            loaded legs (lift from rest, travel, lower: chained; the settle wait, and the
            report's residual after each place), the empty legs' residuals NaN: about half
            the work, the approach's ringing dropped.
        waypoints, gridpoints: IK points and toppra grid of the straight legs.
        progress: A progress bar over the boxes (None: on a terminal).
        on_progress: Called with the number of boxes done (1..n_boxes) after each box.
        cancelled: Asked before each box; True stops the cycle with SweepCancelled.

    Raises:
        SweepCancelled: ``cancelled()`` was true before a box (nothing is returned).
        WorkspaceError: a box (or the pick) out of the workspace, before any leg is planned.
        InputError: a payload above the rating without ``allow_overload``, bad settings.
    """
    from cmrobot.progress import progress_bar

    check_cycle_settings(tolerance_m=tolerance_m, rate_hz=rate_hz, n_modes=n_modes, residual_legs=residual_legs,
                         waypoints=waypoints, gridpoints=gridpoints)
    started = time.perf_counter()
    box, empty, loaded = _cycle_robots(config, pattern, params=params, payload_kg=payload_kg, allow_overload=allow_overload)
    pick, above_pick, places = solve_pattern_once(loaded, pattern)  # every box checked before any work (once per linkage)
    legs = _Legs(loaded, empty, rate_hz=rate_hz, tolerance_m=tolerance_m, n_modes=n_modes, residual_legs=residual_legs,
                 waypoints=waypoints, gridpoints=gridpoints)
    pick_legs = _pick_legs_once(legs, pattern, pick, above_pick)
    timeline = _Timeline()
    waits, box_times, residuals = [], [], []
    incoming = None  # the vibration the previous box's approach left (residual_legs="all")
    with progress_bar(total=len(places), desc=f"pallet cycle {loaded.config}", unit="box", enabled=progress) as bar:
        for done, place in enumerate(places):
            if cancelled is not None and cancelled():
                raise SweepCancelled(f"pallet cycle {loaded.config} cancelled after {done} of {len(places)} boxes",
                                     blocks_done=done, blocks_total=len(places))
            begin = timeline.clock
            wait, residual, incoming = _place_box(legs, timeline, pattern, place, above_pick, pick_legs,
                                                  every=residual_legs == "all", incoming=incoming)
            waits.append(wait)
            if residual is not None:
                residuals.append(residual)
            box_times.append(timeline.clock - begin)
            bar.update(1)
            if on_progress is not None:
                on_progress(done + 1)
    settings = {"rate_hz": rate_hz, "n_modes": n_modes, "residual_legs": residual_legs, "waypoints": waypoints,
                "gridpoints": gridpoints, "legs": [list(leg) for leg in LEGS], "payload": box.to_dict(loaded.params),
                "elapsed_s": time.perf_counter() - started,
                "holds": "grip dwell, settle wait and release dwell held at the pose with the move's end torque"}
    return _cycle_result(loaded.config, pattern, box.mass_kg, tolerance_m, timeline, waits, box_times, residuals, legs.limits,
                         settings)


def _cycle_robots(config: str, pattern: PalletPattern, *, params, payload_kg, allow_overload) -> tuple[Payload, object, object]:
    """The box (the pattern's, or ``payload_kg``), the empty and the loaded robot, the box checked against the rating."""
    from cmrobot.rigid.cache import robot_for
    from cmrobot.rigid.payload import check_rated

    mass = pattern.box_mass_kg if payload_kg is None else payload_kg
    box = Payload(mass, box_m=tuple(pattern.box_m.tolist()), name="pallet box")
    # robots from the process cache, keyed by (configuration, parameters, payload): their beam models and
    # dynamics engines are built once, not per cycle
    empty = robot_for(config, params or {})
    check_rated(box, empty.params, allow_overload=allow_overload)
    loaded = robot_for(config, params or {}, payload=box)  # solves keep no state: results depend on the inputs only
    return box, empty, loaded


@dataclass(frozen=True)
class _PickLegs:
    """The legs at the pick, the same for every box: the lift (its flexible response from rest:
    the box just gripped) and the approach."""

    lift: tuple
    lift_flex: object
    approach: tuple


def _pick_legs(legs: _Legs, pattern: PalletPattern, pick, above_pick) -> _PickLegs:
    up = np.array([0.0, 0.0, pattern.approach_height_m])
    pick_m, yaw0 = pattern.pick_m, pattern.pick_yaw_rad
    lift = legs.plan("cartesian", True, pick_m, pick_m + up, pick, above_pick, yaw0)
    approach = legs.plan("cartesian", False, pick_m + up, pick_m, above_pick, pick, yaw0)
    return _PickLegs(lift, legs.respond(True, lift[0], recurring="lift"), approach)


#: The pick legs of the last cycles, by (robots, pick, settings): the two extreme boxes of a
#: design evaluation are two one-box cycles of the same robots and pick (bounded; each entry
#: holds its robots, so their ids stay theirs).
_PICK_LEGS: OrderedDict = OrderedDict()
PICK_LEGS_CACHE_SIZE = 4
_PICK_LEGS_LOCK = threading.Lock()


def _pick_legs_once(legs: _Legs, pattern: PalletPattern, pick, above_pick) -> _PickLegs:
    """:func:`_pick_legs`, from :data:`_PICK_LEGS` when a cycle of the same robots (the same
    objects, from the robot cache), pick poses and leg settings planned them: the same
    numbers, which depend on nothing else."""
    loaded, empty = legs.robots[True], legs.robots[False]
    key = (id(loaded), id(empty), np.asarray(pattern.pick_m, float).tobytes(), float(pattern.pick_yaw_rad),
           float(pattern.approach_height_m), np.asarray(pick, float).tobytes(), np.asarray(above_pick, float).tobytes(),
           legs.rate_hz, legs.tolerance_m, legs.n_modes, legs.waypoints, legs.gridpoints)
    with _PICK_LEGS_LOCK:
        entry = _PICK_LEGS.get(key)
        if entry is not None and entry[0] is loaded and entry[1] is empty:
            _PICK_LEGS.move_to_end(key)
            return entry[2]
    planned = _pick_legs(legs, pattern, pick, above_pick)
    with _PICK_LEGS_LOCK:
        _PICK_LEGS[key] = (loaded, empty, planned)
        while len(_PICK_LEGS) > PICK_LEGS_CACHE_SIZE:
            _PICK_LEGS.popitem(last=False)
    return planned


class _Timeline:
    """The cycle's clock [s], its legs in time order (:class:`MoveResult`) and its sampled
    pieces (legs and held poses) with their torques."""

    def __init__(self) -> None:
        self.clock = 0.0
        self.moves: list[MoveResult] = []
        self.pieces: list[tuple[Trajectory, np.ndarray]] = []

    def hold(self, duration: float, traj: Trajectory, torque: np.ndarray) -> None:
        """``traj``'s end pose held for ``duration`` [s] with its end torque."""
        if duration > 0:
            self.pieces.append((Trajectory(traj.config, np.array([0.0, duration]), np.repeat(traj.theta_rad[-1:], 2, 0),
                                           np.zeros((2, 4)), np.zeros((2, 4))), np.repeat(torque[-1:], 2, 0)))
        self.clock += duration

    def record(self, index, name: str, planner: str, is_loaded: bool, plan, flex) -> None:
        """A leg (trajectory, torques) and its flexible response (None: not computed)."""
        traj, torques = plan
        peak = flex.peak_residual_m if flex is not None else float("nan")
        settle = flex.settle_s if flex is not None else float("nan")
        self.moves.append(MoveResult(index, name, planner, is_loaded, self.clock, traj.duration_s, peak, settle))
        self.pieces.append((traj, torques.torque_nm))
        self.clock += traj.duration_s


def _carried(flex):
    """The vibration a leg hands to the next one (None: none computed, from rest)."""
    return flex.final_state if flex is not None else None


def _place_box(legs: _Legs, timeline: _Timeline, pattern: PalletPattern, place, above_pick, pick_legs: _PickLegs, *,
               every: bool, incoming=None) -> tuple[float, tuple | None, object]:
    """One box's legs, dwells and settle wait on ``timeline``: its settle wait [s], A13's
    residual after its lower leg (t after the leg [s], |d| [m]; None: not computed) and the
    vibration its approach leaves (``every``: the complete chain; else None). ``incoming``:
    the vibration the previous box's approach left (``every``; None: from rest)."""
    approach = pick_legs.approach
    timeline.hold(pattern.grip_dwell_s, approach[0], approach[1].torque_nm)
    lift_flex = pick_legs.lift_flex
    if every and incoming is not None:  # the empty arm's ringing through the grip dwell, then the box gripped
        lift_flex = legs.respond(True, pick_legs.lift[0], incoming.decayed(pattern.grip_dwell_s), recurring="lift")
    # lift, travel and lower follow each other without a dwell: each starts with the ringing the
    # one before left (the settle wait is that of the chained response after the lower leg)
    timeline.record(place.index, "lift", "cartesian", True, pick_legs.lift, lift_flex)
    travel = legs.plan("ptp", True, None, None, above_pick, place.above_host_rad, None)
    travel_flex = legs.respond(True, travel[0], _carried(lift_flex))
    timeline.record(place.index, "travel", "ptp", True, travel, travel_flex)
    lower = legs.plan("cartesian", True, place.above_m, place.place_m, place.above_host_rad, None, place.yaw_rad)
    flex = legs.respond(True, lower[0], _carried(travel_flex))
    timeline.record(place.index, "lower", "cartesian", True, lower, flex)
    wait = _settle_wait(legs.robots[True].config, place, flex)
    residual = None
    if flex is not None:
        after = flex.t_s >= flex.move_end_s - 1e-12
        residual = (flex.t_s[after] - flex.move_end_s, np.linalg.norm(flex.deflection_m[after], axis=1))
    timeline.hold(wait + pattern.release_dwell_s, lower[0], lower[1].torque_nm)
    # the box released (within the tolerance): with ``every`` its ringing through the wait and the
    # release dwell carried into the empty arm's legs, chained up to the next grip
    released = None
    if every and flex is not None:
        released = flex.final_state.decayed(wait + pattern.release_dwell_s)
    retreat = legs.plan("cartesian", False, place.place_m, place.above_m, place.place_host_rad, None, place.yaw_rad)
    flex = legs.respond(False, retreat[0], released) if every else None
    timeline.record(place.index, "retreat", "cartesian", False, retreat, flex)
    back = legs.plan("ptp", False, None, None, place.above_host_rad, above_pick, None)
    flex = legs.respond(False, back[0], _carried(flex)) if every else None
    timeline.record(place.index, "return", "ptp", False, back, flex)
    flex = legs.respond(False, approach[0], _carried(flex), recurring="approach") if every else None
    timeline.record(place.index, "approach", "cartesian", False, approach, flex)
    return wait, residual, _carried(flex)


def _settle_wait(config: str, place, flex) -> float:
    """The wait before the release [s]: the lower leg's settling time (0 without a response)."""
    wait = flex.settle_s if flex is not None else 0.0
    if not math.isfinite(wait):  # a NaN wait would drop the release from the clock: refuse, say why
        raise CMRobotError(f"pallet cycle {config}: box {tuple(int(i) for i in place.index)} has not settled to "
                           f"+-{flex.tolerance_m:.3g} m within {MAX_RESIDUAL_S:g} s after its lower leg; "
                           "raise the tolerance (--tolerance-m) or lighten the box")
    return wait


def _cycle_result(config: str, pattern: PalletPattern, mass_kg: float, tolerance_m: float, timeline: _Timeline, waits,
                  box_times, residuals, limits, settings: dict) -> CycleResult:
    """The :class:`CycleResult` of the timeline: the whole cycle sampled and the motor loads over it."""
    t, theta, theta_dot, theta_ddot, torque = _join(timeline.pieces)
    whole = Trajectory(config, t, theta, theta_dot, theta_ddot, {"planner": "pallet cycle"})
    motors = rating_summary(MotorTorques(config, whole, torque, method="cycle"), limits)
    return CycleResult(config, pattern, float(mass_kg), float(tolerance_m), tuple(timeline.moves), np.array(waits),
                       np.array(box_times), motors, t, theta, torque, tuple(residuals), settings)


def _join(pieces) -> tuple[np.ndarray, ...]:
    """The pieces (trajectory, torque) end to end in time; a piece's first sample is dropped
    when it repeats the previous piece's last time."""
    ts, th, thd, thdd, tq = [], [], [], [], []
    clock = 0.0
    for traj, torque in pieces:
        t = traj.t_s - traj.t_s[0] + clock
        keep = slice(1, None) if ts else slice(None)
        if traj.n_samples == 1:
            continue
        ts.append(t[keep]); th.append(traj.theta_rad[keep]); thd.append(traj.theta_dot_rad_s[keep])
        thdd.append(traj.theta_ddot_rad_s2[keep]); tq.append(torque[keep])
        clock = float(t[-1])
    return (np.concatenate(ts), np.concatenate(th), np.concatenate(thd), np.concatenate(thdd), np.concatenate(tq))


@dataclass(frozen=True)
class CycleBlock:
    """One configuration's cycle as a block of an executor (plain, picklable data).

    Attributes:
        config: Configuration name.
        pattern: The pallet pattern.
        options: Keyword options of :func:`pallet_cycle`.
    """

    config: str
    pattern: PalletPattern
    options: dict

    @property
    def label(self) -> str:
        """How a failure names the block."""
        return f"{self.config}: pallet cycle of {self.pattern.n_boxes} boxes ({self.pattern.name})"


@dataclass(frozen=True)
class _Refused:
    """A block's input refused in its worker (a box out of reach, a bad parameter): the
    project's own error, handed back as a result so that the executor does not run the same
    input again (its retries are for lost workers) and the caller raises it as it is."""

    error: CMRobotError


def _run_block(block: CycleBlock) -> CycleResult | _Refused:
    try:
        return pallet_cycle(block.config, block.pattern, **{**block.options, "progress": False})
    except (InputError, WorkspaceError, KinematicsError, ParameterError) as exc:
        return _Refused(exc)


def pallet_cycles(configs, pattern: PalletPattern, *, executor=None, progress: bool | None = None, **options) -> dict:
    """``{config: pallet_cycle(config, pattern, **options)}`` for several configurations,
    one block per configuration on ``executor`` (:class:`cmrobot.executors.Executor` or an
    open session, through the sweep engine :func:`cmrobot.sweep.run_sweep`; default:
    serial in this process, with a progress bar over the boxes).

    The settings and the payload rating are checked for every configuration before any
    cycle is computed (no robot built); each cycle then checks all its boxes against the
    workspace before its first leg -- in its worker on an executor, so that the checks run
    in parallel too: a configuration's refusal (the first in ``configs`` order) is raised
    once the pool has finished, and no result is returned.
    """
    configs = list(configs)
    defaults = inspect.signature(pallet_cycle).parameters
    check_cycle_settings(**{key: options.get(key, defaults[key].default) for key in SETTINGS})
    check_cycle_input(configs, pattern, params=options.get("params"), payload_kg=options.get("payload_kg"),
                      allow_overload=bool(options.get("allow_overload", False)), workspace=False)
    if executor is None:
        return {c: pallet_cycle(c, pattern, progress=progress, **options) for c in configs}
    blocks = [CycleBlock(c, pattern, dict(options)) for c in configs]
    results = dict(run_sweep(_run_block, blocks, executor=executor, desc="pallet cycles", progress=progress))
    for index in range(len(configs)):
        if isinstance(results[index], _Refused):
            raise results[index].error
    return {configs[index]: results[index] for index in range(len(configs))}


def check_cycle_input(configs, pattern: PalletPattern, *, params: dict | None = None, payload_kg: float | None = None,
                      allow_overload: bool = False, workspace: bool = True) -> None:
    """Refuse bad input of pallet cycles before any work: the box above the rated payload
    (unless ``allow_overload``) for every configuration, and with ``workspace`` every box
    (and the pick) out of reach (``workspace=False`` builds no robot: the configuration
    names, the parameters and the rating only).

    Raises:
        InputError: the payload above ``rated_payload_kg``, or parameters that make no robot.
        WorkspaceError: a pose out of the workspace (naming the box and the joint limit).
    """
    from cmrobot.rigid.build import check_config
    from cmrobot.rigid.loader import load
    from cmrobot.rigid.params import resolve_params
    from cmrobot.rigid.payload import check_rated

    mass = payload_kg or pattern.box_mass_kg
    box = Payload(mass, box_m=tuple(pattern.box_m.tolist()))
    if not workspace:
        resolved = resolve_params(params or {})
        for config in configs:
            check_config(config)
        check_rated(box, resolved, allow_overload=allow_overload)
        return
    for config in configs:
        robot = load(config, payload=box, allow_overload=allow_overload, **(params or {}))
        solve_pattern(robot, pattern)
