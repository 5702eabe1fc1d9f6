"""Shaper designs for the modes of the arm: one per mode, convolved; the modal damping
from the Rayleigh model; and the robust minimax design over a set of modes.

* :func:`design_shaper` -- ZV / ZVD / ZVDD / EI / EI2 / EI3 for one or several modes
  (first in-plane and first lateral), convolved (:func:`~cmrobot.shaping.shaper.multi_mode`).
* :func:`scurve_shaper` -- the jerk-limited S-curve as a shaper: a move with piecewise
  constant acceleration convolved with a uniform window of length T has its jerk limited
  to a_max / T (Vaughan, Yano & Singhose 2008, "Comparison of robust input shapers",
  J. Sound Vib. 315: the S-curve is a box-filter shaper); T = the mode's period puts the
  window's first zero of V on the mode. Sampled as equal impulses at a step dt that
  divides T (V = 0 exactly at the design frequency, undamped).
* :func:`robust_shaper` -- the shaper of ``n_impulses`` whose worst V over a set of
  (frequency, damping) points -- a box of poses x payloads read off the dynamics maps -- is
  smallest, by the epigraph form (minimise s subject to V_k <= s, amplitudes >= 0 summing to 1,
  times increasing and at most ``max_duration_s``) solved with ``scipy.optimize`` (SLSQP)
  from the ZVD/EI-family starting points; the result's worst V is re-evaluated on the points.
"""

from __future__ import annotations

import math

import numpy as np

from cmrobot.errors import ShapingError
from cmrobot.shaping.extra_insensitive import ei, three_hump_ei, two_hump_ei
from cmrobot.shaping.residual import check_damping_ratio, check_frequency_hz
from cmrobot.shaping.shaper import Shaper, ShaperDesign, multi_mode
from cmrobot.shaping.zero_vibration import zv, zvd, zvdd

__all__ = ["DESIGNS", "design_shaper", "modal_damping_ratio", "residual_at", "robust_shaper", "scurve_shaper"]

#: Designs by name (lower case, as the CLI and the service take them).
DESIGNS = {"zv": zv, "zvd": zvd, "zvdd": zvdd, "ei": ei, "ei2": two_hump_ei, "ei3": three_hump_ei}
#: Most modes of one :func:`design_shaper` (the convolution's impulses multiply: 5**3 for EI3).
MAX_MODES = 3
#: Most impulses of an S-curve shaper (one period over the sampling step; 1e5 = 200 s at 500 Hz).
MAX_SCURVE_IMPULSES = 100_000
#: Worst-case V of a robust design above this is refused (no shaper of that length helps).
ROBUST_GIVE_UP = 0.999


def modal_damping_ratio(damping, frequency_hz) -> np.ndarray:
    """Damping ratio [-] of modes at ``frequency_hz`` [Hz] under Rayleigh ``damping``
    (``fem.RayleighDamping``): zeta = alpha / (2 omega) + beta omega / 2."""
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    return damping.alpha_per_s / (2.0 * omega) + damping.beta_s * omega / 2.0


def design_shaper(kind: str, frequencies_hz, damping_ratios, *, tolerable_vibration: float = 0.05) -> Shaper:
    """A ``kind`` shaper for each mode (frequency [Hz], damping ratio [-]), convolved.

    Args:
        kind: A key of :data:`DESIGNS` (``"zv"``, ``"zvd"``, ``"zvdd"``, ``"ei"``, ``"ei2"``, ``"ei3"``).
        frequencies_hz: Undamped natural frequency of each mode [Hz] (one number or several).
        damping_ratios: Damping ratio of each mode [-] (one number for all, or one per mode).
        tolerable_vibration: V_tol of the EI family [-], in (0, 1).
    """
    design = DESIGNS.get(str(kind).lower())
    if design is None:
        raise ShapingError(f"shaper kind {kind!r} is not one of {', '.join(DESIGNS)}")
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    if f.size == 0 or f.ndim != 1 or f.size > MAX_MODES:
        raise ShapingError(f"design_shaper: frequencies_hz must be 1 to {MAX_MODES} numbers [Hz] (one per mode), got shape "
                           f"{f.shape}")
    z = np.atleast_1d(np.asarray(damping_ratios, dtype=float))
    if z.ndim != 1 or z.size not in (1, f.size):
        raise ShapingError(f"design_shaper: damping_ratios has {z.size} values for {f.size} frequencies; give one for all "
                           "or one per frequency")
    z = np.broadcast_to(z, f.shape)
    extra = {"tolerable_vibration": tolerable_vibration} if design in (ei, two_hump_ei, three_hump_ei) else {}
    return multi_mode(*(design(float(fi), damping_ratio=float(zi), **extra) for fi, zi in zip(f, z)))


def scurve_shaper(frequency_hz: float, *, dt_s: float) -> Shaper:
    """The S-curve of jerk time one period of the mode, as a shaper: equal impulses every
    ``dt_s`` over one period T = 1 / ``frequency_hz`` rounded to a whole number of steps
    (module docstring). ``dt_s`` [s] is the move's sampling step (> 0, < T / 2)."""
    f = check_frequency_hz(frequency_hz, what="scurve_shaper: frequency_hz")
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and 0 < dt_s < 0.5 / f):
        raise ShapingError(f"scurve_shaper: dt_s = {dt_s!r} s must be > 0 and below half the period ({0.5 / f:.6g} s)")
    if 1.0 / (f * dt_s) > MAX_SCURVE_IMPULSES:
        raise ShapingError(f"scurve_shaper: frequency_hz = {f:g} Hz at dt_s = {dt_s:g} s needs {1.0 / (f * dt_s):.3g} impulses "
                           f"(one period over the step), above {MAX_SCURVE_IMPULSES}; give the mode's frequency (> "
                           f"{1.0 / (MAX_SCURVE_IMPULSES * dt_s):.3g} Hz at this step)")
    n = max(2, int(round(1.0 / (f * dt_s))))
    times = dt_s * np.arange(n)
    return Shaper(times, np.full(n, 1.0 / n), (ShaperDesign("SCURVE", 1.0 / (n * dt_s), 0.0),))


def residual_at(shaper: Shaper, frequencies_hz, damping_ratios) -> np.ndarray:
    """V [-] of ``shaper`` at each (frequency [Hz], damping ratio [-]) pair (arrays of one shape)."""
    f = np.asarray(frequencies_hz, dtype=float)
    z = np.broadcast_to(np.asarray(damping_ratios, dtype=float), f.shape)
    return _v(shaper.times_s, shaper.amplitudes, 2.0 * np.pi * f.ravel(), z.ravel()).reshape(f.shape)


def _v(times, amplitudes, omega, zeta):
    wd = omega * np.sqrt(1.0 - zeta * zeta)
    decay = np.exp(-np.outer(zeta * omega, times[-1] - times))
    phase = np.outer(wd, times)
    return np.abs((amplitudes * decay * np.exp(1j * phase)).sum(axis=1))


def robust_shaper(frequencies_hz, damping_ratios, *, n_impulses: int = 4, max_duration_s: float | None = None) -> Shaper:
    """The minimax shaper over a set of modes (module docstring).

    Args:
        frequencies_hz: Undamped natural frequencies [Hz] the shaper must cover (e.g. every
            grid node x payload of a dynamics map), any shape, > 0.
        damping_ratios: Their damping ratios [-], one or one per frequency, in [0, 1).
        n_impulses: Impulses (3-6).
        max_duration_s: Longest shaper [s] (default: one period of the lowest frequency,
            the delay of a ZVD there).

    Returns:
        A :class:`Shaper` with one design ``"ROBUST"`` at the frequencies' geometric centre,
        ``tolerable_vibration`` its worst V over the points.
    """
    from scipy.optimize import minimize

    f = np.asarray(frequencies_hz, dtype=float).ravel()
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ShapingError(f"robust_shaper: frequencies_hz must be finite and > 0 Hz, got {f[:5].tolist()}")
    z = np.broadcast_to(np.asarray(damping_ratios, dtype=float).ravel(), f.shape).copy()
    for value in np.unique(z):
        check_damping_ratio(value, what="robust_shaper: damping_ratios")
    if not (isinstance(n_impulses, (int, np.integer)) and 3 <= n_impulses <= 6):
        raise ShapingError(f"robust_shaper: n_impulses = {n_impulses!r} must be an integer in [3, 6]")
    longest = 1.0 / f.min() if max_duration_s is None else float(max_duration_s)
    if not (math.isfinite(longest) and longest > 0):
        raise ShapingError(f"robust_shaper: max_duration_s = {max_duration_s!r} must be a number of seconds > 0")
    # the frequencies that matter: the extreme ones and a thinned set between (V is smooth in f)
    order = np.argsort(f)
    keep = np.unique(np.concatenate([order[:: max(1, f.size // 60)], order[-1:]]))
    omega, zeta = 2.0 * np.pi * f[keep], z[keep]
    n = int(n_impulses)
    scale = longest  # times in units of the longest duration

    def unpack(x):
        amplitudes = np.append(x[: n - 1], 1.0 - x[: n - 1].sum())
        times = np.concatenate([[0.0], np.cumsum(x[n - 1 : 2 * n - 2])]) * scale
        return times, amplitudes

    def worst(x):
        times, amplitudes = unpack(x)
        return _v(times, amplitudes, omega, zeta)

    constraints = [{"type": "ineq", "fun": lambda x: x[-1] - worst(x[:-1])},  # s >= V_k
                   {"type": "ineq", "fun": lambda x: 1.0 - x[: n - 1].sum()},  # last amplitude >= 0
                   {"type": "ineq", "fun": lambda x: 1.0 - x[n - 1 : 2 * n - 2].sum()}]  # duration <= longest
    bounds = [(0.0, 1.0)] * (n - 1) + [(1e-6, 1.0)] * (n - 1) + [(0.0, 1.0)]
    centre = float(np.exp(np.log(f).mean()))
    best = None
    for start in _starts(n, centre, float(np.median(z)), longest):
        x0 = np.concatenate([start[1][:-1], np.diff(start[0]) / scale])
        x0 = np.append(x0, worst(x0).max())
        res = minimize(lambda x: x[-1], x0, method="SLSQP", bounds=bounds, constraints=constraints,
                       options={"maxiter": 400, "ftol": 1e-12})
        x = np.clip(res.x, [b[0] for b in bounds], [b[1] for b in bounds])
        times, amplitudes = unpack(x[:-1])
        amplitudes = np.clip(amplitudes, 0.0, None)
        amplitudes = amplitudes / amplitudes.sum()
        value = float(_v(times, amplitudes, 2.0 * np.pi * f, z).max())  # on every point, not only the thinned set
        if best is None or value < best[0]:
            best = (value, times, amplitudes)
    value, times, amplitudes = best
    if value > ROBUST_GIVE_UP:
        raise ShapingError(f"robust_shaper: no {n}-impulse shaper within {longest:.4g} s reduces the residual over "
                           f"{f.min():.4g}-{f.max():.4g} Hz; allow a longer shaper (max_duration_s)")
    keep = amplitudes > 1e-12
    times, amplitudes = times[keep] - times[keep][0], amplitudes[keep] / amplitudes[keep].sum()
    return Shaper(times, amplitudes, (ShaperDesign("ROBUST", centre, float(np.median(z)), value),))


def _starts(n: int, centre_hz: float, zeta: float, longest_s: float):
    """Starting sequences of ``n`` impulses within ``longest_s``: the ZV family's and the EI
    family's of that length at the centre frequency, and a uniform one."""
    candidates = {3: [zvd, ei], 4: [zvdd, two_hump_ei], 5: [three_hump_ei], 6: []}[n]
    out = []
    for design in candidates:
        shaper = design(centre_hz, damping_ratio=min(zeta, 0.2))
        if shaper.n_impulses == n and shaper.duration_s > 0:
            stretch = min(1.0, longest_s / shaper.duration_s)
            out.append((shaper.times_s * stretch * 0.999, shaper.amplitudes))
    out.append((np.linspace(0.0, 0.999 * longest_s, n), np.full(n, 1.0 / n)))
    return out
