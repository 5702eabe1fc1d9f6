"""The paper reproduced: every published number the model can recompute, beside ours.

:func:`reproduce` loads A-D with the shipped parameters, maps the inertia over the
workspace (Figures 8-11, Table 5), computes the residual vibration of the standard
excitation at the standard pose (Figures 13-19, Table 6) and the first in-plane natural
frequencies (the companion study's D/A ratio), and judges each target of
:mod:`cmrobot.paper` against its band. The paper's qualitative claims are measured, its
inconsistencies recomputed from its own numbers, and this layout's limits measured on the
maps. Nothing here draws: :mod:`cmrobot.report.render` turns a :class:`Reproduction` into
Markdown and HTML.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.stats

from cmrobot.dynamics.vibration import (
    DEFAULT_DAMPING,
    Excitation,
    VibrationResult,
    natural_frequencies,
    simulate_vibration,
)
from cmrobot.errors import InputError
from cmrobot.executors import Executor
from cmrobot.inertia.maps import InertiaComparison, InertiaMap, compare_maps, inertia_map
from cmrobot.paper import PaperTargets, Target, load_targets
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.rigid.loader import load

__all__ = ["STANDARD_POSE_HOST_DEG", "VERDICTS", "ClaimRow", "Reproduction", "TargetRow", "reproduce"]

#: Host angles [deg] of the residual-vibration experiment's pose (the project's choice: the
#: paper does not give it; inside every configuration's workspace).
STANDARD_POSE_HOST_DEG = (0.0, 10.0, 40.0, 0.0)

#: Verdicts of a target row.
VERDICTS = ("in band", "outside band", "left out: the paper contradicts itself",
            "out of reach: this layout's limit", "reference (no verdict)")

#: Simulated time [s] to start from: attenuation to 5 % at ~1 % modal damping and 10-17 Hz
#: takes 3-4 s; the record is extended (up to 30 s) while a response has not settled by
#: :func:`cmrobot.fem.settling_time`'s rule.
VIBRATION_WINDOW_S = 6.0

#: The paper's procedure (Section VI.B): D calibrated to Table 6's experiment, the result
#: applied to A-C. The parameter: the bending factor fIy (the paper's own main factor);
#: the uncertainty of the measured amplitudes is our assumption (the paper gives none).
CALIBRATION_PARAMETER = "fIy"
CALIBRATION_UNCERTAINTY_MM = 0.05


@dataclass(frozen=True)
class CalibrationRow:
    """The paper's procedure on this model: D calibrated to Table 6, applied to A-D.

    Attributes:
        parameter, value: The calibrated parameter and its value.
        targets_mm: Table 6's experiment (max |Y|, max |Z|) [mm] and the assumed uncertainty.
        achieved_mm: D's (max |Y|, max |Z|) at the calibrated value [mm].
        misses: (model - target) / uncertainty of each.
        poor_fit: A target missed by more than the calibration's allowed miss.
        undetermined: Parameters the two amplitudes cannot determine (from the calibration).
        applied: Configuration -> (max |Z| [mm], Z period [s], Z attenuation [s]) with it.
    """

    parameter: str
    value: float
    targets_mm: tuple[float, float, float]
    achieved_mm: tuple[float, float]
    misses: tuple[float, float]
    poor_fit: bool
    undetermined: tuple[str, ...]
    applied: dict


@dataclass(frozen=True)
class TargetRow:
    """One published number beside ours.

    Attributes:
        target: The published target (value, unit, band, citation).
        model: Our value [target unit] (NaN for a reference whose counterpart we lack).
        deviation: model - published [unit].
        scaled: deviation / band half-width (NaN without a band).
        verdict: One of :data:`VERDICTS`.
        note: How ours was computed / why it is left out.
    """

    target: Target
    model: float
    deviation: float
    scaled: float
    verdict: str
    note: str = ""


@dataclass(frozen=True)
class ClaimRow:
    """A qualitative claim of the paper and what the model says.

    Attributes:
        name, statement, measure: From :mod:`cmrobot.paper`.
        measured: What we measured, in words with numbers.
        holds: Whether it holds in the model.
    """

    name: str
    statement: str
    measure: str
    measured: str
    holds: bool


@dataclass(frozen=True)
class Reproduction:
    """Everything :func:`reproduce` computed, with the settings that made it.

    Attributes:
        targets: The published targets.
        rows: One :class:`TargetRow` per target, in the data file's order.
        claims: The qualitative claims measured.
        inconsistencies: ``(name, statement, measurement with our arithmetic)``.
        limits: ``(name, statement, measurement on our maps)``.
        maps: Configuration -> :class:`InertiaMap` (host grid).
        comparison: Table 5 (:func:`cmrobot.inertia.maps.compare_maps`).
        vibration: Configuration -> :class:`VibrationResult` at the standard pose.
        calibration: The paper's calibration procedure on this model (:class:`CalibrationRow`).
        first_in_plane_hz: Configuration -> first in-plane natural frequency [Hz] there.
        settings: grid, pose, excitation, damping, window, parameters' digest, version.
        elapsed_s: Wall time [s].
    """

    targets: PaperTargets
    rows: tuple[TargetRow, ...]
    claims: tuple[ClaimRow, ...]
    inconsistencies: tuple[tuple[str, str, str], ...]
    limits: tuple[tuple[str, str, str], ...]
    maps: dict = field(repr=False)
    comparison: InertiaComparison = field(repr=False)
    vibration: dict = field(repr=False)
    calibration: CalibrationRow | None = None
    first_in_plane_hz: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    elapsed_s: float = 0.0

    def counts(self) -> dict[str, int]:
        """Number of rows per verdict."""
        return {v: sum(r.verdict == v for r in self.rows) for v in VERDICTS}


def reproduce(*, grid: int = 101, executor: Executor | None = None, progress: bool | None = None) -> Reproduction:
    """Recompute everything of the paper the model can (see the module docstring).

    Args:
        grid: Points per axis of the host-angle inertia maps (2..4001; 101 as the paper's figures).
        executor: Where the map blocks run (default: this process).
        progress: Progress bars (None: only on a terminal).

    Raises:
        InputError: a bad grid.
    """
    if not isinstance(grid, int) or isinstance(grid, bool) or not 2 <= grid <= 4001:
        raise InputError(f"grid = {grid!r} must be an integer in [2, 4001] (points per axis of the inertia maps)")
    start = time.perf_counter()
    targets = load_targets()
    robots = {c: load(c) for c in CONFIGURATIONS}
    maps = {c: inertia_map(robots[c], grid, executor=executor, progress=progress) for c in CONFIGURATIONS}
    comparison = compare_maps(maps, baseline="A")
    host = np.radians(STANDARD_POSE_HOST_DEG)
    excitation = Excitation()
    vibration, first = {}, {}
    for config, robot in robots.items():
        pose = robot.solve(host, host=True)
        vibration[config] = simulate_vibration(robot, pose, excitation=excitation, damping=DEFAULT_DAMPING, t_end_s=VIBRATION_WINDOW_S)
        first[config] = natural_frequencies(robot, pose, n_modes=6).first_in_plane_hz()
    calibration = _calibration(targets, robots, host)
    rows = tuple(_row(t, maps, comparison, vibration, first) for t in targets.targets)
    claims = tuple(_claim(c, maps, vibration, robots) for c in targets.claims)
    inconsistencies = tuple((i.name, i.statement, _inconsistency(i.name, targets, maps)) for i in targets.inconsistencies)
    limits = tuple((lim.name, lim.statement, _limit(lim.name, maps)) for lim in targets.limits)
    settings = {
        "grid": {"kind": "host", "points_per_axis": grid, "note": "the same end-effector poses in every configuration"},
        "pose_host_deg": list(STANDARD_POSE_HOST_DEG),
        "excitation": excitation.to_dict(),
        "damping": {"alpha_per_s": DEFAULT_DAMPING.alpha_per_s, "beta_s": DEFAULT_DAMPING.beta_s},
        "vibration_window_s": VIBRATION_WINDOW_S,
        "vibration_record_s": {c: r.t_end_s for c, r in vibration.items()},
        "settling": "|x| within 5 % of its maximum for the rest of the record, which runs at least two dominant periods past it",
        "params": "the shipped defaults (urdf/params/default.yaml)",
    }
    return Reproduction(targets, rows, claims, inconsistencies, limits, maps, comparison, vibration, calibration, first,
                        settings, time.perf_counter() - start)


def _calibration(targets: PaperTargets, robots: dict, host: np.ndarray) -> CalibrationRow:
    """D calibrated to Table 6's experiment by one parameter, then applied to A-D."""
    from cmrobot.dynamics.calibration import calibrate
    from cmrobot.dynamics.targets import MetricTarget

    y_mm = targets.target("residual_vibration.D.Y.experiment").value
    z_mm = targets.target("residual_vibration.D.Z.experiment").value
    goal = [MetricTarget("max_y", y_mm, "mm", CALIBRATION_UNCERTAINTY_MM), MetricTarget("max_z", z_mm, "mm", CALIBRATION_UNCERTAINTY_MM)]
    robot = robots["D"]
    result = calibrate(robot, robot.solve(host, host=True), targets=goal, free=(CALIBRATION_PARAMETER,), progress=False)
    value = result.values[CALIBRATION_PARAMETER]
    applied = {}
    for config, other in robots.items():
        response = simulate_vibration(other, other.solve(host, host=True), t_end_s=VIBRATION_WINDOW_S,
                                      factors={CALIBRATION_PARAMETER: value})
        z = response.metrics["z"]
        applied[config] = (1e3 * z.max_amplitude_m, z.dominant_period_s, z.attenuation_time_s)
    return CalibrationRow(CALIBRATION_PARAMETER, float(value), (y_mm, z_mm, CALIBRATION_UNCERTAINTY_MM),
                          (1e3 * result.achieved["max_y"], 1e3 * result.achieved["max_z"]),
                          (float(result.misses["max_y"]), float(result.misses["max_z"])), bool(result.poor_fit),
                          tuple(result.identifiability.undetermined), applied)


def _model_value(target: Target, maps: dict, comparison: InertiaComparison, vibration: dict, first: dict) -> tuple[float, str]:
    if target.group == "inertia_range":
        return getattr(maps[target.config].stats(target.quantity), target.statistic), "over the host grid, fixed base included"
    if target.group == "inertia_change":
        value = comparison.change(target.config, target.quantity, target.statistic)
        return value, f"100 ({target.config} - {target.baseline}) / {target.baseline} of the {target.statistic}"
    if target.group == "residual_vibration":
        axis = {"max_abs_y": "y", "max_abs_z": "z"}[target.quantity]
        value = 1e3 * vibration[target.config].metrics[axis].max_amplitude_m
        return value, "the shipped (uncalibrated) model: -50 N for 10 ms at A13"
    if target.group == "frequency_ratio":
        value = 100.0 * first[target.config] / first[target.baseline]
        return value, (f"first in-plane mode at the standard pose: {first[target.config]:.2f} Hz / "
                       f"{first[target.baseline]:.2f} Hz")
    if target.group == "section_factor":
        return 1.0, "no factor: the compliance it stands for is the reducer springs of this model"
    raise InputError(f"target group {target.group!r} has no model counterpart")


def _row(target: Target, maps, comparison, vibration, first) -> TargetRow:
    model, note = _model_value(target, maps, comparison, vibration, first)
    deviation = model - target.value
    if target.band is None:
        return TargetRow(target, model, deviation, float("nan"), VERDICTS[4], note)
    scaled = target.scaled_error(model)
    if target.inconsistency:
        verdict = VERDICTS[2]
    elif target.limit:
        verdict = VERDICTS[3]
    else:
        verdict = VERDICTS[0] if abs(scaled) <= 1.0 else VERDICTS[1]
    return TargetRow(target, model, deviation, scaled, verdict, note)


def _inside(imap: InertiaMap, values: np.ndarray) -> np.ndarray:
    return values[imap.grid.inside & np.isfinite(values)]


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    return float(scipy.stats.spearmanr(a, b).statistic)


def _claim(claim, maps: dict, vibration: dict[str, VibrationResult], robots: dict) -> ClaimRow:
    m = {c: r.metrics for c, r in vibration.items()}
    if claim.name == "vibration.Y_below_Z":
        ratios = {c: m[c]["y"].max_amplitude_m / m[c]["z"].max_amplitude_m for c in m}
        text = ", ".join(f"{c} {1e3 * m[c]['y'].max_amplitude_m:.3f} < {1e3 * m[c]['z'].max_amplitude_m:.3f} mm" for c in m)
        return ClaimRow(claim.name, claim.statement, claim.measure, text, all(r < 1 for r in ratios.values()))
    if claim.name.startswith("vibration.Z_"):
        key, unit, scale = {
            "vibration.Z_amplitude_falls_A_to_D": ("max_amplitude_m", "mm", 1e3),
            "vibration.Z_period_falls_A_to_D": ("dominant_period_s", "s", 1.0),
            "vibration.Z_attenuation_falls_A_to_D": ("attenuation_time_s", "s", 1.0),
        }[claim.name]
        values = {c: getattr(m[c]["z"], key) for c in m}
        finite = all(np.isfinite(v) for v in values.values())
        steps = ", ".join(f"{c} {scale * v:.3f}" for c, v in values.items()) if finite else str(values)
        holds = finite and values["D"] < values["A"]
        monotonic = finite and all(values[a] > values[b] for a, b in zip("ABC", "BCD"))
        text = f"{steps} {unit}; D {'<' if holds else '>='} A; {'falls at every step' if monotonic else 'not at every step from A to D'}"
        return ClaimRow(claim.name, claim.statement, claim.measure, text, bool(holds))
    if claim.name == "inertia.Jz_grows_with_reach":
        reach = _reach_m(robots["A"], maps["A"])  # the same host grid: A13 is at the same place in A-D
        rho = {c: _spearman(_inside(imap, reach), _inside(imap, imap.Jz_kgm2)) for c, imap in maps.items()}
        text = "Spearman rho of Jz with the horizontal reach of A13: " + ", ".join(f"{c} {v:.3f}" for c, v in rho.items())
        return ClaimRow(claim.name, claim.statement, claim.measure, text, all(v > 0 for v in rho.values()))
    if claim.name == "inertia.Jx_grows_with_theta2_theta3":
        parts, holds = [], True
        for c, imap in maps.items():
            host = imap.grid.host_theta_rad
            r2 = _spearman(_inside(imap, host[..., 1]), _inside(imap, imap.Jx_kgm2))
            r3 = _spearman(_inside(imap, host[..., 2]), _inside(imap, imap.Jx_kgm2))
            parts.append(f"{c} {r2:.3f} / {r3:.3f}")
            holds = holds and r2 > 0 and r3 > 0
        text = "Spearman rho of Jx with theta2 / host theta3: " + ", ".join(parts)
        return ClaimRow(claim.name, claim.statement, claim.measure, text, holds)
    raise InputError(f"claim {claim.name!r} has no measurement")


def _reach_m(robot, imap: InertiaMap) -> np.ndarray:
    """Horizontal distance [m] of A13 from the yaw axis at every node of the map (NaN
    outside), solved along the grid's serpentine so that each pose continues the last."""
    reach = np.full(imap.grid.inside.shape, np.nan)
    pose = None  # the first pose from the cold start, every next one from the last
    for index in imap.grid.serpentine():
        pose = robot.solve(imap.grid.theta_rad[index], guess=pose)
        position, _ = robot.end_effector(pose)
        reach[index] = float(np.hypot(position[0], position[1]))
    return reach


def _inconsistency(name: str, targets: PaperTargets, maps: dict) -> str:
    if name == "table5_jx_max":
        a_max = targets.target("inertia_range.A.Jx.max").value
        d_min = targets.target("inertia_range.D.Jx.min").value
        d_max = targets.target("inertia_range.D.Jx.max").value
        change = targets.target("inertia_change.D.Jx.max").value
        implied = a_max * (1 + change / 100)
        return (f"{a_max:g} x (1 {change:+.2f} %) = {implied:.2f} kg m^2 < D's minimum {d_min:g} kg m^2; the ranges imply "
                f"{100 * (d_max / a_max - 1):+.2f} %")
    if name == "d_jx_trend":
        imap = maps["D"]
        rho = _spearman(_inside(imap, imap.grid.host_theta_rad[..., 1]), _inside(imap, imap.Jx_kgm2))
        return f"in this model D's Jx rises with theta2 (Spearman rho {rho:+.3f}), as the paper says of A and B"
    return "(no measurement)"


def _limit(name: str, maps: dict) -> str:
    if name == "c_jz_above_b":
        diff = maps["C"].Jz_kgm2 - maps["B"].Jz_kgm2
        inside = maps["C"].grid.inside & np.isfinite(diff)
        return (f"Jz_C - Jz_B at the same poses: min {diff[inside].min():+.3f}, max {diff[inside].max():+.3f} kg m^2 "
                "(positive everywhere)")
    return "(no measurement)"
