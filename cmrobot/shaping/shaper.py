"""The impulse sequence of an input shaper, and its validation.

A shaper is a sequence of impulses (times [s] from 0, amplitudes summing to 1) that a
command is convolved with: the shaped command reaches the same final value, later by the
shaper's duration, and excites a mode near the design frequency far less. Multi-mode
shapers are convolutions of single-mode ones (Singer & Seering 1990, Section 5); their
residual vibration at any frequency is the product of the components'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmrobot.errors import ShapingError

__all__ = ["Shaper", "ShaperDesign", "impulse_sequence", "multi_mode"]

#: Largest |sum of amplitudes - 1| accepted: a shaper must keep the command's final value.
AMPLITUDE_SUM_TOLERANCE = 1e-9
#: Impulses of a convolution closer than this fraction of the duration (or 1e-15 s) are merged.
MERGE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class ShaperDesign:
    """What a single-mode shaper was designed for.

    Attributes:
        kind: ``"ZV"``, ``"ZVD"``, ``"ZVDD"``, ``"EI"``, ``"EI2"`` (2-hump) or ``"EI3"`` (3-hump).
        frequency_hz: Undamped natural frequency of the mode it cancels [Hz].
        damping_ratio: Damping ratio of that mode [-], in [0, 1).
        tolerable_vibration: EI family only: the residual allowed at the humps, as a fraction
            of the unshaped residual (e.g. 0.05); ``None`` for the ZV family.
    """

    kind: str
    frequency_hz: float
    damping_ratio: float
    tolerable_vibration: float | None = None


@dataclass(frozen=True, eq=False)
class Shaper:
    """An impulse sequence and the design(s) it came from.

    Attributes:
        times_s: Impulse times [s], increasing, the first at 0 (read-only array).
        amplitudes: Impulse amplitudes [-], summing to 1 (all >= 0 for the positive shapers
            built here) (read-only array).
        designs: The single-mode designs; one for ZV ... EI3, one per mode for a multi-mode
            shaper (in the order convolved), none for a custom sequence.
    """

    times_s: np.ndarray
    amplitudes: np.ndarray
    designs: tuple[ShaperDesign, ...] = ()

    def __post_init__(self) -> None:
        times, amplitudes = _checked_sequence(self.times_s, self.amplitudes)
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "designs", tuple(self.designs))

    # -- what it is -----------------------------------------------------------------------
    @property
    def kind(self) -> str:
        """``"ZV"`` ... ``"EI3"``; ``"ZV*EI"`` for a convolution; ``"custom"`` without a design."""
        return "*".join(d.kind for d in self.designs) if self.designs else "custom"

    @property
    def duration_s(self) -> float:
        """Delay the shaper adds to a move [s] (time of its last impulse)."""
        return float(self.times_s[-1])

    @property
    def n_impulses(self) -> int:
        """Number of impulses."""
        return int(self.times_s.size)

    @property
    def is_positive(self) -> bool:
        """All amplitudes >= 0 (the shaped command never overshoots the unshaped one's range)."""
        return bool(np.all(self.amplitudes >= 0.0))

    @property
    def design_frequency_hz(self) -> float:
        """Design (undamped natural) frequency [Hz] of a single-mode shaper."""
        return self._single("design_frequency_hz").frequency_hz

    @property
    def damping_ratio(self) -> float:
        """Design damping ratio [-] of a single-mode shaper."""
        return self._single("damping_ratio").damping_ratio

    @property
    def tolerable_vibration(self) -> float | None:
        """Tolerable vibration V [-] of a single-mode EI-family shaper (``None`` for ZV ... ZVDD)."""
        return self._single("tolerable_vibration").tolerable_vibration

    @property
    def frequencies_hz(self) -> tuple[float, ...]:
        """Design frequency [Hz] of every mode the shaper was designed for."""
        return tuple(d.frequency_hz for d in self.designs)

    def _single(self, name: str) -> ShaperDesign:
        if len(self.designs) != 1:
            raise ShapingError(f"Shaper.{name}: this {self.kind} shaper has {len(self.designs)} designs, not one; "
                               "read .designs (one per mode) instead")
        return self.designs[0]

    # -- combining ------------------------------------------------------------------------
    def convolve(self, other: Shaper) -> Shaper:
        """The multi-mode shaper ``self * other`` (every pair of impulses: times added,
        amplitudes multiplied; coincident impulses merged). Its residual vibration at any
        frequency and damping is the product of the two shapers' (Singer & Seering 1990)."""
        if not isinstance(other, Shaper):
            raise ShapingError(f"Shaper.convolve: expected a Shaper, got {type(other).__name__}; build one with "
                               "cmrobot.shaping.zv(...) etc. or impulse_sequence(times_s, amplitudes)")
        times = (self.times_s[:, None] + other.times_s[None, :]).ravel()
        amplitudes = (self.amplitudes[:, None] * other.amplitudes[None, :]).ravel()
        order = np.argsort(times, kind="stable")
        times, amplitudes = times[order], amplitudes[order]
        gap = max(MERGE_TOLERANCE * float(times[-1]), 1e-15)
        starts = np.concatenate([[True], np.diff(times) > gap])
        group = np.cumsum(starts) - 1
        merged_amplitudes = np.bincount(group, weights=amplitudes)
        merged_times = times[starts]
        keep = merged_amplitudes != 0.0
        merged_times, merged_amplitudes = merged_times[keep], merged_amplitudes[keep]
        merged_amplitudes = merged_amplitudes / merged_amplitudes.sum()  # round-off only
        return Shaper(merged_times - merged_times[0], merged_amplitudes, self.designs + other.designs)

    def __repr__(self) -> str:
        return f"Shaper({self.kind}, {self.n_impulses} impulses, duration {self.duration_s:.6g} s)"


def multi_mode(*shapers: Shaper) -> Shaper:
    """The convolution of several shapers (one per mode), e.g. ``multi_mode(zv(3.1), zvd(7.4))``."""
    if not shapers:
        raise ShapingError("multi_mode: no shapers given; pass one shaper per mode, e.g. multi_mode(zv(3.1), zv(7.4))")
    result = shapers[0]
    for shaper in shapers[1:]:
        result = result.convolve(shaper)
    return result


def impulse_sequence(times_s, amplitudes) -> Shaper:
    """A custom shaper from impulse times [s] (>= 0, increasing; shifted to start at 0)
    and amplitudes (summing to 1)."""
    times, amplitudes = _checked_sequence(times_s, amplitudes, shift=True)
    return Shaper(times, amplitudes, ())


def _checked_sequence(times_s, amplitudes, *, shift: bool = False) -> tuple[np.ndarray, np.ndarray]:
    try:
        times = np.array(times_s, dtype=float, copy=True).reshape(-1) if np.ndim(times_s) <= 1 else None
        amps = np.array(amplitudes, dtype=float, copy=True).reshape(-1) if np.ndim(amplitudes) <= 1 else None
    except (TypeError, ValueError) as exc:
        raise ShapingError(f"impulse sequence: times_s and amplitudes must be numbers ({exc}); "
                           "pass two 1-D sequences of floats") from exc
    if times is None or amps is None:
        raise ShapingError(f"impulse sequence: times_s and amplitudes must be 1-D, got shapes {np.shape(times_s)} "
                           f"and {np.shape(amplitudes)}")
    if times.size == 0 or times.size != amps.size:
        raise ShapingError(f"impulse sequence: {times.size} times_s but {amps.size} amplitudes; give one amplitude "
                           "per impulse time (at least one impulse)")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(amps))):
        raise ShapingError(f"impulse sequence: times_s {times.tolist()} and amplitudes {amps.tolist()} must be finite")
    if np.any(times < 0.0):
        raise ShapingError(f"impulse sequence: negative impulse time(s) {times[times < 0].tolist()} s; "
                           "times are measured from the first impulse and must be >= 0")
    if np.any(np.diff(times) < 0.0):
        raise ShapingError(f"impulse sequence: times_s {times.tolist()} are not increasing; sort them "
                           "(with their amplitudes)")
    if shift:
        times = times - times[0]
    elif times[0] != 0.0:
        raise ShapingError(f"impulse sequence: the first impulse is at {times[0]!r} s, not 0; "
                           "use impulse_sequence(), which shifts the sequence to start at 0")
    total = float(amps.sum())
    if not math.isfinite(total) or abs(total - 1.0) > AMPLITUDE_SUM_TOLERANCE:
        raise ShapingError(f"impulse sequence: the amplitudes sum to {total!r}, not 1 (allowed |sum - 1| <= "
                           f"{AMPLITUDE_SUM_TOLERANCE:g}); divide them by their sum so the command keeps its final value")
    times.setflags(write=False)
    amps.setflags(write=False)
    return times, amps
