"""Rayleigh damping ``C = α M + β K``.

Modal damping ratio of a mode with circular frequency ω (rad/s):
``ζ(ω) = α/(2ω) + β ω/2``.  ``α`` is in 1/s, ``β`` in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from ._types import FloatArray, SparseMatrix
from ._validate import finite_array, non_negative, positive
from .errors import FEMInputError

__all__ = ["RayleighDamping", "rayleigh_ratio"]


def rayleigh_ratio(alpha_per_s: float, beta_s: float, omega_rad_s: npt.ArrayLike) -> FloatArray:
    """Damping ratio ζ(ω) = α/(2ω) + βω/2 (dimensionless) of Rayleigh damping.

    Args:
        alpha_per_s: Mass-proportional coefficient α in 1/s (>= 0).
        beta_s: Stiffness-proportional coefficient β in s (>= 0).
        omega_rad_s: Circular frequency/frequencies ω in rad/s (> 0).

    Raises:
        FEMInputError: If a coefficient is negative or out of range, or a frequency is
            not a finite number > 0 (ζ is infinite at ω = 0 when α > 0).
    """
    a = non_negative(alpha_per_s, "Rayleigh alpha_per_s", "1/s")
    b = non_negative(beta_s, "Rayleigh beta_s", "s")
    w = finite_array(omega_rad_s, "omega_rad_s", "rad/s")
    if not np.all(w > 0.0):
        i = int(np.flatnonzero(~(w > 0.0).ravel())[0])
        raise FEMInputError(f"omega_rad_s must be > 0 rad/s, got {w.ravel()[i]!r} at index {i}.")
    out: FloatArray = a / (2.0 * w) + b * w / 2.0
    return out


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
    def from_ratios(cls, f1_hz: float, zeta1: float, f2_hz: float, zeta2: float) -> RayleighDamping:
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

    def ratio(self, omega_rad_s: npt.ArrayLike) -> FloatArray:
        """ζ at circular frequency ω (rad/s, > 0)."""
        return rayleigh_ratio(self.alpha_per_s, self.beta_s, omega_rad_s)

    def ratio_at_hz(self, frequency_hz: npt.ArrayLike) -> FloatArray:
        """ζ at frequency f (Hz, > 0)."""
        f = finite_array(frequency_hz, "frequency_hz", "Hz")
        return self.ratio(2.0 * np.pi * f)

    @overload
    def matrix(self, mass: SparseMatrix, stiffness: SparseMatrix) -> SparseMatrix: ...

    @overload
    def matrix(self, mass: FloatArray, stiffness: FloatArray) -> FloatArray: ...

    def matrix(self, mass: SparseMatrix | FloatArray, stiffness: SparseMatrix | FloatArray) -> SparseMatrix | FloatArray:
        """C = α M + β K (same type as the inputs; N·s/m entries).

        Raises:
            FEMInputError: If C has entries that overflow (inf/NaN): β or α is too
                large for the matrices' scale.
        """
        mixed = FEMInputError("mass and stiffness must both be sparse matrices or both be arrays.")
        if isinstance(mass, sp.spmatrix):
            if not isinstance(stiffness, sp.spmatrix):
                raise mixed
            C = sp.csr_matrix(self.alpha_per_s * mass + self.beta_s * stiffness)
            self._check_finite(C.data, float(abs(stiffness).max()))
            return C
        if isinstance(stiffness, sp.spmatrix):
            raise mixed
        K = np.asarray(stiffness, dtype=np.float64)
        Cd: FloatArray = self.alpha_per_s * np.asarray(mass, dtype=np.float64) + self.beta_s * K
        self._check_finite(Cd, float(np.abs(K).max(initial=0.0)))
        return Cd

    def _check_finite(self, values: FloatArray, k_max: float) -> None:
        if not np.all(np.isfinite(values)):
            raise FEMInputError(
                f"damping C = alpha M + beta K overflows (alpha = {self.alpha_per_s:g} 1/s, beta = {self.beta_s:g} s, "
                f"max |K| = {k_max:g}); use damping coefficients of a physical size "
                "(RayleighDamping.from_ratios gives them from damping ratios)."
            )

