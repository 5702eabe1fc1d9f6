"""Fit the section factors and Rayleigh damping to a measured end-point response.

The paper scales the section properties, A = fA A', Iy = fIy I'y, Iz = fIz I'z,
J = fJ J', and fits them with the Rayleigh coefficients by Monte Carlo to the residual
vibration measured at A13 (high-speed camera, Y and Z). Here: a scrambled Sobol sample
of the box (factors in log scale) is evaluated, and the best points start a bounded
least-squares refinement of

    r = [(y_model(t) - y_ref(t)) / rms(y_ref), (z_model(t) - z_ref(t)) / rms(z_ref)]

over the reference samples. Measured data can be low-pass filtered first (zero-phase
Butterworth, scipy.signal).
"""

from __future__ import annotations

import csv
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import butter, sosfiltfilt
from scipy.stats import qmc

from cmrobot import fem
from cmrobot.dynamics.vibration import Excitation, simulate_vibration
from cmrobot.errors import CMRobotError, InputError, translate_fem_errors
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["FIT_VIBRATION_BOUNDS", "Reference", "VibrationFit", "fit_vibration", "load_reference_csv", "lowpass"]

#: Free parameters and their bounds: factors (dimensionless), alpha [1/s], beta [s].
FIT_VIBRATION_BOUNDS = {"fIy": (0.005, 2.0), "fIz": (0.005, 2.0), "fJ": (0.005, 2.0), "fA": (0.2, 5.0),
                        "alpha": (0.0, 20.0), "beta": (0.0, 2e-3)}
_LOG = ("fIy", "fIz", "fJ", "fA")


@dataclass(frozen=True)
class Reference:
    """A reference end-point response: uniformly sampled t [s], y and z [m]."""

    t_s: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    source: str = ""

    @property
    def dt_s(self) -> float:
        """Sampling interval [s]."""
        return float(self.t_s[1] - self.t_s[0])


def load_reference_csv(path) -> Reference:
    """Read a CSV with columns ``t_s, y_m, z_m``.

    Raises:
        InputError: missing file or column, missing/non-numeric values, time not strictly
            increasing or not uniformly sampled (names the row).
    """
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except OSError as exc:
        raise InputError(f"cannot read reference {str(path)!r}: {exc.strerror}") from exc
    need = ("t_s", "y_m", "z_m")
    if not rows or any(c not in rows[0] for c in need):
        found = list(rows[0]) if rows else []
        raise InputError(f"reference {str(path)!r} needs columns {', '.join(need)}; found {found}")
    values = np.full((len(rows), 3), np.nan)
    for i, row in enumerate(rows):
        for j, c in enumerate(need):
            try:
                values[i, j] = float(row[c])
            except (TypeError, ValueError):
                raise InputError(f"reference {str(path)!r} row {i + 2}: {c} = {row[c]!r} is missing or not a number") from None
    if not np.all(np.isfinite(values)):
        bad = int(np.argwhere(~np.isfinite(values))[0, 0])
        raise InputError(f"reference {str(path)!r} row {bad + 2} holds NaN/inf")
    t = values[:, 0]
    if t.size < 8:
        raise InputError(f"reference {str(path)!r} has {t.size} samples; need at least 8")
    steps = np.diff(t)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        raise InputError(f"reference {str(path)!r}: time is not strictly increasing at row {bad + 3} (t = {t[bad + 1]!r} s after {t[bad]!r} s)")
    if np.abs(steps - steps.mean()).max() > 1e-6 * steps.mean():
        raise InputError(f"reference {str(path)!r}: time must be uniformly sampled (steps from {steps.min():g} to {steps.max():g} s); resample it")
    return Reference(t - t[0], values[:, 1], values[:, 2], str(path))


def lowpass(reference: Reference, cutoff_hz: float, order: int = 4) -> Reference:
    """Zero-phase Butterworth low-pass of a reference (``cutoff_hz`` below Nyquist)."""
    nyquist = 0.5 / reference.dt_s
    if not (0 < cutoff_hz < nyquist):
        raise InputError(f"low-pass cutoff {cutoff_hz!r} Hz must be in (0, {nyquist:g}) Hz (the Nyquist frequency)")
    sos = butter(order, cutoff_hz / nyquist, output="sos")
    return Reference(reference.t_s, sosfiltfilt(sos, reference.y_m), sosfiltfilt(sos, reference.z_m), reference.source)


@dataclass(frozen=True)
class VibrationFit:
    """Outcome of :func:`fit_vibration`.

    Attributes:
        params: Fitted factors (fIy, fIz, fJ, fA) and Rayleigh alpha [1/s], beta [s].
        rms_error_m: RMS of the fit error over both directions [m].
        relative_error: RMS error / RMS of the reference.
        target_metrics, fitted_metrics: Residual-vibration metrics of reference and fit.
        fitted_y_m, fitted_z_m: The fitted response at the reference times [m].
        evaluations: Model simulations used.
        bounds: The bounds used.
    """

    params: dict
    rms_error_m: float
    relative_error: float
    target_metrics: dict
    fitted_metrics: dict
    fitted_y_m: np.ndarray = field(repr=False)
    fitted_z_m: np.ndarray = field(repr=False)
    evaluations: int = 0
    bounds: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {"params": self.params, "rms_error_m": self.rms_error_m, "relative_error": self.relative_error,
                "target_metrics": self.target_metrics, "fitted_metrics": self.fitted_metrics,
                "evaluations": self.evaluations, "bounds": self.bounds}


def _metrics(t, y, z) -> dict:
    out = {}
    for axis, x in (("y", y), ("z", z)):
        m = fem.residual_vibration(t, x)
        out[axis] = {"max_amplitude_m": m.max_amplitude_m, "dominant_period_s": m.dominant_period_s,
                     "damping_ratio": None if not np.isfinite(m.damping_ratio) else m.damping_ratio}
    return out


@translate_fem_errors
def fit_vibration(
    robot: Robot,
    pose: Pose,
    reference: Reference,
    excitation: Excitation | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    sobol_points: int = 32,
    starts: int = 2,
    max_evaluations: int = 150,
    seed: int = 7,
    locked: bool = False,
) -> VibrationFit:
    """Fit section factors and Rayleigh damping so that A13's response matches ``reference``.

    The simulation starts at the reference's first sample, with the same sampling.
    """
    bounds = dict(FIT_VIBRATION_BOUNDS if bounds is None else bounds)
    unknown = sorted(set(bounds) - set(FIT_VIBRATION_BOUNDS))
    if unknown:
        raise InputError(f"cannot fit {unknown}; free parameters are {sorted(FIT_VIBRATION_BOUNDS)}")
    names = list(bounds)
    lo = np.array([np.log(bounds[n][0]) if n in _LOG else bounds[n][0] for n in names])
    hi = np.array([np.log(bounds[n][1]) if n in _LOG else bounds[n][1] for n in names])
    scale_y = float(np.sqrt(np.mean(reference.y_m**2))) or 1.0
    scale_z = float(np.sqrt(np.mean(reference.z_m**2))) or 1.0
    t_end = float(reference.t_s[-1]) + reference.dt_s * 0.5
    count = {"n": 0}

    def decode(x) -> dict:
        values = {n: (float(np.exp(v)) if n in _LOG else float(v)) for n, v in zip(names, x)}
        return {**{"fIy": 1.0, "fIz": 1.0, "fJ": 1.0, "fA": 1.0, "alpha": 0.0, "beta": 0.0}, **values}

    def simulate(params):
        result = simulate_vibration(
            robot, pose, excitation, fem.RayleighDamping(params["alpha"], params["beta"]), dt_s=reference.dt_s, t_end_s=t_end,
            factors={k: params[k] for k in ("fIy", "fIz", "fJ", "fA")}, locked=locked)
        n = reference.t_s.size
        return result.y_m[:n], result.z_m[:n]

    def residual(x):
        count["n"] += 1
        try:
            y, z = simulate(decode(x))
        except CMRobotError:
            return np.full(2 * reference.t_s.size, 10.0)
        return np.concatenate([(y - reference.y_m) / scale_y, (z - reference.z_m) / scale_z])

    sample = qmc.scale(qmc.Sobol(len(names), scramble=True, seed=seed).random(sobol_points), lo, hi)
    costs = [float(np.sum(residual(x) ** 2)) for x in sample]
    best = None
    for index in np.argsort(costs)[: max(1, starts)]:
        fit = least_squares(residual, sample[index], bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-4,
                            max_nfev=max(1, max_evaluations // (len(names) + 1)))
        if best is None or fit.cost < best.cost:
            best = fit
    params = decode(best.x)
    y, z = simulate(params)
    err = np.concatenate([y - reference.y_m, z - reference.z_m])
    ref = np.concatenate([reference.y_m, reference.z_m])
    return VibrationFit(params, float(np.sqrt(np.mean(err**2))), float(np.sqrt(np.mean(err**2)) / np.sqrt(np.mean(ref**2))),
                        _metrics(reference.t_s, reference.y_m, reference.z_m), _metrics(reference.t_s, y, z), y, z,
                        count["n"], bounds)
