"""Input shaping: shaper designs, their residual vibration and sensitivity, and the
convolution of sampled references with them.

The shapers are pure mathematics (NumPy and SciPy only) and know nothing of robots; the
robot-aware parts (:func:`shape_move`, :func:`mode_map`, :func:`scheduled_shaper`,
:class:`ShapedMove`, :class:`ModeMap`) are imported on first use, so that
``import cmrobot.shaping`` stays light.

* :func:`zv`, :func:`zvd`, :func:`zvdd`: Singer & Seering 1990.
* :func:`ei`, :func:`two_hump_ei`, :func:`three_hump_ei`: Singhose et al. 1994 / 1997.
* :class:`Shaper` (impulse times [s], amplitudes, designs), :meth:`Shaper.convolve` and
  :func:`multi_mode` for several modes, :func:`impulse_sequence` for a custom one.
* :func:`residual_vibration` / :func:`residual_vibration_percent`: V(omega, zeta).
* :func:`sensitivity_curve`: V against the frequency ratio, and the insensitive band.
* :func:`shape_reference`: a sampled reference convolved with a shaper.
* :func:`shape_move`: a planned move (Ruckig, toppra) shaped, the drive limits re-checked
  (:mod:`~cmrobot.shaping.moves`).
* :func:`design_shaper`, :func:`robust_shaper`, :func:`scurve_shaper`: designs for the arm's
  modes (:mod:`~cmrobot.shaping.design`); :func:`mode_map`, :func:`scheduled_shaper`: the
  modes over pose x payload, cached, and the shaper of each leg (:mod:`~cmrobot.shaping.schedule`).
"""

from __future__ import annotations

from cmrobot.shaping.apply import ShapedReference, shape_reference
from cmrobot.shaping.design import design_shaper, robust_shaper, scurve_shaper
from cmrobot.shaping.extra_insensitive import ei, three_hump_ei, two_hump_ei
from cmrobot.shaping.residual import SensitivityCurve, residual_vibration, residual_vibration_percent, sensitivity_curve
from cmrobot.shaping.shaper import Shaper, ShaperDesign, impulse_sequence, multi_mode
from cmrobot.shaping.zero_vibration import zv, zvd, zvdd

__all__ = [
    "ModeMap",
    "SensitivityCurve",
    "ShapedMove",
    "ShapedReference",
    "Shaper",
    "ShaperDesign",
    "design_shaper",
    "ei",
    "impulse_sequence",
    "mode_map",
    "multi_mode",
    "residual_vibration",
    "residual_vibration_percent",
    "robust_shaper",
    "scheduled_shaper",
    "scurve_shaper",
    "sensitivity_curve",
    "shape_move",
    "shape_reference",
    "three_hump_ei",
    "two_hump_ei",
    "zv",
    "zvd",
    "zvdd",
]

#: Robot-aware names, imported on first use (they pull in cmrobot.motion and Pinocchio).
_LAZY = {"ShapedMove": "moves", "shape_move": "moves", "ModeMap": "schedule", "mode_map": "schedule",
         "scheduled_shaper": "schedule"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"cmrobot.shaping.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'cmrobot.shaping' has no attribute {name!r}")
