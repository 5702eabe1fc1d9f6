"""Convolving a sampled reference (joint angles, positions) with a shaper.

The shaped reference is y(t) = sum_i A_i r(t - t_i), where r holds its first value before
the start and its last value after the end; it is as long as the reference plus the
shaper's duration and ends at the same value. Impulse times that fall between samples
are handled by linear interpolation of r (exact for a piecewise-linear reference, and
within O(dt^2 r'') otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmrobot.errors import ShapingError
from cmrobot.shaping.shaper import Shaper

__all__ = ["ShapedReference", "shape_reference"]

#: Largest relative deviation of a sampling step from the mean step accepted as uniform.
UNIFORM_STEP_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class ShapedReference:
    """A reference convolved with a shaper.

    Attributes:
        t_s: Sample times [s], the input's extended by the shaper's duration (uniform step).
        reference: Shaped reference, (len(t_s),) or (len(t_s), m), in the input's units.
        shaper: The shaper applied.
    """

    t_s: np.ndarray
    reference: np.ndarray
    shaper: Shaper

    @property
    def delay_s(self) -> float:
        """Time the shaping adds to the move [s] (the shaper's duration)."""
        return self.shaper.duration_s

    @property
    def dt_s(self) -> float:
        """Sampling step [s]."""
        return float(self.t_s[1] - self.t_s[0])


def shape_reference(t_s, reference, shaper: Shaper) -> ShapedReference:
    """Convolve a uniformly sampled reference with ``shaper``.

    Args:
        t_s: Sample times [s], >= 2, uniformly spaced and increasing.
        reference: Samples, shape (n,) or (n, m) (one column per joint), any unit.
        shaper: The :class:`Shaper`.

    Returns:
        A :class:`ShapedReference` whose time axis runs ceil(duration / dt) samples
        past the input's.
    """
    if not isinstance(shaper, Shaper):
        raise ShapingError(f"shape_reference: shaper must be a Shaper, got {type(shaper).__name__}")
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(reference, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ShapingError(f"shape_reference: t_s must be 1-D with >= 2 samples, got shape {t.shape}")
    if r.ndim not in (1, 2) or r.shape[0] != t.size:
        raise ShapingError(f"shape_reference: reference has shape {r.shape}; expected ({t.size},) or ({t.size}, m), "
                           "one row per sample of t_s")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise ShapingError("shape_reference: t_s and reference must be finite (found NaN or inf)")
    steps = np.diff(t)
    dt = float(t[-1] - t[0]) / (t.size - 1)
    if dt <= 0 or np.max(np.abs(steps - dt)) > UNIFORM_STEP_TOLERANCE * dt:
        raise ShapingError(f"shape_reference: t_s must be increasing with a uniform step (steps from {steps.min():.6g} "
                           f"to {steps.max():.6g} s); resample the reference, e.g. with numpy.interp")
    n = t.size
    extra = int(math.ceil(shaper.duration_s / dt - 1e-9))
    n_out = n + extra
    column = r.reshape(n, -1)
    shifts = shaper.times_s / dt
    whole = np.floor(shifts).astype(int)
    frac = shifts - whole
    up = frac > 1.0 - 1e-9  # within round-off of the next sample
    whole[up] += 1
    frac[up] = 0.0
    front = int(whole.max()) + 1
    # the reference held at its first value before and at its last value after: every
    # shifted copy is then a slice (sample j - k of the reference is padded[front + j - k])
    padded = np.concatenate([np.repeat(column[:1], front, axis=0), column, np.repeat(column[-1:], extra + 1, axis=0)])
    out = np.zeros((n_out, column.shape[1]))
    for k, f, amplitude in zip(whole.tolist(), frac.tolist(), shaper.amplitudes.tolist()):
        start = front - k
        out += (amplitude * (1.0 - f)) * padded[start:start + n_out]
        if f != 0.0:
            out += (amplitude * f) * padded[start - 1:start - 1 + n_out]
    j = np.arange(n_out)
    t_out = t[0] + dt * j
    shaped = out.reshape((n_out,) + r.shape[1:])
    t_out.setflags(write=False)
    shaped.setflags(write=False)
    return ShapedReference(t_out, shaped, shaper)
