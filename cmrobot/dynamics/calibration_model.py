"""The forward model of a calibration: parameter values -> scaled residuals.

Each evaluation is one :func:`cmrobot.dynamics.simulate_vibration` (``method="modal-exact"``)
over a window no longer than the targets need. Parameters are handled in ``ln p``
(relative changes): every parameter of :data:`PARAMETERS` is positive and spans decades.

The time step. The rectangular and half-sine pulses are sampled on the time grid, so a
pulse whose end falls between two samples would make the response a step function of
its duration. The grid is therefore tied to the pulse: ``dt = pulse_s / n`` with ``n``
fixed for the whole calibration (``n = round(pulse_s0 / dt_target)``); the response is a
smooth function of every parameter, pulse duration included, and a reference is read at
its own times by a cubic spline of the model's samples (interpolation error
``~(omega dt)^4 / 384``: 3e-11 of a 17 Hz mode at dt = 1e-4 s).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from cmrobot import fem
from cmrobot.dynamics.signals import residual_start_s
from cmrobot.dynamics.targets import MetricTarget, SeriesTarget
from cmrobot.dynamics.vibration import Excitation, VibrationResult, simulate_vibration
from cmrobot.errors import InputError
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["PARAMETERS", "BudgetExhausted", "CalibrationModel", "FreeParameter", "default_values"]


@dataclass(frozen=True)
class FreeParameter:
    """A parameter a calibration may free.

    Attributes:
        name: Its name (``--free``).
        unit: Its unit (``1`` for a factor).
        lower, upper: Default bounds (the search is in ln p between them).
        description: What it is.
    """

    name: str
    unit: str
    lower: float
    upper: float
    description: str


#: The parameters a calibration may free, with default bounds.
PARAMETERS = {p.name: p for p in (
    FreeParameter("fIy", "1", 1e-3, 10.0, "factor on Iy of every member section (the paper's fIy)"),
    FreeParameter("fIz", "1", 1e-3, 10.0, "factor on Iz of every member section (the paper's fIz)"),
    FreeParameter("fJ", "1", 1e-3, 10.0, "factor on the torsion constant J (the paper's fJ)"),
    FreeParameter("fA", "1", 0.1, 10.0, "factor on the area A and both shear areas (the members' mass follows)"),
    FreeParameter("reducer_stiffness_nm_per_rad", "N m/rad", 1e3, 1e8, "torsional stiffness of each motor + reducer"),
    FreeParameter("alpha_per_s", "1/s", 1e-4, 100.0, "Rayleigh alpha (C = alpha M + beta K)"),
    FreeParameter("beta_s", "s", 1e-8, 1e-2, "Rayleigh beta"),
    FreeParameter("pulse_s", "s", 1e-4, 0.2, "duration of the rectangular or half-sine pulse"),
)}
_FACTORS = ("fIy", "fIz", "fJ", "fA")


def default_values(robot: Robot, excitation: Excitation, damping: fem.RayleighDamping,
                   factors: Mapping[str, float] | None = None) -> dict:
    """The value every parameter keeps unless it is freed (and where a free one starts).

    Section factors 1 (or ``factors``), the robot's ``reducer_stiffness_nm_per_rad``,
    ``damping``'s alpha and beta, the excitation's pulse duration (NaN for a release or
    a sampled series: it has none).
    """
    values = {"fIy": 1.0, "fIz": 1.0, "fJ": 1.0, "fA": 1.0}
    for key, value in (factors or {}).items():
        if key not in _FACTORS:
            raise InputError(f"section factor {key!r} unknown; use {', '.join(_FACTORS)}")
        values[key] = float(value)
    values["reducer_stiffness_nm_per_rad"] = float(robot.params["reducer_stiffness_nm_per_rad"])
    values["alpha_per_s"] = float(damping.alpha_per_s)
    values["beta_s"] = float(damping.beta_s)
    values["pulse_s"] = float(excitation.duration_s) if excitation.kind in ("rectangular", "half-sine") else float("nan")
    return values


#: Gauss-Newton iterations of the residual-clock time offset (it converges quadratically
#: from the extremum's time, within 1e-12 s in 3-4).
_ALIGN_ITERATIONS = 8


class BudgetExhausted(Exception):
    """Raised inside an evaluation when the budget is spent (internal); its argument says
    which: ``"evaluations"`` or ``"time"``."""


class CalibrationModel:
    """Residuals of one calibration problem (see the module docstring).

    Args:
        robot, pose: The configuration and the closed pose.
        targets: Metric targets.
        series: A reference time series, or None.
        free: Names of the free parameters.
        start: Values of every parameter (:func:`default_values`).
        excitation: The load (its duration is ``start["pulse_s"]`` or the free value).
        dt_target_s: Wanted time step [s]; the step used is ``pulse_s / n`` (see above).
        metric_window_s: Simulated time over which metrics are measured [s].
        locked: Actuated joints rigid (reducer stiffness unused).
        max_evaluations, max_time_s: The budget; :class:`BudgetExhausted` once spent.
        on_evaluation: Called after each simulation (progress).
    """

    def __init__(self, robot: Robot, pose: Pose, *, targets, series, free, start, excitation: Excitation,
                 dt_target_s: float, metric_window_s: float, locked: bool, max_evaluations: int, max_time_s: float,
                 on_evaluation=None) -> None:
        self.robot, self.pose = robot, pose
        self.targets: tuple[MetricTarget, ...] = tuple(targets)
        self.series: SeriesTarget | None = series
        self.free = tuple(free)
        self.start = dict(start)
        self.excitation = excitation
        self.locked = locked
        self.metric_window_s = float(metric_window_s)
        self.pulse = excitation.kind in ("rectangular", "half-sine")
        self.pulse_steps = max(1, int(round(self.start["pulse_s"] / dt_target_s))) if self.pulse else 0
        self.dt_target_s = float(dt_target_s)
        self.max_evaluations, self.max_time_s = int(max_evaluations), float(max_time_s)
        self.evaluations = 0
        self.started = time.perf_counter()
        self.on_evaluation = on_evaluation
        self.series_margin_s = 0.0  # residual clock: room for the model's residual start [s] (grows when needed)

    # -- parameters -------------------------------------------------------------------------
    def values(self, x) -> dict:
        """All parameter values for the free parameters' ``x = ln(p / start)``."""
        values = dict(self.start)
        for name, xi in zip(self.free, np.asarray(x, float)):
            values[name] = float(self.start[name] * np.exp(xi))
        return values

    def dt_s(self, values: Mapping[str, float]) -> float:
        """The time step for ``values`` [s]."""
        return values["pulse_s"] / self.pulse_steps if self.pulse else self.dt_target_s

    # -- one simulation ---------------------------------------------------------------------
    def simulate(self, values: Mapping[str, float], t_end_s: float) -> VibrationResult:
        """One response of A13 over ``[0, t_end_s]`` (counts against the budget)."""
        if self.evaluations >= self.max_evaluations:
            raise BudgetExhausted("evaluations")
        if time.perf_counter() - self.started > self.max_time_s:
            raise BudgetExhausted("time")
        excitation = replace(self.excitation, duration_s=values["pulse_s"]) if self.pulse else self.excitation
        damping = fem.RayleighDamping(values["alpha_per_s"], values["beta_s"])
        dt = self.dt_s(values)
        load_s = values["pulse_s"] if self.pulse else 0.0
        result = simulate_vibration(self.robot, self.pose, excitation=excitation, damping=damping, dt_s=dt, t_end_s=max(t_end_s, load_s + 10 * dt),
                                    factors={k: values[k] for k in _FACTORS}, locked=self.locked, method="modal-exact",
                                    reducer_stiffness_nm_per_rad=None if self.locked else values["reducer_stiffness_nm_per_rad"],
                                    extend_record=False)  # the metric window is fixed: an unsettled attenuation counts as all of it
        self.evaluations += 1
        if self.on_evaluation is not None:
            self.on_evaluation()
        return result

    def t_end_s(self, values: Mapping[str, float], series_window_s: float | None) -> float:
        """Simulated time for the metric window and a series window of ``series_window_s`` [s]."""
        end = self.metric_window_s if self.targets else 0.0
        if self.series is not None and series_window_s is not None:
            lead = self.series_margin_s if self.series.reference.clock == "residual" else 0.0
            end = max(end, lead + series_window_s + 3 * self.dt_s(values))
        return end

    # -- residuals --------------------------------------------------------------------------
    def metric_values(self, result: VibrationResult) -> dict:
        """The targets' metrics of ``result`` over the metric window [SI]; an attenuation that
        has not settled within it (:func:`fem.settling_time`'s rule: within the threshold
        for the rest of the window, which runs two periods past it) counts as the whole
        window (its lower bound)."""
        t = result.t_s
        n = int(np.searchsorted(t, self.metric_window_s + 0.5 * (t[1] - t[0])))
        start = result.metrics["z"].window_start_s
        out, by_axis = {}, {}
        for target in self.targets:
            if target.axis not in by_axis:
                x = result.y_m if target.axis == "y" else result.z_m
                by_axis[target.axis] = fem.residual_vibration(t[:n], x[:n], start_s=start)
            metrics = by_axis[target.axis]
            value = getattr(metrics, target.field)
            if target.field == "attenuation_time_s" and not metrics.settled:
                value = float(t[n - 1] - start)
            out[target.name] = float(value)
        return out

    def series_at_reference(self, result: VibrationResult, window_s: float):
        """Model y, z [m] at the reference times up to ``window_s``: ``(t_ref, y, z)``; None
        when ``result`` ends too early for them (residual clock: the model's start moved).

        Residual clock: the model's first major extremum is put at the reference's t = 0,
        then that time offset is refined by Gauss-Newton on the series misfit (a nuisance
        parameter, profiled out: an extremum's time moves by ~sigma' / (A omega^2) with the
        noise of the measured slope, a tenth of a millisecond for a camera, which would
        otherwise dominate the misfit)."""
        reference = self.series.reference
        keep = reference.t_s <= window_s + 1e-9 * reference.dt_s
        t_ref = reference.t_s[keep]
        from scipy.interpolate import CubicSpline  # here, not at import: scipy.interpolate costs ~0.4 s to import

        y_spline, z_spline = CubicSpline(result.t_s, result.y_m), CubicSpline(result.t_s, result.z_m)
        shift = 0.0
        if reference.clock == "residual":
            shift, _ = residual_start_s(result.t_s, result.y_m, result.z_m)
            if shift + t_ref[-1] > result.t_s[-1] - 4 * (result.t_s[1] - result.t_s[0]):
                self.series_margin_s = max(self.series_margin_s, 2.0 * shift + 0.05)
                return None
            shift = self._align(y_spline, z_spline, shift, t_ref, reference.y_m[keep], reference.z_m[keep],
                                limit=shift, end=result.t_s[-1])
        times = t_ref + shift
        if times[-1] > result.t_s[-1] - 1e-9 * reference.dt_s:
            return None
        return t_ref, y_spline(times), z_spline(times)

    @staticmethod
    def _align(y_spline, z_spline, shift: float, t_ref, y_ref, z_ref, *, limit: float, end: float) -> float:
        """Time offset [s] minimising the misfit of the model splines to the reference
        (Gauss-Newton from ``shift``, kept within ``[0, end - t_ref[-1]]`` and
        ``|change| <= limit``)."""
        start = shift
        dy, dz = y_spline.derivative(), z_spline.derivative()
        for _ in range(_ALIGN_ITERATIONS):
            times = t_ref + shift
            ry, rz = y_spline(times) - y_ref, z_spline(times) - z_ref
            jy, jz = dy(times), dz(times)
            step = -(jy @ ry + jz @ rz) / (jy @ jy + jz @ jz)
            shift = float(np.clip(shift + step, max(0.0, start - limit), min(end - t_ref[-1], start + limit)))
            if abs(step) < 1e-12:
                break
        return shift

    def residuals(self, values: Mapping[str, float], series_window_s: float | None = None) -> tuple[np.ndarray, VibrationResult]:
        """Scaled residuals (metrics first, then the series' y samples, then its z samples)."""
        result = self.simulate(values, self.t_end_s(values, series_window_s))
        parts = []
        if self.targets:
            achieved = self.metric_values(result)
            parts.append(np.array([(achieved[t.name] - t.value_si) / t.uncertainty_si for t in self.targets]))
        if self.series is not None and series_window_s is not None:
            found = self.series_at_reference(result, series_window_s)
            if found is None:  # the series' model start moved later than the margin: simulate longer
                result = self.simulate(values, self.t_end_s(values, series_window_s))
                found = self.series_at_reference(result, series_window_s)
            _, y, z = found
            reference, sigma = self.series.reference, self.series.uncertainty_m
            n = y.size
            parts.append((y - reference.y_m[:n]) / sigma)
            parts.append((z - reference.z_m[:n]) / sigma)
        return np.concatenate(parts), result

    @staticmethod
    def _features(t_s, y_m, z_m) -> np.ndarray:
        """ln of max |y|, max |z|, the dominant periods of y and z and z's damping ratio."""
        out = []
        for x in (y_m, z_m):
            m = fem.residual_vibration(t_s, x)
            out += [m.max_amplitude_m, m.dominant_period_s]
        zeta = fem.residual_vibration(t_s, z_m).damping_ratio
        out.append(zeta if np.isfinite(zeta) and zeta > 0 else 1.0)
        return np.log(np.maximum(np.asarray(out, float), 1e-300))

    def feature_residuals(self, values: Mapping[str, float]) -> np.ndarray:
        """Differences of :meth:`_features` between the model and the whole reference: blind
        to phase, so a start far off in frequency moves towards the reference (the
        first stage of a series fit)."""
        reference = self.series.reference
        window = reference.duration_s
        result = self.simulate(values, self.t_end_s(values, window))
        found = self.series_at_reference(result, window)
        if found is None:
            result = self.simulate(values, self.t_end_s(values, window))
            found = self.series_at_reference(result, window)
        mine = self._features(*found)
        theirs = self._features(reference.t_s, reference.y_m, reference.z_m)
        if not np.isfinite(fem.residual_vibration(reference.t_s, reference.z_m).damping_ratio):
            mine[-1] = theirs[-1] = 0.0  # no damping estimate from the reference: leave it out
        return mine - theirs

    def residual_labels(self, series_window_s: float | None = None) -> tuple:
        """One label per residual."""
        labels = [t.name for t in self.targets]
        if self.series is not None and series_window_s is not None:
            n = int(np.count_nonzero(self.series.reference.t_s <= series_window_s + 1e-9 * self.series.reference.dt_s))
            labels += ["series y"] * n + ["series z"] * n
        return tuple(labels)

    def sensitivity(self, values: Mapping[str, float], series_window_s: float | None, step: float = 1e-4) -> np.ndarray:
        """Central-difference ``d residual / d ln p`` of the free parameters (2 per parameter)."""
        columns = []
        for name in self.free:
            up, down = dict(values), dict(values)
            up[name] = values[name] * np.exp(step)
            down[name] = values[name] * np.exp(-step)
            columns.append((self.residuals(up, series_window_s)[0] - self.residuals(down, series_window_s)[0]) / (2 * step))
        return np.column_stack(columns)
