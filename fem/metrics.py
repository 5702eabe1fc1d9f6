"""Residual-vibration metrics of a displacement history.

For one DOF history x(t) (m, or rad for a rotational DOF) and a window
[start_s, end of record] — by default starting when the loads end
(:attr:`fem.transient.TransientResult.load_end_s`):

* **max amplitude**: max |x| over the window samples (no inter-sample
  refinement);
* **dominant period**: from the FFT peak (mean removed, Hann window, zero
  padded to ≥ 8× the window length, Gaussian (log-parabolic) interpolation of
  the peak bin) and, independently, from the mean spacing of upward zero
  crossings (linear interpolation); the FFT value is the reported
  ``dominant_period_s``.  If modal results are given, the mode with the
  closest natural frequency is reported;
* **attenuation (settling) time**: by :func:`settling_time`, the one settling rule of
  the code base — the time from the window start to the instant after which |x|
  stays within the threshold for the rest of the record, *provided the record runs
  at least* ``min_periods_after`` *dominant periods* (default 2) *past that
  instant*; otherwise the response is "not settled within the record"
  (``settled=False``, ``attenuation_time_s`` NaN) and the result carries the
  record's end and the residual amplitude (max |x| over its last dominant period).
  The threshold is either ``threshold_ratio`` × max amplitude (relative, default
  5 %) or an absolute ``threshold_m``; its kind is stored in the result;
* **logarithmic decrement** δ: least-squares slope of ln(peak) versus peak
  number over successive positive peaks (parabolically refined, at least
  half a dominant period apart, above 0.1 % of the maximum), and the
  damping ratio ζ = δ / √(4π² + δ²).  Meaningful for a signal dominated by
  one mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from ._validate import finite, finite_array, positive
from .errors import FEMInputError
from .modal import ModalResult
from .transient import TransientResult

__all__ = [
    "MIN_PERIODS_AFTER",
    "ResidualVibration",
    "Settling",
    "residual_vibration",
    "residual_vibration_metrics",
    "settling_time",
]

#: Dominant periods a record must run past the settling instant for the response to count
#: as settled (one period could hide a beat or a slow second mode; two is the default).
MIN_PERIODS_AFTER = 2.0


@dataclass(frozen=True)
class ResidualVibration:
    """Residual-vibration metrics of one DOF (SI units; m, or rad for rotations).

    Attributes:
        window_start_s: Start of the evaluation window (s).
        window_end_s: End of the window = end of the record (s).
        max_amplitude_m: Maximum |x| in the window.
        time_of_max_s: Time of that maximum (s).
        dominant_frequency_hz: FFT peak frequency (Hz).
        dominant_period_s: 1 / dominant frequency (s).
        zero_crossing_period_s: Mean period from upward zero crossings (s), NaN if < 2.
        matched_mode: Index of the closest natural frequency (if modal given).
        matched_mode_frequency_hz: That natural frequency (Hz).
        threshold_m: Attenuation threshold (same unit as x).
        threshold_kind: ``"relative"`` or ``"absolute"``.
        threshold_ratio: Ratio to the max amplitude for a relative threshold.
        attenuation_time_s: Time from the window start until |x| stays within the threshold
            for the rest of the record (s), by :func:`settling_time`; NaN if not settled.
        settled: The response settled within the record (:func:`settling_time`'s rule:
            within the threshold from then on, and the record runs ``min_periods_after``
            dominant periods past it).
        residual_amplitude_m: max |x| over the last dominant period of the record.
        time_within_s: How long the record stays within the threshold at its end (s).
        min_periods_after: Dominant periods the record must run past the settling instant.
        log_decrement: Logarithmic decrement δ (dimensionless), NaN if < 2 peaks.
        damping_ratio: ζ = δ/√(4π² + δ²).
        n_peaks: Number of peaks used.
    """

    window_start_s: float
    window_end_s: float
    max_amplitude_m: float
    time_of_max_s: float
    dominant_frequency_hz: float
    dominant_period_s: float
    zero_crossing_period_s: float
    matched_mode: int | None
    matched_mode_frequency_hz: float | None
    threshold_m: float
    threshold_kind: str
    threshold_ratio: float | None
    attenuation_time_s: float
    settled: bool
    residual_amplitude_m: float
    time_within_s: float
    min_periods_after: float
    log_decrement: float
    damping_ratio: float
    n_peaks: int


def _fft_peak(x: FloatArray, dt: float) -> float:
    n = x.size
    y = (x - x.mean()) * np.hanning(n)
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    A = np.abs(np.fft.rfft(y, nfft))
    A[0] = 0.0
    k = int(np.argmax(A))
    if 0 < k < A.size - 1 and A[k - 1] > 0 and A[k + 1] > 0:
        la, lb, lc = np.log(A[k - 1]), np.log(A[k]), np.log(A[k + 1])
        den = la - 2 * lb + lc
        d = 0.5 * (la - lc) / den if den != 0 else 0.0
    else:
        d = 0.0
    return float((k + d) / (nfft * dt))


def _zero_crossing_period(t: FloatArray, x: FloatArray) -> float:
    i = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))
    if i.size < 2:
        return math.nan
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return float((tc[-1] - tc[0]) / (tc.size - 1))


@dataclass(frozen=True)
class Settling:
    """When a response settles within a tolerance, by the rule of :func:`settling_time` (SI).

    Attributes:
        settled: |x| stays within the tolerance from the settling instant to the end of
            the record *and* the record runs at least ``min_periods_after`` × ``period_s``
            past that instant.
        settling_time_s: Time from the first sample to the settling instant [s]; NaN when
            not settled ("not settled within the record").
        last_exceedance_s: Time from the first sample to the instant after which |x| stays
            within the tolerance up to the end of the record [s] (|x| interpolated linearly
            between the last sample outside and the next one); 0 if |x| never leaves the
            tolerance, NaN if the last sample is outside it. Equal to ``settling_time_s``
            when settled.
        record_start_s: First sample time [s].
        record_end_s: Last sample time [s].
        time_within_s: How long the record stays within the tolerance at its end [s]
            (0 if its last sample is outside).
        required_within_s: ``min_periods_after`` × ``period_s`` [s] (0 if the period is NaN).
        residual_amplitude_m: max |x| over the last ``period_s`` of the record (the
            envelope at its end, not its last sample; same unit as x).
        tolerance_m: The tolerance (same unit as x).
        tolerance_kind: ``"relative"`` (``tolerance_ratio`` × max |x|) or ``"absolute"``.
        tolerance_ratio: The ratio for a relative tolerance, else None.
        period_s: Dominant period used for the margin [s] (NaN: the response never
            leaves the tolerance and has no period).
        min_periods_after: Periods the record must run past the settling instant.
    """

    settled: bool
    settling_time_s: float
    last_exceedance_s: float
    record_start_s: float
    record_end_s: float
    time_within_s: float
    required_within_s: float
    residual_amplitude_m: float
    tolerance_m: float
    tolerance_kind: str
    tolerance_ratio: float | None
    period_s: float
    min_periods_after: float

    def describe(self, unit_scale: float = 1e3, unit: str = "mm") -> str:
        """One line for a user: the settling time, or "not settled within the record" with
        the record's length and its residual amplitude (in ``unit``, ``unit_scale`` per m)."""
        if self.settled:
            return f"settled after {self.settling_time_s:.3f} s"
        return (f"not settled within the record ({self.record_end_s - self.record_start_s:.3f} s; residual "
                f"{self.residual_amplitude_m * unit_scale:.3g} {unit} vs tolerance {self.tolerance_m * unit_scale:.3g} {unit})")


def settling_time(
    t_s: npt.ArrayLike,
    x: npt.ArrayLike,
    *,
    tolerance_m: float | None = None,
    tolerance_ratio: float | None = None,
    period_s: float,
    min_periods_after: float = MIN_PERIODS_AFTER,
) -> Settling:
    """The settling rule used everywhere (vibration, dynamics maps, calibration, reports, service).

    A response settles at the time after which |x| stays within the tolerance for the rest
    of the record, and only if the record runs at least ``min_periods_after`` dominant
    periods past that time; otherwise it has "not settled within the record" and the
    result gives the record's end and the residual amplitude over its last period. A
    last sample inside the tolerance is therefore not enough: an oscillation still large
    near the end of the record, caught near a zero crossing, is not settled.

    Args:
        t_s: Increasing sample times (s), at least 2; times are measured from ``t_s[0]``.
        x: Samples (m, or rad) of the same length.
        tolerance_m: Absolute tolerance (same unit as x), > 0.
        tolerance_ratio: Relative tolerance, a fraction in (0, 1) of max |x| over the
            record. Give exactly one of the two.
        period_s: Dominant period (s), > 0; NaN only for a response that never leaves
            the tolerance (e.g. identically zero).
        min_periods_after: Periods the record must run past the settling instant, >= 1
            (default :data:`MIN_PERIODS_AFTER`).

    Raises:
        FEMInputError: On mismatched/NaN samples, non-increasing times, fewer than 2
            samples, not exactly one tolerance, a tolerance out of range, a period that is
            not > 0 (or NaN for a response that leaves the tolerance) or
            ``min_periods_after`` < 1.
    """
    t = finite_array(t_s, "t_s", "s")
    xv = finite_array(x, "x", "m")
    if t.ndim != 1 or xv.shape != t.shape or t.size < 2:
        raise FEMInputError(f"t_s and x must be 1-D of equal length >= 2, got shapes {t.shape} and {xv.shape}.")
    if not bool(np.all(np.diff(t) > 0.0)):
        raise FEMInputError("t_s must be strictly increasing sample times [s].")
    ax = np.abs(xv)
    if (tolerance_m is None) == (tolerance_ratio is None):
        raise FEMInputError(f"give exactly one of tolerance_m (absolute) and tolerance_ratio (relative), got "
                            f"tolerance_m={tolerance_m!r}, tolerance_ratio={tolerance_ratio!r}.")
    if tolerance_m is not None:
        tol = positive(tolerance_m, "tolerance_m", "m")
        kind, ratio = "absolute", None
    else:
        ratio = positive(tolerance_ratio, "tolerance_ratio", "(fraction of max |x|)")
        if not ratio < 1.0:
            raise FEMInputError(f"tolerance_ratio must be a fraction in (0, 1) of max |x|, got {tolerance_ratio!r}.")
        tol, kind = ratio * float(ax.max()), "relative"
    periods = finite(min_periods_after, "min_periods_after", "periods")
    if not periods >= 1.0:
        raise FEMInputError(f"min_periods_after = {min_periods_after!r} must be >= 1 (periods the record runs past "
                            "the settling instant).")
    outside = np.flatnonzero(ax > tol)
    try:
        period = float(period_s)
    except (TypeError, ValueError):
        raise FEMInputError(f"period_s must be a number of seconds > 0, got {period_s!r}.") from None
    if math.isnan(period):
        if outside.size:
            raise FEMInputError("period_s is NaN but the response leaves the tolerance: a dominant period is needed "
                                "to tell whether the record runs long enough past the settling instant.")
    elif not (math.isfinite(period) and period > 0.0):
        raise FEMInputError(f"period_s must be a finite period > 0 s, got {period_s!r}.")
    t0, t_end = float(t[0]), float(t[-1])
    if outside.size == 0:
        last = 0.0
    elif outside[-1] == ax.size - 1:
        last = math.nan
    else:
        i = int(outside[-1])
        frac = (ax[i] - tol) / (ax[i] - ax[i + 1])  # ax[i] > tol >= ax[i + 1]: in (0, 1]
        last = float(t[i] + frac * (t[i + 1] - t[i]) - t0)
    within = 0.0 if math.isnan(last) else t_end - t0 - last
    required = periods * period if math.isfinite(period) else 0.0
    settled = not math.isnan(last) and within >= required * (1.0 - 1e-12)
    tail = ax[t >= t_end - period] if math.isfinite(period) else ax[-1:]
    return Settling(
        settled=bool(settled), settling_time_s=last if settled else math.nan, last_exceedance_s=last,
        record_start_s=t0, record_end_s=t_end, time_within_s=float(within), required_within_s=float(required),
        residual_amplitude_m=float(tail.max()), tolerance_m=float(tol), tolerance_kind=kind, tolerance_ratio=ratio,
        period_s=period, min_periods_after=periods,
    )



def residual_vibration(
    t_s: npt.ArrayLike,
    x: npt.ArrayLike,
    *,
    start_s: float = 0.0,
    threshold_ratio: float = 0.05,
    threshold_m: float | None = None,
    modal: ModalResult | None = None,
    min_periods_after: float = MIN_PERIODS_AFTER,
) -> ResidualVibration:
    """Residual-vibration metrics of one history (see module docstring).

    Args:
        t_s: Uniformly spaced, increasing sample times (s).
        x: Displacement samples (m, or rad).
        start_s: Window start (s), e.g. the end of the load.
        threshold_ratio: Relative attenuation threshold, a fraction in (0, 1) of the
            max amplitude (default 0.05); ignored if ``threshold_m`` is given.
        threshold_m: Absolute attenuation threshold (m or rad), optional.
        modal: Optional :class:`fem.modal.ModalResult` for mode matching.
        min_periods_after: Dominant periods the record must run past the settling
            instant (>= 1, default 2), as in :func:`settling_time`.

    Raises:
        FEMInputError: On mismatched/NaN input, fewer than 4 samples in the
            window, non-uniform or non-increasing sampling, a threshold ratio
            outside (0, 1), a non-positive threshold, ``min_periods_after`` < 1 or a
            ``modal`` that is not a :class:`~fem.modal.ModalResult`.
    """
    if modal is not None and not isinstance(modal, ModalResult):
        raise FEMInputError(f"modal must be a fem.ModalResult or None, got {modal!r}.")
    tw, xw, dt = _window(t_s, x, start_s)
    ax = np.abs(xw)
    imax = int(np.argmax(ax))
    amax = float(ax[imax])
    _check_threshold(threshold_ratio, threshold_m)
    f_dom, T_dom = _dominant_frequency(xw, dt, amax)
    settle = _settling(tw, xw, threshold_ratio, threshold_m, T_dom, min_periods_after)
    T_zc = _zero_crossing_period(tw, xw)
    matched = matched_f = None
    if modal is not None and math.isfinite(f_dom):
        matched, matched_f = modal.closest_mode(f_dom)
    delta, zeta, n_peaks = _log_decrement(xw, dt, T_dom, amax)
    return ResidualVibration(
        window_start_s=float(tw[0]),
        window_end_s=float(tw[-1]),
        max_amplitude_m=amax,
        time_of_max_s=float(tw[imax]),
        dominant_frequency_hz=float(f_dom),
        dominant_period_s=float(T_dom),
        zero_crossing_period_s=T_zc,
        matched_mode=matched,
        matched_mode_frequency_hz=matched_f,
        threshold_m=float(settle.tolerance_m),
        threshold_kind=settle.tolerance_kind,
        threshold_ratio=settle.tolerance_ratio,
        attenuation_time_s=settle.settling_time_s,
        settled=settle.settled,
        residual_amplitude_m=settle.residual_amplitude_m,
        time_within_s=settle.time_within_s,
        min_periods_after=settle.min_periods_after,
        log_decrement=delta,
        damping_ratio=zeta,
        n_peaks=n_peaks,
    )


def _window(t_s: npt.ArrayLike, x: npt.ArrayLike, start_s: float) -> tuple[FloatArray, FloatArray, float]:
    """The samples from ``start_s`` [s] on, checked (>= 4, uniformly spaced), and their time step [s]."""
    t = finite_array(t_s, "t_s", "s")
    xv = finite_array(x, "x", "m")
    if t.ndim != 1 or xv.shape != t.shape:
        raise FEMInputError(f"t_s and x must be 1-D of equal length, got shapes {t.shape} and {xv.shape}.")
    t0 = finite(start_s, "start_s", "s")
    sel = t >= t0 - 1e-12 * max(abs(t0), 1.0)
    if sel.sum() < 4:
        raise FEMInputError(
            f"the window starting at start_s = {start_s!r} s contains {int(sel.sum())} samples; need >= 4."
        )
    tw, xw = t[sel], xv[sel]
    dtv = np.diff(tw)
    dt = float(dtv.mean())
    if not dt > 0.0 or float(np.abs(dtv - dt).max()) > 1e-6 * dt:
        raise FEMInputError(
            f"t_s must be increasing and uniformly spaced (within 1e-6 of the mean step); steps range "
            f"{float(dtv.min()):g} .. {float(dtv.max()):g} s."
        )
    return tw, xw, dt


def _check_threshold(threshold_ratio: float, threshold_m: float | None) -> None:
    """An absolute threshold [m] > 0 or, without one, a ratio in (0, 1), named as the caller's arguments."""
    if threshold_m is not None:  # checked here too, so the messages name the caller's arguments
        positive(threshold_m, "threshold_m", "m")
    elif not positive(threshold_ratio, "threshold_ratio", "(fraction of max amplitude)") < 1.0:
        raise FEMInputError(f"threshold_ratio must be a fraction in (0, 1) of the max amplitude, got {threshold_ratio!r}.")


def _dominant_frequency(xw: FloatArray, dt: float, amax: float) -> tuple[float, float]:
    """The FFT peak frequency [Hz] and its period [s]; NaN for a response that never moves."""
    f_dom = _fft_peak(xw, dt) if amax > 0 else math.nan
    T_dom = 1.0 / f_dom if f_dom and f_dom > 0 else math.nan
    return f_dom, T_dom


def _settling(tw: FloatArray, xw: FloatArray, threshold_ratio: float, threshold_m: float | None, T_dom: float,
              min_periods_after: float) -> Settling:
    """:func:`settling_time` of the window [s] with the absolute [m] or else the relative threshold."""
    # a response that never moves (amax = 0) never leaves the tolerance and needs no period
    if threshold_m is not None:
        return settling_time(tw, xw, tolerance_m=threshold_m, period_s=T_dom, min_periods_after=min_periods_after)
    return settling_time(tw, xw, tolerance_ratio=threshold_ratio, period_s=T_dom, min_periods_after=min_periods_after)


def _log_decrement(xw: FloatArray, dt: float, T_dom: float, amax: float) -> tuple[float, float, int]:
    """Logarithmic decrement δ, damping ratio ζ (both dimensionless; NaN if < 2 peaks) and the peaks used."""
    vals = _positive_peaks(xw, dt, T_dom, amax)
    if vals.size >= 2:
        k = np.arange(vals.size)
        slope = np.polyfit(k, np.log(vals), 1)[0]
        delta = float(-slope)
        zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    else:
        delta = zeta = math.nan
    return delta, zeta, int(vals.size)


def _positive_peaks(xw: FloatArray, dt: float, T_dom: float, amax: float) -> FloatArray:
    """Parabolically refined positive peaks [m], half a period [s] apart, above 0.1 % of the maximum."""
    dist = max(1, int(0.5 * T_dom / dt)) if math.isfinite(T_dom) else 1
    import scipy.signal as ss  # here, not at import: scipy.signal costs ~0.7 s to import

    pk, _ = ss.find_peaks(xw, distance=dist, height=1e-3 * amax if amax > 0 else None)
    refined: list[float] = []
    for p in pk:
        if 0 < p < xw.size - 1:
            a, b, c = xw[p - 1], xw[p], xw[p + 1]
            den = a - 2 * b + c
            d = 0.5 * (a - c) / den if den != 0 else 0.0
            refined.append(float(b - 0.25 * (a - c) * d))
    return np.array([v for v in refined if v > 0])


def residual_vibration_metrics(
    result: TransientResult,
    *,
    start_s: float | None = None,
    threshold_ratio: float = 0.05,
    threshold_m: float | None = None,
    modal: ModalResult | None = None,
    min_periods_after: float = MIN_PERIODS_AFTER,
) -> dict[tuple[int, str], ResidualVibration]:
    """Metrics for every output DOF of a :class:`fem.transient.TransientResult`.

    Args:
        result: Transient result.
        start_s: Window start (s); default ``result.load_end_s``.
        threshold_ratio: As in :func:`residual_vibration`.
        threshold_m: As in :func:`residual_vibration`.
        modal: As in :func:`residual_vibration`.
        min_periods_after: As in :func:`residual_vibration`.

    Returns:
        ``{(node, dof): ResidualVibration}``.

    Raises:
        FEMInputError: If ``result`` is not a TransientResult, or as :func:`residual_vibration`.
    """
    if not isinstance(result, TransientResult):
        raise FEMInputError(f"result must be a fem.TransientResult (from fem.simulate), got {result!r}.")
    t0 = result.load_end_s if start_s is None else start_s
    return {
        key: residual_vibration(
            result.t_s, result.displacement[:, j], start_s=t0, threshold_ratio=threshold_ratio,
            threshold_m=threshold_m, modal=modal, min_periods_after=min_periods_after,
        )
        for j, key in enumerate(result.outputs)
    }
