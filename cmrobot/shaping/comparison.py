"""The shapers compared on the pallet cycle (:mod:`cmrobot.motion.cycle`), for A-D, on the
legs the cycle waits for, loaded and empty.

Legs evaluated (the cycle's own planners and settings, :func:`cmrobot.motion.cycle.pallet_cycle`):

* **loaded**: the *lower* leg of each evaluated box (the gripper releases only once A13 has
  settled: the settle wait), carrying the heaviest payload asked, started with the vibration
  the same strategy's lift and travel left (the legs follow each other without a pause, as
  in the cycle);
* **empty**: the *approach* leg (above the pick -> pick, empty; the same for every box), where
  the next grip happens.

Strategies (each applied to every leg of the box, so the delay of every leg is paid; the
flexible response is computed on the two legs above):

======================= ==================================================================
``unshaped``            the planned move (on its uniform grid, the same pipeline as the others)
``scurve``              jerk-limited S-curve, jerk time = one period of the leg's first mode
                        (the move convolved with a uniform window of that period)
``fixed_zv/zvd``        ZV / ZVD tuned once, empty, at the pattern's centre (first in-plane mode)
``scheduled_zv/zvd/ei`` designed per leg from the mode map at its end pose and payload
``robust``              minimax (:func:`~cmrobot.shaping.design.robust_shaper`) over the
                        pattern's poses x payloads (every place and the pick, each payload):
                        one shaper for a controller that cannot schedule
======================= ==================================================================

For each: the peak residual at A13 after the leg and its settling time, the flexible
response's own (:func:`cmrobot.fem.settling_time`, the one rule, on the envelope of A13's
deflection after the leg, tolerance ``tolerance_m``), and cycles per hour with the
settle waits: box time = the cycle's legs (lift, travel, lower, retreat, return, approach,
planned as the cycle plans them, for the evaluated boxes) + grip and release dwells + the
delay of every leg's shaper + the settle wait after the lower leg.

Only what the report needs is computed: the boxes evaluated are the first and the last box
placed (``boxes="extremes"``, the default: opposite corners of the pattern), the corners
(``"corners"``: up to 8 boxes, the extremes of rows, columns and layers) or all of them;
the mode maps come from the disk cache (:func:`~cmrobot.shaping.schedule.mode_map`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import ShapingError
from cmrobot.shaping.design import design_shaper, residual_at, robust_shaper, scurve_shaper
from cmrobot.shaping.moves import shape_move, shaper_record
from cmrobot.shaping.schedule import ModeMap, mode_map, scheduled_shaper
from cmrobot.shaping.shaper import Shaper, impulse_sequence

__all__ = ["BOX_SELECTIONS", "STRATEGIES", "ConfigComparison", "LegResult", "ScheduleCheck", "compare_config", "compare_shapers",
           "schedule_check", "workspace_residual"]

#: Strategies in report order, with a label.
STRATEGIES = {
    "unshaped": "unshaped",
    "scurve": "S-curve (jerk time = first period)",
    "fixed_zv": "fixed ZV (empty, centre)",
    "fixed_zvd": "fixed ZVD (empty, centre)",
    "scheduled_zv": "scheduled ZV",
    "scheduled_zvd": "scheduled ZVD",
    "scheduled_ei": "scheduled EI (5 %)",
    "robust": "robust minimax",
}
#: Which boxes are evaluated: the first and the last box placed (opposite corners of the pattern),
#: the (up to 8) corners of rows x columns x layers, or every box.
BOX_SELECTIONS = ("extremes", "corners", "all")
#: EI tolerance of the scheduled EI [-].
EI_TOLERANCE = 0.05


@dataclass(frozen=True)
class LegResult:
    """One strategy on one evaluated leg.

    Attributes:
        box: (row, column, layer) of the box, or None for the approach leg.
        leg: ``"lower"`` (loaded) or ``"approach"`` (empty).
        strategy: A key of :data:`STRATEGIES`.
        payload_kg: Payload carried [kg].
        delay_s: Delay the shaping adds to this leg [s].
        peak_residual_m: Largest |A13 deflection| after the leg [m].
        settle_s: Settling time after the leg [s] (fem.settling_time rule; 0 if never out of tolerance).
        first_hz: First in-plane frequency at the leg's end (mode map) [Hz].
        shaper: The shaper's record (kind, impulses, designs).
    """

    box: tuple | None
    leg: str
    strategy: str
    payload_kg: float
    delay_s: float
    peak_residual_m: float
    settle_s: float
    first_hz: float
    shaper: dict


@dataclass(frozen=True)
class ConfigComparison:
    """The strategies on one configuration.

    Attributes:
        config: Configuration name.
        payload_kg: Payload of the loaded legs [kg].
        legs: Every :class:`LegResult`.
        box_time_s: ``{strategy: mean time per evaluated box [s]}`` (legs + dwells + delays + wait).
        delay_per_box_s: ``{strategy: mean shaping delay per box over its six legs [s]}``.
        fixed: The fixed ZV shaper's record (tuned empty at the pattern's centre).
        robust: The robust shaper's record and its worst V over the box.
        mode_map: The :class:`ModeMap` used.
        settings: Rate, modes, tolerance, boxes, elapsed time.
    """

    config: str
    payload_kg: float
    legs: tuple
    box_time_s: dict
    delay_per_box_s: dict
    fixed: dict
    robust: dict
    mode_map: ModeMap = field(repr=False)
    settings: dict = field(default_factory=dict)

    def cycles_per_hour(self, strategy: str) -> float:
        """Boxes per hour with the settle waits."""
        return 3600.0 / self.box_time_s[strategy]

    def summary(self, strategy: str) -> dict:
        """JSON-ready figures of one strategy (SI units)."""
        loaded = [r for r in self.legs if r.strategy == strategy and r.leg == "lower"]
        empty = [r for r in self.legs if r.strategy == strategy and r.leg == "approach"]
        return {"strategy": strategy, "label": STRATEGIES[strategy],
                "loaded_peak_residual_m": max(r.peak_residual_m for r in loaded),
                "loaded_mean_settle_s": float(np.mean([r.settle_s for r in loaded])),
                "loaded_max_settle_s": max(r.settle_s for r in loaded),
                "empty_peak_residual_m": max(r.peak_residual_m for r in empty),
                "empty_settle_s": max(r.settle_s for r in empty),
                "lower_delay_s": float(np.mean([r.delay_s for r in loaded])),
                "delay_per_box_s": self.delay_per_box_s[strategy], "box_time_s": self.box_time_s[strategy],
                "cycles_per_hour": self.cycles_per_hour(strategy)}


def _selected(places, boxes: str):
    if boxes not in BOX_SELECTIONS:
        raise ShapingError(f"boxes = {boxes!r} must be one of {', '.join(BOX_SELECTIONS)}")
    if boxes == "all":
        return list(places)
    if boxes == "extremes":
        return [places[0], places[-1]] if len(places) > 1 else list(places)
    index = np.array([p.index for p in places])
    lo, hi = index.min(axis=0), index.max(axis=0)
    corners = {(r, c, layer) for r in (lo[0], hi[0]) for c in (lo[1], hi[1]) for layer in (lo[2], hi[2])}
    return [p for p in places if tuple(int(v) for v in p.index) in corners]


def _settle(response) -> tuple[float, float]:
    """(peak residual [m], settling time [s]) of A13 after the move: the flexible response's own
    (``fem.settling_time`` on its envelope, over a record that runs on past it: one rule)."""
    if not np.isfinite(response.settle_s):
        raise ShapingError(f"the residual after the move has not settled to +-{response.tolerance_m:.3g} m within "
                           f"{response.t_s[-1] - response.move_end_s:.3g} s; raise the tolerance or shorten the move")
    return float(response.peak_residual_m), float(response.settle_s)


IDENTITY = impulse_sequence([0.0], [1.0])


def _check_modes(modes) -> None:
    """ShapingError unless ``modes`` names one or both of :data:`~cmrobot.shaping.schedule.MODES`, each once
    (a mode named twice would convolve its shaper with itself: a longer shaper than asked)."""
    from cmrobot.shaping.schedule import MODES

    modes = list(modes) if isinstance(modes, (list, tuple)) else [modes]
    if not modes or any(m not in MODES for m in modes) or len(set(modes)) != len(modes):
        raise ShapingError(f"modes {modes!r} must name one or both of {', '.join(MODES)}, each once "
                           "(e.g. in_plane, or in_plane,lateral for a multi-mode shaper)")


def _payload_axis(payloads_kg) -> np.ndarray:
    """The mode maps' payloads [kg], sorted; ShapingError on an empty, non-finite, negative or repeated one."""
    try:
        payloads = np.asarray(payloads_kg, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ShapingError(f"payloads_kg = {payloads_kg!r} must be masses in kg, e.g. (0, 20)") from exc
    if payloads.size == 0 or not np.isfinite(payloads).all() or (payloads < 0).any():
        raise ShapingError(f"payloads_kg = {payloads.tolist()} must be one or more finite masses >= 0 kg, e.g. (0, 20)")
    if np.unique(payloads).size != payloads.size:
        raise ShapingError(f"payloads_kg = {payloads.tolist()} names a payload twice; give each mass once, e.g. (0, 20)")
    return np.sort(payloads)


def compare_config(config: str, pattern, *, params: dict | None = None, payloads_kg=(0.0, 20.0), tolerance_m: float = 1e-4,
                   rate_hz: float = 500.0, n_modes: int = 20, boxes: str = "extremes", grid: int = 9,
                   modes=("in_plane",), strategies=tuple(STRATEGIES), allow_overload: bool = False) -> ConfigComparison:
    """The strategies of :data:`STRATEGIES` on ``config`` (module docstring).

    Args:
        config: ``"A"``..``"D"``.
        pattern: A :class:`~cmrobot.motion.pattern.PalletPattern`.
        params: Parameter overrides.
        payloads_kg: Payloads of the mode map [kg]; the loaded legs carry the heaviest.
        tolerance_m: Settling tolerance of A13 [m].
        rate_hz, n_modes: Sampling rate of the legs [Hz] and modes of the flexible responses.
        boxes: ``"extremes"`` (default), ``"corners"`` or ``"all"``.
        grid: Points per axis of the mode map.
        modes: Modes the ZV/ZVD/EI shapers cancel (``"in_plane"``, ``"lateral"``): one or both.
        strategies: Keys of :data:`STRATEGIES` to evaluate (``"unshaped"`` is always included).
    """
    from cmrobot.motion.cartesian import cartesian_segment
    from cmrobot.motion.cycle import check_cycle_input, check_cycle_settings
    from cmrobot.motion.flexible import flexible_response
    from cmrobot.motion.limits import drive_limits
    from cmrobot.motion.moves import point_to_point
    from cmrobot.motion.pattern import solve_pattern_once
    from cmrobot.rigid.cache import robot_for
    from cmrobot.rigid.payload import Payload

    started = time.perf_counter()
    unknown = [s for s in strategies if s not in STRATEGIES]
    if unknown:
        raise ShapingError(f"strategies {unknown} are not among {', '.join(STRATEGIES)}")
    strategies = ["unshaped", *[s for s in STRATEGIES if s in strategies and s != "unshaped"]]
    check_cycle_settings(tolerance_m=tolerance_m, rate_hz=rate_hz, n_modes=n_modes, residual_legs="lower",
                         waypoints=7, gridpoints=30)
    _check_modes(modes)
    payloads = _payload_axis(payloads_kg)
    mass = float(payloads.max())
    check_cycle_input([config], pattern, params=params, payload_kg=mass if mass > 0 else None, allow_overload=allow_overload,
                      workspace=False)
    box_m = tuple(pattern.box_m.tolist())
    mmap = mode_map(config, params=params, payloads_kg=payloads, box_m=box_m, grid=grid)
    empty = robot_for(config, params or {})
    loaded = robot_for(config, params or {}, payload=Payload(mass, box_m=box_m, name="pallet box")) if mass > 0 else empty
    limits = drive_limits(loaded.params)
    pick, above_pick, places = solve_pattern_once(loaded, pattern)
    chosen = _selected(places, boxes)
    dt = 1.0 / rate_hz

    # the fixed shapers: tuned once, empty, at the pattern's centre
    centre = np.mean([p.place_host_rad for p in places], axis=0)
    f_centre = float(mmap.lookup(centre, 0.0, "in_plane")[0])
    z_centre = float(mmap.damping_ratio(f_centre))
    fixed = {"fixed_zv": design_shaper("zv", f_centre, z_centre), "fixed_zvd": design_shaper("zvd", f_centre, z_centre)}
    # the robust shaper: minimax over the pattern's poses x payloads
    poses = np.array([pick, above_pick, *[p.place_host_rad for p in places], *[p.above_host_rad for p in places]])
    box_f = np.concatenate([mmap.lookup(poses, m, "in_plane") for m in payloads])
    robust = robust_shaper(box_f, mmap.damping_ratio(box_f), n_impulses=4, max_duration_s=1.0 / box_f.min())

    def shaper_for(strategy: str, end_host, payload: float) -> Shaper:
        if strategy == "unshaped":
            return IDENTITY
        if strategy in fixed:
            return fixed[strategy]
        if strategy == "robust":
            return robust
        f_first = min(float(mmap.lookup(end_host, payload, m)[0]) for m in ("in_plane", "lateral"))
        if strategy == "scurve":
            return scurve_shaper(f_first, dt_s=dt)
        kind = strategy.split("_", 1)[1]
        return scheduled_shaper(mmap, end_host, payload, kind=kind, modes=modes, tolerable_vibration=EI_TOLERANCE)

    def respond(traj, robot, strategy, end_host, payload, initial=None):
        shaper = shaper_for(strategy, end_host, payload)
        shaped = shape_move(traj, shaper, robot=robot, limits=limits)
        return shaper, shaped, flexible_response(robot, shaped.trajectory, n_modes=n_modes, tolerance_m=tolerance_m, initial=initial)

    def evaluate(traj, robot, payload, end_host, box, leg, initial=None):
        first = float(mmap.lookup(end_host, payload, "in_plane")[0])
        out = []
        for strategy in strategies:
            shaper, shaped, response = respond(traj, robot, strategy, end_host, payload,
                                               None if initial is None else initial[strategy])
            peak, settle = _settle(response)
            out.append(LegResult(box, leg, strategy, payload, shaped.delay_s, peak, settle, first, shaper_record(shaper)))
        return out

    up = np.array([0.0, 0.0, pattern.approach_height_m])
    plan = {"waypoints": 7, "gridpoints": 30, "rate_hz": rate_hz, "limits": limits}
    lift = cartesian_segment(loaded, pattern.pick_m, pattern.pick_m + up, yaw_rad=pattern.pick_yaw_rad, host_guess_rad=pick, **plan)
    approach = cartesian_segment(empty, pattern.pick_m + up, pattern.pick_m, yaw_rad=pattern.pick_yaw_rad,
                                 host_guess_rad=above_pick, **plan)
    legs = evaluate(approach, empty, 0.0, pick, None, "approach")
    # the lift, the travel and the lower leg follow each other without a pause (as in the cycle): each
    # strategy's lower leg starts with the vibration its own shaped travel left, that one with its lift's
    lifted = {s: respond(lift, loaded, s, above_pick, mass)[2].final_state for s in strategies}
    box_times = {s: [] for s in strategies}
    delays = {s: [] for s in strategies}
    for place in chosen:
        travel = point_to_point(loaded, above_pick, place.above_host_rad, host=True, rate_hz=rate_hz, limits=limits)
        lower = cartesian_segment(loaded, place.above_m, place.place_m, yaw_rad=place.yaw_rad,
                                  host_guess_rad=place.above_host_rad, **plan)
        retreat = cartesian_segment(empty, place.place_m, place.above_m, yaw_rad=place.yaw_rad,
                                    host_guess_rad=place.place_host_rad, **plan)
        back = point_to_point(empty, place.above_host_rad, above_pick, host=True, rate_hz=rate_hz, limits=limits)
        carried = {s: respond(travel, loaded, s, place.above_host_rad, mass, lifted[s])[2].final_state for s in strategies}
        results = evaluate(lower, loaded, mass, place.place_host_rad, tuple(int(v) for v in place.index), "lower", carried)
        legs += results
        moves = sum(t.duration_s for t in (lift, travel, lower, retreat, back, approach))
        ends = ((above_pick, mass), (place.above_host_rad, mass), (place.place_host_rad, mass),
                (place.above_host_rad, 0.0), (above_pick, 0.0), (pick, 0.0))
        for r in results:
            delay = sum(_rounded(shaper_for(r.strategy, h, m).duration_s, dt) for h, m in ends)
            delays[r.strategy].append(delay)
            box_times[r.strategy].append(moves + pattern.grip_dwell_s + pattern.release_dwell_s + delay + r.settle_s)
    settings = {"rate_hz": rate_hz, "n_modes": n_modes, "tolerance_m": tolerance_m, "boxes": boxes,
                "boxes_evaluated": [list(map(int, p.index)) for p in chosen], "grid": grid, "modes": list(modes),
                "payloads_kg": payloads.tolist(), "elapsed_s": time.perf_counter() - started}
    return ConfigComparison(
        empty.config, mass, tuple(legs), {s: float(np.mean(v)) for s, v in box_times.items()},
        {s: float(np.mean(v)) for s, v in delays.items()},
        {**shaper_record(fixed["fixed_zv"]), "centre_host_rad": centre.tolist(), "frequency_hz": f_centre},
        _robust_record(robust, box_f, mmap.damping_ratio),
        mmap, settings)


#: Frequencies [Hz] on which the robust shaper's V is checked between its design points.
ROBUST_CHECK_POINTS = 401


def _robust_record(robust: Shaper, box_f: np.ndarray, damping_ratio) -> dict:
    """The robust shaper's record: its worst V at the design points ``box_f`` [Hz] (the pattern's
    poses x payloads), and its worst V between them, on :data:`ROBUST_CHECK_POINTS` frequencies
    spaced geometrically over their range (an intermediate payload's mode lies there, which the
    minimax does not cover), with the frequency where it is; ``damping_ratio`` maps Hz to zeta."""
    between = np.geomspace(box_f.min(), box_f.max(), ROBUST_CHECK_POINTS)
    v_between = residual_at(robust, between, damping_ratio(between))
    k = int(np.argmax(v_between))
    return {**shaper_record(robust), "worst_v": float(residual_at(robust, box_f, damping_ratio(box_f)).max()),
            "frequency_range_hz": [float(box_f.min()), float(box_f.max())],
            "worst_v_between": float(v_between[k]), "worst_v_between_hz": float(between[k])}


def _rounded(duration_s: float, dt_s: float) -> float:
    """A shaper's delay on a move sampled every ``dt_s``: its duration rounded up to the step."""
    return dt_s * math.ceil(duration_s / dt_s - 1e-9)


def compare_shapers(configs, pattern, *, progress: bool | None = None, **options) -> dict:
    """``{config: compare_config(config, pattern, **options)}``, with a progress bar over the
    configurations (``progress``: None = only on a terminal)."""
    from cmrobot.progress import progress_bar

    configs = list(configs)
    out = {}
    with progress_bar(total=len(configs), desc="shapers on the pallet cycle", unit="config", enabled=progress) as bar:
        for c in configs:
            out[c] = compare_config(c, pattern, **options)
            bar.update(1)
    return out


def workspace_residual(comparison: ConfigComparison, shaper: Shaper | None = None) -> np.ndarray:
    """V [-] of ``shaper`` (default: the fixed ZV of the comparison) on the first in-plane
    mode at every node of the mode map, (k payloads, n2, n3)."""
    mmap = comparison.mode_map
    if shaper is None:
        shaper = impulse_sequence(comparison.fixed["times_s"], comparison.fixed["amplitudes"])
    f = mmap.in_plane_hz
    return residual_at(shaper, f, mmap.damping_ratio(f))


@dataclass(frozen=True)
class ScheduleCheck:
    """The scheduled shaper against the true modes on a finer grid (its nodes and the
    midpoints between the map's nodes, where the interpolation errs most).

    Attributes:
        config: Configuration name.
        kind: The shaper design (``"zv"``, ...).
        payloads_kg: Payloads checked [kg].
        residual: V [-] at every fine node, (k, 2 n - 1, 2 n - 1): the shaper designed from the
            interpolated map, on the true mode of the fine map.
        delay_ratio: The shaper's duration over the true damped period of the mode it cancels.
        fine_grid: Points per axis of the fine grid.
    """

    config: str
    kind: str
    payloads_kg: np.ndarray
    residual: np.ndarray
    delay_ratio: np.ndarray
    fine_grid: int

    @property
    def worst(self) -> float:
        """Largest V [-] over the fine grid x payloads."""
        return float(self.residual.max())


def schedule_check(coarse: ModeMap, *, kind: str = "zv", params: dict | None = None, box_m=None) -> ScheduleCheck:
    """Check the scheduled ``kind`` shaper of ``coarse`` (first in-plane mode) on the grid of
    ``2 n - 1`` points per axis (its mode map computed once and cached like the coarse one;
    ``box_m`` [m] default: the coarse map's payload box, so both maps carry the same payload)."""
    n = int(coarse.settings["grid"])
    box_m = tuple(coarse.settings["box_m"]) if box_m is None else box_m
    fine = mode_map(coarse.config, params=params, payloads_kg=coarse.payloads_kg, box_m=box_m, grid=2 * n - 1,
                    theta1_rad=coarse.settings["theta1_rad"], theta4_rad=coarse.settings["theta4_rad"],
                    n_modes=coarse.settings["n_modes"])
    a2, a3 = np.meshgrid(fine.axis2_rad, fine.axis3_rad, indexing="ij")
    host = np.zeros((a2.size, 4))
    host[:, 1], host[:, 2] = a2.ravel(), a3.ravel()
    residual = np.empty(fine.in_plane_hz.shape)
    ratio = np.empty_like(residual)
    for k, mass in enumerate(fine.payloads_kg):
        f_true = fine.in_plane_hz[k].ravel()
        z_true = fine.damping_ratio(f_true)
        f_map = coarse.lookup(host, mass, "in_plane")
        v, d = [], []
        for fs, ft, zt in zip(f_map, f_true, z_true):
            shaper = design_shaper(kind, fs, float(coarse.damping_ratio(fs)), tolerable_vibration=EI_TOLERANCE)
            v.append(float(residual_at(shaper, ft, zt)))
            d.append(shaper.duration_s * ft * math.sqrt(1.0 - zt * zt))
        residual[k] = np.reshape(v, a2.shape)
        ratio[k] = np.reshape(d, a2.shape)
    return ScheduleCheck(coarse.config, kind, fine.payloads_kg, residual, ratio, 2 * n - 1)
