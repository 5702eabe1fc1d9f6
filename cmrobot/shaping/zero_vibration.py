"""The zero-vibration shapers ZV, ZVD and ZVDD (Singer & Seering 1990).

N. C. Singer and W. P. Seering, "Preshaping command inputs to reduce system vibration",
ASME J. Dyn. Syst. Meas. Control 112(1), 76-82, 1990. With the damped period
T_d = 2 pi / (omega sqrt(1 - zeta^2)) and K = exp(-zeta pi / sqrt(1 - zeta^2)):

    ZV    A = [1, K] / (1 + K)                      t = [0, T_d/2]
    ZVD   A = [1, 2K, K^2] / (1 + K)^2              t = [0, T_d/2, T_d]
    ZVDD  A = [1, 3K, 3K^2, K^3] / (1 + K)^3        t = [0, T_d/2, T_d, 3 T_d/2]

ZV makes V = 0 at the design frequency; each D adds a zero derivative dV/domega = 0 there
(a wider notch, half a damped period longer). ZVD is ZV convolved with itself, ZVDD three
times, so V_ZVD = V_ZV^2 and V_ZVDD = V_ZV^3 at every frequency.
"""

from __future__ import annotations

import math

import numpy as np

from cmrobot.shaping.residual import check_damping_ratio, check_frequency_hz
from cmrobot.shaping.shaper import Shaper, ShaperDesign

__all__ = ["zv", "zvd", "zvdd"]


def _zv_family(kind: str, order: int, frequency_hz, damping_ratio) -> Shaper:
    f = check_frequency_hz(frequency_hz, what=f"{kind.lower()}: frequency_hz")
    zeta = check_damping_ratio(damping_ratio, what=f"{kind.lower()}: damping_ratio")
    root = math.sqrt(1.0 - zeta * zeta)
    k = math.exp(-zeta * math.pi / root)
    half_period_s = 1.0 / (2.0 * f * root)  # T_d / 2
    index = np.arange(order + 1)
    binomial = np.array([math.comb(order, int(i)) for i in index], dtype=float)
    amplitudes = binomial * k ** index / (1.0 + k) ** order
    return Shaper(index * half_period_s, amplitudes, (ShaperDesign(kind, f, zeta),))


def zv(frequency_hz: float, *, damping_ratio: float = 0.0) -> Shaper:
    """Zero-vibration shaper: 2 impulses, half a damped period long (Singer & Seering 1990).

    Args:
        frequency_hz: Undamped natural frequency of the mode [Hz], > 0.
        damping_ratio: Its damping ratio [-], in [0, 1).
    """
    return _zv_family("ZV", 1, frequency_hz, damping_ratio)


def zvd(frequency_hz: float, *, damping_ratio: float = 0.0) -> Shaper:
    """Zero-vibration-and-derivative shaper: 3 impulses, one damped period long (Singer & Seering 1990)."""
    return _zv_family("ZVD", 2, frequency_hz, damping_ratio)


def zvdd(frequency_hz: float, *, damping_ratio: float = 0.0) -> Shaper:
    """ZVDD shaper (zero vibration, first and second derivative): 4 impulses, 1.5 damped
    periods long (Singer & Seering 1990)."""
    return _zv_family("ZVDD", 3, frequency_hz, damping_ratio)
