"""Rayleigh damping ``C = α M + β K``.

Modal damping ratio of a mode with circular frequency ω (rad/s):
``ζ(ω) = α/(2ω) + β ω/2``.  ``α`` is in 1/s, ``β`` in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._validate import non_negative, positive
from .errors import FEMInputError

__all__ = ["RayleighDamping", "rayleigh_ratio"]


def rayleigh_ratio(alpha_per_s: float, beta_s: float, omega_rad_s) -> np.ndarray:
    """Damping ratio ζ(ω) = α/(2ω) + βω/2 (dimensionless) of Rayleigh damping.

    Args:
        alpha_per_s: Mass-proportional coefficient α in 1/s.
        beta_s: Stiffness-proportional coefficient β in s.
        omega_rad_s: Circular frequency/frequencies ω in rad/s (> 0).
    """
    w = np.asarray(omega_rad_s, dtype=float)
    with np.errstate(divide="ignore"):
        return alpha_per_s / (2.0 * w) + beta_s * w / 2.0


@dataclass(frozen=True)
class RayleighDamping:
    """Rayleigh damping coefficients.

    Attributes:
        alpha_per_s: α in 1/s (mass proportional, >= 0).
        beta_s: β in s (stiffness proportional, >= 0).
    """

    alpha_per_s: float = 0.0
    beta_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha_per_s", non_negative(self.alpha_per_s, "Rayleigh alpha_per_s", "1/s"))
        object.__setattr__(self, "beta_s", non_negative(self.beta_s, "Rayleigh beta_s", "s"))

    @classmethod
    def from_ratios(cls, f1_hz: float, zeta1: float, f2_hz: float, zeta2: float) -> "RayleighDamping":
        """Coefficients that give ζ1 at f1 (Hz) and ζ2 at f2 (Hz).

        Solves ``[[1/(2ω1), ω1/2], [1/(2ω2), ω2/2]] [α, β]ᵀ = [ζ1, ζ2]ᵀ``.

        Raises:
            FEMInputError: If f1 == f2, a frequency is not > 0, a ratio is
                negative, or the solution has α < 0 or β < 0 (ζ2/ζ1 outside
                [f1/f2, f2/f1]).
        """
        f1 = positive(f1_hz, "f1_hz", "Hz")
        f2 = positive(f2_hz, "f2_hz", "Hz")
        z1 = non_negative(zeta1, "zeta1", "(dimensionless)")
        z2 = non_negative(zeta2, "zeta2", "(dimensionless)")
        if math.isclose(f1, f2, rel_tol=1e-12):
            raise FEMInputError(f"f1_hz and f2_hz must differ, got {f1_hz!r} and {f2_hz!r} Hz.")
        w1, w2 = 2.0 * math.pi * f1, 2.0 * math.pi * f2
        A = np.array([[1.0 / (2.0 * w1), w1 / 2.0], [1.0 / (2.0 * w2), w2 / 2.0]])
        alpha, beta = np.linalg.solve(A, [z1, z2])
        tol = 1e-14 * max(abs(alpha), abs(beta) * w1 * w2, 1e-300)
        if alpha < -tol or beta < -tol / (w1 * w2):
            raise FEMInputError(
                f"damping targets zeta1={zeta1!r} at {f1_hz!r} Hz and zeta2={zeta2!r} at {f2_hz!r} Hz give "
                f"negative Rayleigh coefficients (alpha={alpha:g} 1/s, beta={beta:g} s); keep zeta2/zeta1 "
                "between f1/f2 and f2/f1."
            )
        return cls(max(float(alpha), 0.0), max(float(beta), 0.0))

    def ratio(self, omega_rad_s) -> np.ndarray:
        """ζ at circular frequency ω (rad/s)."""
        return rayleigh_ratio(self.alpha_per_s, self.beta_s, omega_rad_s)

    def ratio_at_hz(self, frequency_hz) -> np.ndarray:
        """ζ at frequency f (Hz)."""
        return self.ratio(2.0 * np.pi * np.asarray(frequency_hz, dtype=float))

    def matrix(self, mass, stiffness):
        """C = α M + β K (same type as the inputs; N·s/m entries)."""
        if sp.issparse(mass):
            return (self.alpha_per_s * mass + self.beta_s * stiffness).tocsr()
        return self.alpha_per_s * np.asarray(mass) + self.beta_s * np.asarray(stiffness)

