"""Signal processing shared by measured and simulated responses: low-pass, start of the
residual vibration.

**Start of the residual vibration** (:func:`residual_start_s`). A measurement does not see
when the load started or ended, so the start is defined from the displacement alone, the
same way for a measured track and for a simulated response: on the *dominant axis* (y or
z, whichever reaches the larger ``max |x|``), the residual vibration starts at the **first
major extremum**: the first local maximum of ``+x`` or of ``-x`` whose magnitude and
prominence both reach half of that axis' ``max |x|``, its time refined to the root of
the derivative of a cubic spline through the seven samples around it (error ~ dt^4: a
camera at 1-2 kHz then places it to microseconds, as a model sampled at 10 kHz). After a short pulse this is the first big swing;
after a release from a static deflection (a plateau), the first swing to the other side
(the plateau's noise has no prominence). For a simulated pulse of duration d it lies
after the end of the load, by about a quarter period when d is short.
"""

from __future__ import annotations

import numpy as np

from cmrobot.errors import InputError

__all__ = ["MAJOR_FRACTION", "lowpass", "min_lowpass_samples", "residual_start_s"]

#: A major extremum reaches this fraction of the axis' max |x|, in magnitude and prominence.
MAJOR_FRACTION = 0.5
#: A record must span this many periods of the low-pass cutoff (the filter's own response
#: lasts a few of them, and the zero-phase filter pads the ends by 3 x its order samples).
_CUTOFF_PERIODS = 5


def min_lowpass_samples(dt_s: float, cutoff_hz: float, order: int = 4) -> int:
    """Fewest samples a record needs for a low-pass at ``cutoff_hz`` [Hz]: ``5 / cutoff``
    seconds, and more than the zero-phase filter's padding."""
    return int(max(np.ceil(_CUTOFF_PERIODS / (cutoff_hz * dt_s)), 3 * (2 * ((order + 1) // 2) + 1) + 1))


def lowpass(x, *, dt_s: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass (``scipy.signal.sosfiltfilt``) of samples ``x``.

    Args:
        x: Uniformly sampled values (any unit; returned in the same unit).
        dt_s: Sampling interval [s].
        cutoff_hz: -3 dB frequency of each pass [Hz] (applied forward and backward: the
            zero-phase result is -6 dB there), strictly below the Nyquist frequency.
        order: Butterworth order (>= 1).

    Raises:
        InputError: cutoff not in (0, Nyquist), a bad order, or too few samples for the
            band (fewer than :func:`min_lowpass_samples`).
    """
    x = np.asarray(x, float)
    nyquist_hz = 0.5 / dt_s
    if not (np.isfinite(cutoff_hz) and 0.0 < cutoff_hz < nyquist_hz):
        raise InputError(f"low-pass cutoff {cutoff_hz!r} Hz must be in (0, {nyquist_hz:g}) Hz, "
                         f"below the Nyquist frequency of samples {dt_s:g} s apart")
    if not (isinstance(order, (int, np.integer)) and 1 <= order <= 12):
        raise InputError(f"low-pass order {order!r} must be an integer in 1..12")
    need = min_lowpass_samples(dt_s, cutoff_hz, order)
    if x.size < need:
        raise InputError(f"a low-pass at {cutoff_hz:g} Hz needs at least {need} samples "
                         f"({_CUTOFF_PERIODS} periods of the cutoff, {need * dt_s:g} s); the record has {x.size} "
                         f"({x.size * dt_s:g} s): raise the cutoff or record longer")
    from scipy.signal import butter, sosfiltfilt  # here, not at import: scipy.signal costs ~0.4-0.7 s to import

    sos = butter(int(order), cutoff_hz / nyquist_hz, output="sos")
    return sosfiltfilt(sos, x)


def _first_major(x: np.ndarray, amax: float) -> int | None:
    """Index of the first local maximum of ``x`` of height and prominence >= MAJOR_FRACTION amax."""
    from scipy.signal import find_peaks

    level = MAJOR_FRACTION * amax
    peaks, _ = find_peaks(x, height=level, prominence=level)
    return int(peaks[0]) if peaks.size else None


def residual_start_s(t_s, y_m, z_m) -> tuple[float, str]:
    """Start of the residual vibration [s] and the dominant axis (see the module docstring).

    Args:
        t_s: Uniformly spaced sample times [s].
        y_m, z_m: Displacement about the rest position [m] (filtered: the definition
            looks for extrema of the signal, not of its noise).

    Returns:
        ``(start_s, axis)`` with axis ``"y"`` or ``"z"``.

    Raises:
        InputError: no major extremum (a record that never swings back, or too short).
    """
    t = np.asarray(t_s, float)
    series = {"y": np.asarray(y_m, float), "z": np.asarray(z_m, float)}
    axis = max(series, key=lambda a: float(np.max(np.abs(series[a]))))
    x = series[axis]
    amax = float(np.max(np.abs(x)))
    if amax == 0.0:
        raise InputError("the response is zero everywhere: no residual vibration to find")
    found = [k for k in (_first_major(x, amax), _first_major(-x, amax)) if k is not None]
    if not found:
        raise InputError(f"no major extremum in the {axis} response (a local peak reaching {MAJOR_FRACTION:g} of "
                         f"max |{axis}| = {amax:.4g} m, in height and prominence): the record does not swing back; "
                         "record longer after the excitation")
    k = min(found)
    lo, hi = max(k - 3, 0), min(k + 4, x.size)
    from scipy.interpolate import CubicSpline  # here, not at import: scipy.interpolate costs ~0.4 s to import

    spline = CubicSpline(t[lo:hi], x[lo:hi])
    roots = [r for r in spline.derivative().roots(extrapolate=False) if t[k - 1] <= r <= t[k + 1]]
    if not roots:
        return float(t[k]), axis
    return float(max(roots, key=lambda r: abs(float(spline(r))))), axis
