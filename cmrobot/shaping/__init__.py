"""Input shaping: shaper designs, their residual vibration and sensitivity, and the
convolution of sampled references with them.

Pure mathematics (NumPy and SciPy only): the shapers know nothing of robots.

* :func:`zv`, :func:`zvd`, :func:`zvdd`: Singer & Seering 1990.
* :func:`ei`, :func:`two_hump_ei`, :func:`three_hump_ei`: Singhose et al. 1994 / 1997.
* :class:`Shaper` (impulse times [s], amplitudes, designs), :meth:`Shaper.convolve` and
  :func:`multi_mode` for several modes, :func:`impulse_sequence` for a custom one.
* :func:`residual_vibration` / :func:`residual_vibration_percent`: V(omega, zeta).
* :func:`sensitivity_curve`: V against the frequency ratio, and the insensitive band.
* :func:`shape_reference`: a sampled reference convolved with a shaper.
"""

from __future__ import annotations

from cmrobot.shaping.apply import ShapedReference, shape_reference
from cmrobot.shaping.extra_insensitive import ei, three_hump_ei, two_hump_ei
from cmrobot.shaping.residual import SensitivityCurve, residual_vibration, residual_vibration_percent, sensitivity_curve
from cmrobot.shaping.shaper import Shaper, ShaperDesign, impulse_sequence, multi_mode
from cmrobot.shaping.zero_vibration import zv, zvd, zvdd

__all__ = [
    "SensitivityCurve",
    "ShapedReference",
    "Shaper",
    "ShaperDesign",
    "ei",
    "impulse_sequence",
    "multi_mode",
    "residual_vibration",
    "residual_vibration_percent",
    "sensitivity_curve",
    "shape_reference",
    "three_hump_ei",
    "two_hump_ei",
    "zv",
    "zvd",
    "zvdd",
]
