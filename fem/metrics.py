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
* **attenuation time**: time from the window start to the instant after
  which |x| stays below the threshold — either ``threshold_ratio`` × max
  amplitude (relative, default 5 %) or an absolute ``threshold_m``; the kind
  is stored in the result.  NaN with ``settled=False`` if |x| still exceeds
  the threshold at the end of the record;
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

__all__ = ["ResidualVibration", "residual_vibration", "residual_vibration_metrics"]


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
        attenuation_time_s: Time from the window start until |x| stays below the threshold (s).
        settled: False if the threshold is still exceeded at the end of the record.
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


def residual_vibration(
    t_s: npt.ArrayLike,
    x: npt.ArrayLike,
    *,
    start_s: float = 0.0,
    threshold_ratio: float = 0.05,
    threshold_m: float | None = None,
    modal: ModalResult | None = None,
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

    Raises:
        FEMInputError: On mismatched/NaN input, fewer than 4 samples in the
            window, non-uniform or non-increasing sampling, a threshold ratio
            outside (0, 1), a non-positive threshold or a ``modal`` that is not a
            :class:`~fem.modal.ModalResult`.
    """
    if modal is not None and not isinstance(modal, ModalResult):
        raise FEMInputError(f"modal must be a fem.ModalResult or None, got {modal!r}.")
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
    ax = np.abs(xw)
    imax = int(np.argmax(ax))
    amax = float(ax[imax])
    if threshold_m is not None:
        thr = positive(threshold_m, "threshold_m", "m")
        kind, ratio = "absolute", None
    else:
        ratio = positive(threshold_ratio, "threshold_ratio", "(fraction of max amplitude)")
        if not ratio < 1.0:
            raise FEMInputError(f"threshold_ratio must be a fraction in (0, 1) of the max amplitude, got {threshold_ratio!r}.")
        thr = ratio * amax
        kind = "relative"
    above = np.flatnonzero(ax >= thr)
    if amax == 0.0 or above.size == 0:
        att, settled = 0.0, True
    elif above[-1] == ax.size - 1:
        att, settled = math.nan, False
    else:
        i = int(above[-1])
        frac = (ax[i] - thr) / (ax[i] - ax[i + 1]) if ax[i] != ax[i + 1] else 0.0
        att, settled = float(tw[i] + frac * dt - tw[0]), True
    f_dom = _fft_peak(xw, dt) if amax > 0 else math.nan
    T_dom = 1.0 / f_dom if f_dom and f_dom > 0 else math.nan
    T_zc = _zero_crossing_period(tw, xw)
    matched = matched_f = None
    if modal is not None and math.isfinite(f_dom):
        matched, matched_f = modal.closest_mode(f_dom)
    # peaks for the logarithmic decrement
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
    vals = np.array([v for v in refined if v > 0])
    if vals.size >= 2:
        k = np.arange(vals.size)
        slope = np.polyfit(k, np.log(vals), 1)[0]
        delta = float(-slope)
        zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    else:
        delta = zeta = math.nan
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
        threshold_m=float(thr),
        threshold_kind=kind,
        threshold_ratio=ratio,
        attenuation_time_s=att,
        settled=settled,
        log_decrement=delta,
        damping_ratio=zeta,
        n_peaks=int(vals.size),
    )


def residual_vibration_metrics(
    result: TransientResult,
    *,
    start_s: float | None = None,
    threshold_ratio: float = 0.05,
    threshold_m: float | None = None,
    modal: ModalResult | None = None,
) -> dict[tuple[int, str], ResidualVibration]:
    """Metrics for every output DOF of a :class:`fem.transient.TransientResult`.

    Args:
        result: Transient result.
        start_s: Window start (s); default ``result.load_end_s``.
        threshold_ratio: As in :func:`residual_vibration`.
        threshold_m: As in :func:`residual_vibration`.
        modal: As in :func:`residual_vibration`.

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
            threshold_m=threshold_m, modal=modal,
        )
        for j, key in enumerate(result.outputs)
    }
