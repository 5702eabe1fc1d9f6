"""Calibration of the beam model to residual-vibration targets: the paper's procedure.

The paper scales the section properties (A = fA A', Iy = fIy I'y, Iz = fIz I'z,
J = fJ J') and fits them, with the Rayleigh coefficients, to the residual vibration
measured at A13 (its Table 6). :func:`calibrate` does this for any subset of the
parameters of :data:`~cmrobot.dynamics.calibration_model.PARAMETERS` (section factors,
reducer stiffness, Rayleigh alpha and beta, pulse duration) against metric targets
(:mod:`~cmrobot.dynamics.targets`) and/or a reference time series. Parameters that are
not freed keep their defaults.

Procedure:

1. One simulation at the start (the defaults) chooses the windows: metrics are measured
   over a window no longer than they need (10 dominant periods for amplitudes, 20 for
   periods, twice the target for attenuation times).
2. **Identifiability first**: the scaled sensitivity matrix at the start is analysed
   (:mod:`~cmrobot.dynamics.identifiability`); a parameter without effect on the targets,
   or more parameters than independent target values, is an
   :class:`~cmrobot.errors.IdentifiabilityError` naming them, before any fitting.
3. Optionally a scrambled Sobol sample of the box (in ln p) replaces the start by its
   best point.
4. ``scipy.optimize.least_squares`` (trust-region reflective, bounds in ln p). A time
   series is fitted on growing windows: 3 dominant periods of the reference first, then
   doubling up to the whole record, each stage starting from the previous optimum. A
   residual over many periods is a comb of local minima in every frequency-changing
   parameter (one per period of phase slip): fitted over 30 periods, a start 2 % off in
   frequency is already in the wrong one; over 3 periods the basin is ten times wider.
5. At the optimum: the misses of every target in uncertainties, the sensitivity matrix
   again (central differences) and what it cannot determine.

The work is bounded before it starts: ``max_evaluations`` simulations (each one
:func:`~cmrobot.dynamics.simulate_vibration`, ``modal-exact``) and ``max_time_s``; the
final sensitivity's 2 n + 1 simulations are reserved. A fit that spends its budget is
reported as not converged, with the reason.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cmrobot import fem
from cmrobot.dynamics.calibration_model import PARAMETERS, BudgetExhausted, CalibrationModel, default_values
from cmrobot.dynamics.identifiability import DEFAULT_MAX_RELATIVE_STD, Identifiability, analyse_sensitivity
from cmrobot.dynamics.signals import residual_start_s
from cmrobot.dynamics.targets import MetricTarget, SeriesTarget
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation, VibrationResult
from cmrobot.errors import IdentifiabilityError, InputError, translate_fem_errors
from cmrobot.progress import progress_bar
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["DEFAULT_FREE", "DEFAULT_MAX_EVALUATIONS", "DEFAULT_MAX_MISS", "DEFAULT_MAX_TIME_S", "Calibration", "calibrate",
           "identifiability_at"]

#: Parameters freed unless told: those a Y/Z response at theta1 = 0 can determine.
DEFAULT_FREE = ("fIy", "fA", "reducer_stiffness_nm_per_rad", "alpha_per_s", "beta_s")
#: Default budget: simulations and seconds.
DEFAULT_MAX_EVALUATIONS = 400
DEFAULT_MAX_TIME_S = 900.0
#: A fit is poor when a metric is missed by more than this many uncertainties, or the
#: RMS miss of a series axis exceeds it.
DEFAULT_MAX_MISS = 2.0
#: Wanted time step [s] when no reference asks for a finer one: the sampled max |x| is
#: then within (omega dt)^2 / 8 = 1.4e-5 of the true peak at 17 Hz.
DEFAULT_DT_S = 1e-4
#: Finite-difference step of least_squares' Jacobian, in ln p. The response is smooth,
#: but the eigen-solution leaves noise of ~1e-9 of it (a 1e-14 change of fIy moves a 2 s
#: series by that much): a step of 1e-6 lets that noise corrupt the weakest direction of
#: the Jacobian (the damping pair, 1/2000 of the largest singular value) and the fit stalls
#: 1e-5 from the truth; 1e-4 keeps noise / step at 1e-5 for a truncation error of ~1e-4.
_DIFF_STEP = 1e-4
#: Tolerances (ftol = xtol = gtol) of the early stages, which only bring the start nearer,
#: and of the last one; iterations allowed to an early stage (the last: 100).
_LOOSE, _TIGHT = 1e-4, 1e-10
_STAGE_ITERATIONS = 30


@dataclass(frozen=True)
class Calibration:
    """Outcome of :func:`calibrate`.

    Attributes:
        config: Configuration name.
        theta_deg, host_theta_deg: The pose (motor and host angles) [deg].
        free: Names of the fitted parameters.
        values: Every parameter's value at the optimum (fitted and kept) [units of
            :data:`PARAMETERS`].
        start: Every parameter's value at the start.
        bounds: ``name -> (lower, upper)`` of the free parameters.
        targets: The metric targets.
        series: The series target, or None.
        achieved: Model value of each metric target at the optimum [SI].
        misses: ``(model - target) / uncertainty`` of each metric target.
        series_rms: RMS of ``(model - reference) / uncertainty`` per axis (``"y"``, ``"z"``).
        identifiability: Analysis of the sensitivity matrix at the optimum.
        converged: least_squares stopped on its tolerances within the budget.
        status: Why it stopped (the reason when not converged).
        evaluations: Simulations used (the budget counts them all).
        elapsed_s: Wall time [s].
        stages: The fit stages in turn (``"features"``, ``"series to 0.3 s"``, ..., or ``"metrics"``).
        response: The model response at the optimum.
        fitted_series: ``(t_s, y_m, z_m)`` of the model at the reference's times, or None.
        settings: Everything else that made it (windows, time step, budget, seed ...).
        warnings: Things to look at (parameters on a bound, unsettled attenuation).
    """

    config: str
    theta_deg: list
    host_theta_deg: list
    free: tuple
    values: dict
    start: dict
    bounds: dict
    targets: tuple
    series: SeriesTarget | None
    achieved: dict
    misses: dict
    series_rms: dict
    identifiability: Identifiability
    converged: bool
    status: str
    evaluations: int
    elapsed_s: float
    stages: tuple
    response: VibrationResult = field(repr=False)
    fitted_series: tuple | None = field(repr=False)
    settings: dict = field(default_factory=dict)
    warnings: tuple = ()

    @property
    def poor_fit(self) -> bool:
        """A metric missed by more than ``max_miss`` uncertainties, or a series axis whose
        RMS miss exceeds it."""
        limit = self.settings["max_miss"]
        return any(abs(m) > limit for m in self.misses.values()) or any(r > limit for r in self.series_rms.values())

    @property
    def problems(self) -> list[str]:
        """Why the result should not be trusted (empty when it can)."""
        out = []
        if not self.converged:
            out.append(f"not converged: {self.status}")
        if self.poor_fit:
            limit = self.settings["max_miss"]
            worst = [f"{k} by {m:+.3g} uncertainties" for k, m in self.misses.items() if abs(m) > limit]
            worst += [f"series {a} by {r:.3g} uncertainties RMS" for a, r in self.series_rms.items() if r > limit]
            out.append(f"poor fit (limit {limit:g} uncertainties): misses {'; '.join(worst)}")
        if self.identifiability.undetermined:
            out.append(f"the targets cannot determine {', '.join(self.identifiability.undetermined)}")
        return out

    def to_dict(self) -> dict:
        """JSON-ready report (SI; infinite values as null)."""
        def clean(v):
            return None if isinstance(v, float) and not np.isfinite(v) else v

        return {
            "config": self.config, "theta_deg": self.theta_deg, "host_theta_deg": self.host_theta_deg,
            "free": list(self.free),
            "parameters": {name: {"value": clean(self.values[name]), "start": clean(self.start[name]), "unit": PARAMETERS[name].unit,
                                  "free": name in self.free, **({"bounds": list(self.bounds[name])} if name in self.free else {})}
                           for name in PARAMETERS},
            "targets": [dict(t.to_dict(), achieved_si=self.achieved[t.name], miss_uncertainties=self.misses[t.name])
                        for t in self.targets],
            "series": None if self.series is None else dict(self.series.to_dict(), rms_miss_uncertainties=self.series_rms),
            "identifiability": self.identifiability.to_dict(),
            "converged": self.converged, "status": self.status, "poor_fit": self.poor_fit, "problems": self.problems,
            "warnings": list(self.warnings), "evaluations": self.evaluations, "elapsed_s": self.elapsed_s,
            "stages": list(self.stages), "settings": self.settings,
        }


def _check_free(free, excitation: Excitation, locked: bool) -> tuple:
    names = tuple(free)
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown or not names:
        raise InputError(f"free parameters {list(names)}: choose among {', '.join(PARAMETERS)}")
    if len(set(names)) != len(names):
        raise InputError(f"free parameters {list(names)} name one twice")
    if "pulse_s" in names and excitation.kind not in ("rectangular", "half-sine"):
        raise InputError(f"pulse_s cannot be freed for a {excitation.kind!r} excitation: it has no pulse duration")
    if "reducer_stiffness_nm_per_rad" in names and locked:
        raise InputError("reducer_stiffness_nm_per_rad cannot be freed with locked joints (no reducer spring)")
    return names


def _check_bounds(names, start: Mapping, bounds: Mapping | None) -> dict:
    bounds = dict(bounds or {})
    stray = sorted(set(bounds) - set(names))
    if stray:
        raise InputError(f"bounds given for {stray}, which are not free (free: {', '.join(names)})")
    out = {}
    for name in names:
        lo, hi = bounds.get(name, (PARAMETERS[name].lower, PARAMETERS[name].upper))
        lo, hi = float(lo), float(hi)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
            raise InputError(f"bounds of {name} = ({lo!r}, {hi!r}) {PARAMETERS[name].unit} must be finite with 0 < lower < upper")
        if not (lo <= start[name] <= hi):
            raise InputError(f"{name} starts at {start[name]!r} {PARAMETERS[name].unit}, outside its bounds [{lo:g}, {hi:g}]; "
                             "widen the bounds or start elsewhere")
        out[name] = (lo, hi)
    return out


def _dominant_period_s(t_s, x) -> float:
    period = fem.residual_vibration(t_s, x).dominant_period_s
    if not (np.isfinite(period) and period > 0):
        raise InputError("the reference has no dominant period (it is zero or constant)")
    return float(period)


def _series_stages(series: SeriesTarget) -> tuple:
    """Windows of the series fit: 3 dominant periods of the reference, doubling, then all of it."""
    reference = series.reference
    dominant = reference.y_m if np.max(np.abs(reference.y_m)) > np.max(np.abs(reference.z_m)) else reference.z_m
    first = 3.0 * _dominant_period_s(reference.t_s, dominant)
    stages = []
    window = first
    while window < 0.75 * reference.duration_s:
        stages.append(window)
        window *= 2.0
    return tuple(stages) + (reference.duration_s,)


def _metric_window_s(targets, probe: VibrationResult) -> float:
    """Simulated time the metric targets need [s] (see the module docstring)."""
    periods = [m.dominant_period_s for m in probe.metrics.values() if np.isfinite(m.dominant_period_s)]
    periods += [t.value_si for t in targets if t.name.startswith("period")]
    big = max(periods)
    need = []
    for target in targets:
        if target.name.startswith("max"):
            need.append(10.0 * big)
        elif target.name.startswith("period"):
            need.append(20.0 * big)
        else:
            need.append(2.0 * target.value_si + 2.0 * big)
    return float(probe.metrics["z"].window_start_s + max(need))


@translate_fem_errors
def identifiability_at(robot: Robot, pose: Pose, values: Mapping[str, float] | None = None, *, targets: Sequence[MetricTarget] = (),
                       series: SeriesTarget | None = None, free: Sequence[str] = DEFAULT_FREE, excitation: Excitation | None = None,
                       damping: fem.RayleighDamping | None = None, locked: bool = False, dt_s: float | None = None,
                       window_s: float | None = None, max_relative_std: float = DEFAULT_MAX_RELATIVE_STD) -> Identifiability:
    """What ``targets`` / ``series`` can determine of ``free`` at the parameter ``values``
    (default: the defaults), without fitting: 2 n + 1 simulations.

    Args: as :func:`calibrate`; ``values`` overrides the defaults by name.
    """
    model, _, _ = _setup(robot, pose, targets=targets, series=series, free=free, excitation=excitation, damping=damping,
                         factors=None, locked=locked, dt_s=dt_s, window_s=window_s, max_evaluations=4 * len(tuple(free)) + 8,
                         max_time_s=float("inf"), overrides=values)
    window = model.series.reference.duration_s if model.series is not None else None
    sensitivity = model.sensitivity(model.start, window)
    return analyse_sensitivity(sensitivity, model.free, model.residual_labels(window), max_relative_std=max_relative_std)


def _setup(robot, pose, *, targets, series, free, excitation, damping, factors, locked, dt_s, window_s, max_evaluations,
           max_time_s, on_evaluation=None, overrides=None):
    """The calibration model, its start simulation and its time [s] (shared by calibrate and identifiability_at)."""
    targets = tuple(targets)
    if not targets and series is None:
        raise InputError("a calibration needs targets: metric targets and/or a reference series")
    if len({t.name for t in targets}) != len(targets):
        raise InputError(f"targets {[t.name for t in targets]} name one twice")
    excitation = excitation or Excitation()
    damping = DEFAULT_DAMPING if damping is None else damping
    names = _check_free(free, excitation, locked)
    start = default_values(robot, excitation, damping, factors)
    for name, value in (overrides or {}).items():
        if name not in PARAMETERS:
            raise InputError(f"parameter {name!r} unknown; parameters are {', '.join(PARAMETERS)}")
        start[name] = float(value)
    for name in names:
        if not (np.isfinite(start[name]) and start[name] > 0):
            raise InputError(f"{name} starts at {start[name]!r} {PARAMETERS[name].unit}; a free parameter must start > 0 "
                             "(the search is in ln p)")
    if dt_s is None:
        dt_s = min(DEFAULT_DT_S, series.reference.dt_s) if series is not None else DEFAULT_DT_S
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise InputError(f"dt_s = {dt_s!r} s must be finite and > 0")
    if not (isinstance(max_evaluations, (int, np.integer)) and max_evaluations >= 1):
        raise InputError(f"max_evaluations = {max_evaluations!r} must be an integer >= 1")
    if not (max_time_s > 0):
        raise InputError(f"max_time_s = {max_time_s!r} s must be > 0")
    probe_window = max([1.0] + [2.0 * t.value_si + 0.5 for t in targets if t.name.startswith("attenuation")]
                       + [20.0 * t.value_si for t in targets if t.name.startswith("period")])
    model = CalibrationModel(robot, pose, targets=targets, series=series, free=names, start=start, excitation=excitation,
                             dt_target_s=float(dt_s), metric_window_s=probe_window, locked=locked,
                             max_evaluations=max_evaluations, max_time_s=max_time_s, on_evaluation=on_evaluation)
    clock = time.perf_counter()
    probe = model.simulate(start, max(probe_window, series.reference.duration_s if series is not None else 0.0))
    seconds = time.perf_counter() - clock
    if targets:
        model.metric_window_s = _metric_window_s(targets, probe) if window_s is None else float(window_s)
        load_end = probe.metrics["z"].window_start_s
        if not (np.isfinite(model.metric_window_s) and model.metric_window_s > load_end + 10 * model.dt_s(start)):
            raise InputError(f"window_s = {window_s!r} s must extend past the end of the load ({load_end:g} s) by 10 steps")
    if series is not None and series.reference.clock == "residual":
        model.series_margin_s = 2.0 * residual_start_s(probe.t_s, probe.y_m, probe.z_m)[0] + 0.05
    return model, probe, seconds


@translate_fem_errors
def calibrate(
    robot: Robot,
    pose: Pose,
    *,
    targets: Sequence[MetricTarget] = (),
    series: SeriesTarget | None = None,
    free: Sequence[str] = DEFAULT_FREE,
    excitation: Excitation | None = None,
    damping: fem.RayleighDamping | None = None,
    factors: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    locked: bool = False,
    dt_s: float | None = None,
    window_s: float | None = None,
    max_evaluations: int = DEFAULT_MAX_EVALUATIONS,
    max_time_s: float = DEFAULT_MAX_TIME_S,
    sobol: int = 0,
    seed: int = 0,
    max_miss: float = DEFAULT_MAX_MISS,
    max_relative_std: float = DEFAULT_MAX_RELATIVE_STD,
    progress: bool | None = None,
) -> Calibration:
    """Fit the ``free`` parameters so that the model meets ``targets`` and/or ``series``.

    Args:
        robot, pose: The configuration and the closed pose.
        targets: Metric targets (:class:`~cmrobot.dynamics.targets.MetricTarget`).
        series: A reference time series (:class:`~cmrobot.dynamics.targets.SeriesTarget`).
        free: Parameters to fit (names of :data:`PARAMETERS`); the others keep their defaults.
        excitation: The load (default: the paper's -50 N, 10 ms rectangular pulse at A13).
        damping: Rayleigh damping (default 2 % at 5 and 60 Hz): alpha, beta defaults.
        factors: Section factors' defaults (fIy, fIz, fJ, fA; default 1).
        bounds: ``name -> (lower, upper)`` overriding :data:`PARAMETERS`' bounds.
        locked: Actuated joints rigid.
        dt_s: Wanted time step [s] (default 1e-4 s, or the reference's if finer).
        window_s: Simulated time over which metric targets are measured [s] (default:
            chosen from the targets, see the module docstring).
        max_evaluations: Most simulations, all included.
        max_time_s: Most wall time [s] (checked before each simulation).
        sobol: Size of a scrambled Sobol sample of the box whose best point replaces the
            start when better (0: start at the defaults).
        seed: Seed of the Sobol sample.
        max_miss: Poor-fit limit, in uncertainties.
        max_relative_std: "Undetermined" limit (1-sigma relative uncertainty).
        progress: Progress bar (None: only on a terminal).

    Raises:
        InputError: bad targets, parameters, bounds or budget (a budget too small for
            one iteration names the simulations and seconds it needs).
        IdentifiabilityError: at the start, the targets cannot determine some free
            parameters (names them; nothing is fitted).
    """
    if not (isinstance(sobol, (int, np.integer)) and sobol >= 0):
        raise InputError(f"sobol = {sobol!r} must be an integer >= 0")
    if not (np.isfinite(max_miss) and max_miss > 0):
        raise InputError(f"max_miss = {max_miss!r} must be finite and > 0")
    clock = time.perf_counter()
    bar = progress_bar(total=int(max_evaluations) if isinstance(max_evaluations, (int, np.integer)) else 1,
                       desc="calibrate", unit="sim", enabled=progress)
    try:
        model, probe, seconds = _setup(robot, pose, targets=targets, series=series, free=free, excitation=excitation,
                                       damping=damping, factors=factors, locked=locked, dt_s=dt_s, window_s=window_s,
                                       max_evaluations=max_evaluations, max_time_s=max_time_s,
                                       on_evaluation=lambda: bar.update(1))
        return _run(model, probe, seconds, bounds, sobol, seed, max_miss, max_relative_std, clock)
    finally:
        bar.close()


def _run(model: CalibrationModel, probe, seconds, bounds, sobol, seed, max_miss, max_relative_std, clock) -> Calibration:
    names, start, n = model.free, model.start, len(model.free)
    limits = _check_bounds(names, start, bounds)
    stages = _series_stages(model.series) if model.series is not None else (None,)
    final = stages[-1]
    reserved = _check_budget(model, n, sobol, seconds)
    # identifiability first, at the start, over the whole window
    check = _check_identifiable(model, start, final, max_relative_std)
    lo = np.array([np.log(limits[k][0] / start[k]) for k in names])
    hi = np.array([np.log(limits[k][1] / start[k]) for k in names])
    cap_evaluations, cap_time = model.max_evaluations, model.max_time_s
    steps = _fit_steps(model, stages)
    x, converged, status = _fit(model, steps, np.zeros(n), lo, hi, sobol, seed, reserved, seconds)
    values = model.values(x)
    residuals, response = model.residuals(values, final)
    identifiability = analyse_sensitivity(model.sensitivity(values, final), names, model.residual_labels(final),
                                          max_relative_std=max_relative_std)
    achieved = model.metric_values(response) if model.targets else {}
    misses = {t.name: float((achieved[t.name] - t.value_si) / t.uncertainty_si) for t in model.targets}
    fitted_series, series_rms = _fitted_series(model, response, residuals, final)
    warnings = _warnings(model, values, limits, response)
    settings = {"dt_s": model.dt_s(values), "pulse_steps": model.pulse_steps, "metric_window_s": model.metric_window_s if model.targets else None,
                "excitation": model.excitation.to_dict(), "locked": model.locked, "method": "modal-exact",
                "max_evaluations": cap_evaluations, "max_time_s": cap_time, "seconds_per_simulation": seconds,
                "sobol": sobol, "seed": seed, "max_miss": max_miss, "max_relative_std": max_relative_std,
                "start_identifiability": check.to_dict()}
    return Calibration(model.robot.config, np.degrees(model.pose.theta_rad).tolist(), np.degrees(model.pose.host_theta_rad).tolist(),
                       names, values, dict(start), limits, model.targets, model.series, achieved, misses, series_rms,
                       identifiability, converged, status or "converged", model.evaluations, time.perf_counter() - clock,
                       tuple(label for label, _, _ in steps), response, fitted_series, settings, tuple(warnings))


def _check_budget(model: CalibrationModel, n: int, sobol: int, seconds: float) -> int:
    """The simulations kept for the end (the sensitivity at the optimum and the final
    evaluation), after checking that the budgets hold the whole calibration.

    Raises:
        InputError: ``max_evaluations`` or ``max_time_s`` too small.
    """
    reserved = 2 * n + 1  # the sensitivity at the optimum and the final evaluation
    needed = 1 + 2 * n + (n + 1) + reserved + sobol
    if needed > model.max_evaluations:
        raise InputError(f"max_evaluations = {model.max_evaluations} cannot fit {n} parameters: the start, the identifiability "
                         f"check ({2 * n}), one Jacobian ({n + 1}), {sobol} Sobol points and the final sensitivity ({reserved}) "
                         f"need {needed} simulations; raise it")
    if needed * seconds > model.max_time_s:
        raise InputError(f"max_time_s = {model.max_time_s:g} s is too short: {needed} simulations of ~{seconds:.3g} s each "
                         f"need ~{needed * seconds:.3g} s; raise it or shorten the window")
    return reserved


def _check_identifiable(model: CalibrationModel, start, final, max_relative_std):
    """The sensitivity analysis at the start over the whole window.

    Raises:
        IdentifiabilityError: a free parameter has no effect or cannot be told apart.
    """
    names = model.free
    check = analyse_sensitivity(model.sensitivity(start, final), names, model.residual_labels(final), max_relative_std=max_relative_std)
    singular = [name for name, sd in zip(names, check.relative_std) if not np.isfinite(sd)]
    if check.no_effect or singular:
        bad = tuple(dict.fromkeys(check.no_effect + tuple(singular)))
        raise IdentifiabilityError(f"the targets cannot determine {', '.join(bad)}: " + "; ".join(check.explain())
                                   + ". Free fewer parameters or add targets", bad, check)
    return check


def _fit_steps(model: CalibrationModel, stages) -> list:
    """The fit's stages ``[(label, residual function of x, tolerance)]``: the series' features
    first (if a series), then each window, the last to the tight tolerance."""
    steps = []  # (label, residual function of x, tolerance)
    if model.series is not None:
        steps.append(("features", lambda z: model.feature_residuals(model.values(z)), _LOOSE))
    for window in stages:
        label = "metrics" if window is None else f"series to {window:.4g} s"
        steps.append((label, lambda z, window=window: model.residuals(model.values(z), window)[0], _LOOSE))
    steps[-1] = steps[-1][:2] + (_TIGHT,)
    return steps


def _fit(model: CalibrationModel, steps, x, lo, hi, sobol, seed, reserved, seconds) -> tuple:
    """``(x, converged, status)``: the Sobol start (if any), then least squares stage by stage
    within the budget less the ``reserved`` simulations (the model's caps restored after)."""
    from scipy.optimize import least_squares  # here, not at import: scipy.optimize and scipy.stats cost ~0.5 s and ~1 s
    from scipy.stats import qmc

    n = len(x)
    fit_cap = model.max_evaluations - reserved
    cap_evaluations, cap_time = model.max_evaluations, model.max_time_s
    model.max_evaluations = fit_cap
    model.max_time_s = cap_time - reserved * seconds * 1.5
    converged, status = False, ""
    try:
        if sobol:
            first = steps[0][1]
            sample = qmc.scale(qmc.Sobol(n, scramble=True, seed=seed).random(sobol), lo, hi)
            costs = [float(np.sum(first(p) ** 2)) for p in sample]
            if min(costs) < float(np.sum(first(x) ** 2)):
                x = sample[int(np.argmin(costs))]
        for k, (label, residual, tol) in enumerate(steps):
            best = {"cost": np.inf, "x": x}

            def fun(z, residual=residual, best=best):
                r = residual(z)
                cost = float(r @ r)
                if cost < best["cost"]:
                    best.update(cost=cost, x=np.array(z, float))
                return r

            try:
                fit = least_squares(fun, x, bounds=(lo, hi), method="trf", diff_step=_DIFF_STEP, x_scale=1.0,
                                    ftol=tol, xtol=tol, gtol=tol, max_nfev=100 if tol == _TIGHT else _STAGE_ITERATIONS)
            except BudgetExhausted as exc:
                spent = (f"the budget of {cap_evaluations} simulations" if exc.args[0] == "evaluations"
                         else f"the time budget of {cap_time:g} s")
                x, status = best["x"], (f"{spent} is spent ({model.evaluations} simulations, {reserved} more kept for the "
                                        f"final sensitivity) in fit stage {k + 1} of {len(steps)}: {label}")
                break
            x = fit.x
            if k < len(steps) - 1:
                continue  # an early stage only brings the start nearer: its own convergence does not matter
            converged = fit.status > 0
            status = fit.message if converged else f"least_squares stopped: {fit.message}"
    finally:
        model.max_evaluations, model.max_time_s = cap_evaluations, float("inf")
    return x, converged, status


def _fitted_series(model: CalibrationModel, response, residuals, final) -> tuple:
    """``(fitted series at the reference's samples, {"y", "z": rms of the series residuals})``
    (None, {}) without a series."""
    if model.series is None:
        return None, {}
    fitted_series = model.series_at_reference(response, final)
    m = len(model.targets)
    half = (residuals.size - m) // 2
    return fitted_series, {"y": float(np.sqrt(np.mean(residuals[m:m + half] ** 2))), "z": float(np.sqrt(np.mean(residuals[m + half:] ** 2)))}


def _warnings(model: CalibrationModel, values, limits, response) -> list[str]:
    out = []
    if model.series is not None and model.series.reference.clock == "residual":
        reference = model.series.reference
        start, axis = residual_start_s(response.t_s, response.y_m, response.z_m)
        ours = float(np.interp(start, response.t_s, response.z_m if axis == "z" else response.y_m))
        theirs = float((reference.z_m if axis == "z" else reference.y_m)[0])
        if ours * theirs < 0:
            out.append(f"the reference's first major extremum ({axis}) has the opposite sign of the model's: check the "
                       "measurement's axes (cmrobot measure --image-axes) and the load's direction")
    for name, (lo, hi) in limits.items():
        if values[name] <= lo * (1 + 1e-6) or values[name] >= hi * (1 - 1e-6):
            side = "lower" if values[name] <= lo * (1 + 1e-6) else "upper"
            out.append(f"{name} ended on its {side} bound ({values[name]:.6g} {PARAMETERS[name].unit}): the targets want it "
                       "beyond; widen the bound if that is plausible, else the model cannot meet them")
    for target in model.targets:
        if target.name.startswith("attenuation"):
            t = response.t_s
            n = int(np.searchsorted(t, model.metric_window_s + 0.5 * (t[1] - t[0])))
            x = response.y_m if target.axis == "y" else response.z_m
            if not fem.residual_vibration(t[:n], x[:n], start_s=response.metrics["z"].window_start_s).settled:
                out.append(f"{target.name}: the model has not settled within the {model.metric_window_s:g} s window "
                           "(counted as the whole window)")
    return out
