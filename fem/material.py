"""Isotropic linear-elastic materials.

Units: Young's modulus ``E_pa`` and shear modulus ``G_pa`` in Pa (N/m²),
density ``rho_kgm3`` in kg/m³.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._validate import finite, positive, text
from .errors import FEMInputError

__all__ = ["ALUMINIUM_6061_T6", "BEARING_STEEL_52100", "Material"]


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic material.

    Attributes:
        E_pa: Young's modulus in Pa.
        G_pa: Shear modulus in Pa.
        rho_kgm3: Mass density in kg/m³.
        name: Free-text label (not used in computations).

    Raises:
        FEMInputError: If any of E, G, rho is not finite and > 0.
    """

    E_pa: float
    G_pa: float
    rho_kgm3: float
    name: str = ""

    def __post_init__(self) -> None:
        text(self.name, "Material name")
        hint = "Give the value in SI units (Pa, kg/m³)."
        object.__setattr__(self, "E_pa", positive(self.E_pa, "Material E_pa", "Pa", hint))
        object.__setattr__(self, "G_pa", positive(self.G_pa, "Material G_pa", "Pa", hint))
        object.__setattr__(self, "rho_kgm3", positive(self.rho_kgm3, "Material rho_kgm3", "kg/m³", hint))

    @classmethod
    def from_poisson(cls, E_pa: float, nu: float, rho_kgm3: float, name: str = "") -> Material:
        """Build a material from E (Pa), Poisson's ratio ν (-) and ρ (kg/m³).

        ``G = E / (2 (1 + ν))``.

        Raises:
            FEMInputError: If ν is not in (-1, 0.5) or E, ρ are invalid.
        """
        nu_f = finite(nu, "Poisson's ratio nu", "dimensionless")
        if not -1.0 < nu_f < 0.5:
            raise FEMInputError(
                f"Poisson's ratio nu must lie in (-1, 0.5), got {nu!r}. "
                "Typical metals have nu ~ 0.3."
            )
        E = positive(E_pa, "Material E_pa", "Pa")
        return cls(E_pa=E, G_pa=E / (2.0 * (1.0 + nu_f)), rho_kgm3=rho_kgm3, name=name)

    @property
    def poisson_ratio(self) -> float:
        """Poisson's ratio ν = E/(2G) − 1 (dimensionless)."""
        return self.E_pa / (2.0 * self.G_pa) - 1.0


#: Aluminium alloy 6061-T6 (ASM handbook values): E = 68.9 GPa, G = 26 GPa,
#: ρ = 2700 kg/m³.
ALUMINIUM_6061_T6 = Material(E_pa=68.9e9, G_pa=26.0e9, rho_kgm3=2700.0, name="Al 6061-T6")

#: Through-hardened bearing steel AISI 52100: E = 210 GPa, ν = 0.3
#: (G = 80.8 GPa), ρ = 7810 kg/m³.
BEARING_STEEL_52100 = Material(
    E_pa=210.0e9, G_pa=210.0e9 / 2.6, rho_kgm3=7810.0, name="AISI 52100 bearing steel"
)
