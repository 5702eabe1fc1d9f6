"""Residual vibration of an impulse sequence, and sensitivity curves.

For a mode of undamped natural frequency omega = 2 pi f [rad/s] and damping ratio zeta,
an impulse sequence (A_i at t_i, i = 1..N) leaves, after its last impulse, a vibration
whose amplitude relative to that of a single unit impulse is (Singer & Seering 1990, eq. 3)

    V(omega, zeta) = | sum_i A_i exp(-zeta omega (t_N - t_i)) exp(j omega_d t_i) |,
    omega_d = omega sqrt(1 - zeta^2).

It is the residual amplitude a given time after the last impulse over that of the unshaped
command (one unit impulse, or the unshaped step / move) the same time after its end; at
one and the same absolute time the ratio is V exp(zeta omega t_N). The same ratio holds
for any command convolved with the sequence (a step, a move), since the system is linear. ``residual_vibration`` returns it as a fraction (1 = unshaped),
``residual_vibration_percent`` as a percentage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from cmrobot.errors import ShapingError
from cmrobot.shaping.shaper import Shaper

__all__ = ["SensitivityCurve", "residual_vibration", "residual_vibration_percent", "sensitivity_curve"]

#: Relative slack of the band test V <= tolerance (1 + slack): a hump that touches the
#: tolerance (an EI shaper read at its own V) stays inside the band despite round-off.
BAND_SLACK = 1e-6


def check_damping_ratio(damping_ratio, *, what: str = "damping_ratio") -> float:
    """``damping_ratio`` as a float in [0, 1), else :class:`ShapingError`."""
    try:
        zeta = float(damping_ratio)
    except (TypeError, ValueError) as exc:
        raise ShapingError(f"{what} must be a number in [0, 1), got {damping_ratio!r}") from exc
    if not (0.0 <= zeta < 1.0):
        raise ShapingError(f"{what} = {damping_ratio!r} is outside [0, 1): input shapers are for underdamped "
                           "modes; give the mode's damping ratio, e.g. 0.02")
    return zeta


def check_frequency_hz(frequency_hz, *, what: str = "frequency_hz") -> float:
    """``frequency_hz`` as a positive finite float, else :class:`ShapingError`."""
    try:
        f = float(frequency_hz)
    except (TypeError, ValueError) as exc:
        raise ShapingError(f"{what} must be a positive number of Hz, got {frequency_hz!r}") from exc
    if not (math.isfinite(f) and f > 0.0):
        raise ShapingError(f"{what} = {frequency_hz!r} Hz is not allowed: a design frequency must be finite and > 0 "
                           "(the undamped natural frequency of the mode to cancel)")
    return f


def residual_vibration(shaper: Shaper, frequency_hz, damping_ratio=0.0):
    """Residual vibration V of ``shaper`` on a mode, as a fraction of the unshaped one.

    Args:
        shaper: Any impulse sequence (:class:`Shaper`).
        frequency_hz: Undamped natural frequency of the mode [Hz], >= 0; a scalar or an
            array of any shape (vectorised).
        damping_ratio: Damping ratio of the mode [-], in [0, 1).

    Returns:
        V [-] (0 = no residual vibration, 1 = as unshaped), a float or an array shaped like
        ``frequency_hz``.
    """
    zeta = check_damping_ratio(damping_ratio)
    f = np.asarray(frequency_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0.0):
        bad = f[~(np.isfinite(f) & (f >= 0.0))] if f.ndim else f
        raise ShapingError(f"residual_vibration: frequency_hz must be finite and >= 0, got {np.ravel(bad)[:5].tolist()} Hz")
    omega = 2.0 * np.pi * f[..., None]
    t, a = shaper.times_s, shaper.amplitudes
    decay = np.exp(-zeta * omega * (t[-1] - t))
    phase = omega * math.sqrt(1.0 - zeta * zeta) * t
    value = np.hypot((a * decay * np.cos(phase)).sum(axis=-1), (a * decay * np.sin(phase)).sum(axis=-1))
    return float(value) if value.ndim == 0 else value


def residual_vibration_percent(shaper: Shaper, frequency_hz, damping_ratio=0.0):
    """:func:`residual_vibration` in percent of the unshaped residual [%]."""
    return 100.0 * residual_vibration(shaper, frequency_hz, damping_ratio)


@dataclass(frozen=True, eq=False)
class SensitivityCurve:
    """Residual vibration against the ratio of the mode's frequency to a reference frequency.

    Attributes:
        frequency_ratios: omega / omega_ref [-] (read-only array).
        residual: V [-] at each ratio (fraction of the unshaped residual).
        reference_frequency_hz: omega_ref / 2 pi [Hz] (the design frequency by default).
        damping_ratio: Damping ratio of the mode the curve is for [-].
        tolerance: Residual [-] that defines the insensitive band.
        band_low_ratio, band_high_ratio: Edges of the band around ratio 1 where
            V <= tolerance (NaN when V(1) > tolerance); an edge at the end of the ratios
            is where the curve stops, see ``band_clipped``.
        band_clipped: The band reaches an end of ``frequency_ratios`` (it may be wider).
        kind: The shaper's kind (``"ZV"`` ...).
        shaper: The shaper.
    """

    frequency_ratios: np.ndarray
    residual: np.ndarray
    reference_frequency_hz: float
    damping_ratio: float
    tolerance: float
    band_low_ratio: float
    band_high_ratio: float
    band_clipped: bool
    kind: str
    shaper: Shaper

    @property
    def insensitivity(self) -> float:
        """Width of the band where V <= tolerance, over the reference frequency [-]
        (Singhose's insensitivity; ZV at 5 %: 0.064, i.e. +-3.2 %); 0 when there is none."""
        width = self.band_high_ratio - self.band_low_ratio
        return float(width) if math.isfinite(width) else 0.0

    @property
    def residual_percent(self) -> np.ndarray:
        """V in percent [%]."""
        return 100.0 * self.residual

    @property
    def frequencies_hz(self) -> np.ndarray:
        """The frequencies [Hz] the ratios stand for."""
        return self.frequency_ratios * self.reference_frequency_hz


def sensitivity_curve(shaper: Shaper, *, ratios=None, damping_ratio=None, tolerance: float = 0.05,
                      reference_frequency_hz=None) -> SensitivityCurve:
    """Sensitivity curve of ``shaper``: V against omega / omega_ref, and its insensitive band.

    Args:
        shaper: The shaper.
        ratios: Frequency ratios [-] (>= 0, increasing); default 0 ... 2 in 801 points.
        damping_ratio: Damping ratio of the mode [-]; default the shaper's design damping
            (the first mode's for a multi-mode shaper, 0 for a custom sequence).
        tolerance: Residual [-] in (0, 1) bounding the insensitive band (0.05 = 5 %).
        reference_frequency_hz: omega_ref / 2 pi [Hz]; default the shaper's design
            frequency (the lowest for a multi-mode shaper); required for a custom sequence.

    Returns:
        A :class:`SensitivityCurve`. The band edges are found by root-finding between the
        samples, so they do not depend on the grid's spacing (only whether a narrow
        excursion above the tolerance between two samples is seen does).
    """
    if reference_frequency_hz is None:
        if not shaper.designs:
            raise ShapingError("sensitivity_curve: a custom impulse sequence has no design frequency; "
                               "pass reference_frequency_hz=")
        reference_frequency_hz = min(shaper.frequencies_hz)
    f_ref = check_frequency_hz(reference_frequency_hz, what="reference_frequency_hz")
    if damping_ratio is None:
        damping_ratio = shaper.designs[0].damping_ratio if shaper.designs else 0.0
    zeta = check_damping_ratio(damping_ratio)
    tol = float(tolerance)
    if not (0.0 < tol < 1.0):
        raise ShapingError(f"sensitivity_curve: tolerance = {tolerance!r} is outside (0, 1); it is a fraction of the "
                           "unshaped residual, e.g. 0.05 for 5 %")
    r = np.linspace(0.0, 2.0, 801) if ratios is None else np.array(ratios, dtype=float).reshape(-1)
    if r.size < 2 or not np.all(np.isfinite(r)) or np.any(r < 0) or np.any(np.diff(r) <= 0):
        raise ShapingError(f"sensitivity_curve: ratios must be >= 2 finite values >= 0, strictly increasing; got {r[:6].tolist()}...")
    r.setflags(write=False)
    v = np.asarray(residual_vibration(shaper, r * f_ref, zeta))
    v.setflags(write=False)
    low, high, clipped = _band(shaper, r, v, f_ref, zeta, tol)
    return SensitivityCurve(r, v, f_ref, zeta, tol, low, high, clipped, shaper.kind, shaper)


def _band(shaper, r, v, f_ref, zeta, tol) -> tuple[float, float, bool]:
    """Edges of the band around ratio 1: samples above tol (1 + BAND_SLACK) end it, the
    edge is the root of V = tol between the last sample inside and the first outside."""
    limit = tol * (1.0 + BAND_SLACK)

    def excess(ratio: float) -> float:
        return residual_vibration(shaper, ratio * f_ref, zeta) - tol

    if not (r[0] <= 1.0 <= r[-1]) or excess(1.0) > tol * BAND_SLACK:
        return math.nan, math.nan, False
    edges, clipped = [], False
    for side in (-1, +1):
        points = r[r < 1.0][::-1] if side < 0 else r[r > 1.0]
        values = v[r < 1.0][::-1] if side < 0 else v[r > 1.0]
        outside = np.nonzero(values > limit)[0]
        if outside.size == 0:
            edges.append(float(points[-1]) if points.size else 1.0)
            clipped = True
            continue
        k = int(outside[0])
        inner = 1.0 if k == 0 else float(points[k - 1])
        if excess(inner) >= 0.0:  # a sample within the slack: the edge is there
            edges.append(inner)
            continue
        edges.append(float(brentq(excess, min(inner, points[k]), max(inner, points[k]), xtol=1e-14, rtol=1e-13)))
    return edges[0], edges[1], clipped
