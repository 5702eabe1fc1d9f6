"""Cross-section properties of beam members.

Local section axes: ``y`` and ``z`` are the principal axes of the section,
the member axis is local ``x``.  Conventions and units:

* ``area_m2`` A in m².
* ``iy_m4`` = ∫ z² dA (bending about local y, i.e. deflection ``w`` along z),
  ``iz_m4`` = ∫ y² dA (bending about local z, deflection ``v`` along y), m⁴.
* ``j_m4`` Saint-Venant torsion constant J (GJ is the torsional stiffness), m⁴.
* ``ip_m4`` polar moment of area Ip = Iy + Iz, m⁴ — used for the torsional
  *rotary inertia* ρ·Ip per unit length.  For non-circular sections J < Ip
  (for a 2:1 solid rectangle J/Ip ≈ 0.73); codes that use ρJ for the torsional
  inertia underestimate it.
* ``shear_area_y_m2``, ``shear_area_z_m2``: shear areas A_sy, A_sz (m²) for shear
  along local y and local z (OpenSees' Avy, Avz). The hand formulas below set both to
  A/k with the shear correction factor k (default 6/5, the paper's value, exact for a
  solid rectangle); thin-walled boxes have very different, unequal shear areas —
  :mod:`fem.section_solver` computes them from the warping function.

Formulas:

* Solid rectangle: exact Saint-Venant series
  J = (a b³/3) [1 − (192/π⁵)(b/a) Σ_{n odd} tanh(nπa/2b)/n⁵], a ≥ b sides.
* Hollow rectangle (box, uniform wall t): A, Iy, Iz exact; J by Bredt's
  thin-walled formula on the wall mid-line,
  J = 2 t (b−t)² (h−t)² / (b + h − 2t).  This is an *approximation*
  (thin-wall theory): it is accurate to a few per cent for t ≲ 0.1·min(b, h)
  and increasingly inaccurate for thick walls.
* Solid circle and tube: exact, J = Ip.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ._validate import integer, positive, text
from .errors import FEMInputError

__all__ = [
    "DEFAULT_SHEAR_FACTOR",
    "Section",
    "circle",
    "hollow_rectangle",
    "rectangle",
    "rectangle_torsion_constant",
    "tube",
]

#: Shear correction factor k used by the paper (A_s = A/k).
DEFAULT_SHEAR_FACTOR = 6.0 / 5.0


@dataclass(frozen=True)
class Section:
    """Beam cross-section properties (SI units).

    Attributes:
        area_m2: Area A in m².
        iy_m4: Second moment of area about local y, Iy, in m⁴.
        iz_m4: Second moment of area about local z, Iz, in m⁴.
        j_m4: Saint-Venant torsion constant J in m⁴.
        ip_m4: Polar moment of area in m⁴ (``None`` → Iy + Iz).
        shear_area_y_m2: Shear area for shear along local y, m² (``None`` → A/k, k = 6/5).
        shear_area_z_m2: Shear area for shear along local z, m² (``None`` → A/k, k = 6/5).
        name: Free-text label.

    Raises:
        FEMInputError: If a property is not finite and > 0.
    """

    area_m2: float
    iy_m4: float
    iz_m4: float
    j_m4: float
    ip_m4: float | None = None
    shear_area_y_m2: float | None = None
    shear_area_z_m2: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        text(self.name, "Section name")
        for attr, unit in (
            ("area_m2", "m²"),
            ("iy_m4", "m⁴"),
            ("iz_m4", "m⁴"),
            ("j_m4", "m⁴"),
        ):
            object.__setattr__(self, attr, positive(getattr(self, attr), f"Section {attr}", unit))
        for attr in ("shear_area_y_m2", "shear_area_z_m2"):
            value = getattr(self, attr)
            value = self.area_m2 / DEFAULT_SHEAR_FACTOR if value is None else positive(value, f"Section {attr}", "m²")
            object.__setattr__(self, attr, value)
        if self.ip_m4 is None:
            object.__setattr__(self, "ip_m4", self.iy_m4 + self.iz_m4)
        else:
            object.__setattr__(self, "ip_m4", positive(self.ip_m4, "Section ip_m4", "m⁴"))

    @property
    def shear_factors(self) -> tuple[float, float]:
        """Shear correction factors (k_y, k_z) = A / (A_sy, A_sz), dimensionless."""
        assert self.shear_area_y_m2 is not None and self.shear_area_z_m2 is not None
        return self.area_m2 / self.shear_area_y_m2, self.area_m2 / self.shear_area_z_m2

    def scaled(self, fA: float = 1.0, fIy: float = 1.0, fIz: float = 1.0, fJ: float = 1.0) -> Section:
        """Return the section with fitting factors applied (paper notation).

        ``A = fA·A'`` (and both shear areas, so k is kept), ``Iy = fIy·I'y``,
        ``Iz = fIz·I'z``, ``J = fJ·J'``.  The
        polar moment used for torsional rotary inertia follows the scaled
        bending moments: ``Ip = fIy·I'y + fIz·I'z`` if the original Ip was
        Iy + Iz, otherwise ``Ip`` is scaled by ``(fIy + fIz)/2``.

        Args:
            fA: Factor on the area (dimensionless, > 0).
            fIy: Factor on Iy (dimensionless, > 0).
            fIz: Factor on Iz (dimensionless, > 0).
            fJ: Factor on J (dimensionless, > 0).

        Raises:
            FEMInputError: If a factor is not finite and > 0.
        """
        fA = positive(fA, "fitting factor fA", "(dimensionless)")
        fIy = positive(fIy, "fitting factor fIy", "(dimensionless)")
        fIz = positive(fIz, "fitting factor fIz", "(dimensionless)")
        fJ = positive(fJ, "fitting factor fJ", "(dimensionless)")
        assert self.ip_m4 is not None and self.shear_area_y_m2 is not None and self.shear_area_z_m2 is not None
        if math.isclose(self.ip_m4, self.iy_m4 + self.iz_m4, rel_tol=1e-12):
            ip = fIy * self.iy_m4 + fIz * self.iz_m4
        else:
            ip = 0.5 * (fIy + fIz) * self.ip_m4
        return replace(
            self,
            area_m2=fA * self.area_m2,
            shear_area_y_m2=fA * self.shear_area_y_m2,
            shear_area_z_m2=fA * self.shear_area_z_m2,
            iy_m4=fIy * self.iy_m4,
            iz_m4=fIz * self.iz_m4,
            j_m4=fJ * self.j_m4,
            ip_m4=ip,
        )


def _built(label: str, make: Callable[[], Section]) -> Section:
    """``make()``, with a property that leaves the accepted range reported for the section."""
    try:
        return make()
    except (FEMInputError, OverflowError) as exc:
        raise FEMInputError(
            f"{label}: its section properties leave the accepted range ({exc}); check the dimensions (m)."
        ) from None


def rectangle_torsion_constant(side_a_m: float, side_b_m: float, n_terms: int = 60) -> float:
    """Saint-Venant torsion constant of a solid rectangle (m⁴).

    Exact series solution (Timoshenko & Goodier):
    ``J = (a b³/3) [1 − (192/π⁵)(b/a) Σ_{n=1,3,5..} tanh(nπa/(2b))/n⁵]``
    with ``a ≥ b`` the side lengths.  ``n_terms`` odd terms are summed (the
    truncation error is below 1e-12 relative for the default).

    Args:
        side_a_m: One side length in m.
        side_b_m: Other side length in m.
        n_terms: Number of odd terms of the series.
    """
    sa = positive(side_a_m, "rectangle side_a_m", "m")
    sb = positive(side_b_m, "rectangle side_b_m", "m")
    terms = integer(n_terms, "n_terms", minimum=1, maximum=100_000)
    a, b = max(sa, sb), min(sa, sb)
    n = 2 * np.arange(terms) + 1.0
    s = float(np.sum(np.tanh(n * math.pi * a / (2.0 * b)) / n**5))
    return a * b**3 / 3.0 * (1.0 - 192.0 / math.pi**5 * (b / a) * s)


def rectangle(
    width_y_m: float, height_z_m: float, *, shear_factor: float = DEFAULT_SHEAR_FACTOR, name: str = ""
) -> Section:
    """Solid rectangular section.

    Args:
        width_y_m: Extent along local y in m.
        height_z_m: Extent along local z in m.
        shear_factor: k (dimensionless), default 6/5: both shear areas A/k.
        name: Label.

    Returns:
        Section with ``Iy = b h³/12``, ``Iz = h b³/12`` (b = width_y,
        h = height_z), exact series J, ``Ip = Iy + Iz``.

    Raises:
        FEMInputError: If a dimension is not finite and > 0.
    """
    b = positive(width_y_m, "rectangle width_y_m", "m")
    h = positive(height_z_m, "rectangle height_z_m", "m")
    k = positive(shear_factor, "rectangle shear_factor", "(dimensionless)")
    label = text(name, "rectangle name") or f"rectangle {b:g} x {h:g} m"
    return _built(
        label,
        lambda: Section(
            area_m2=b * h,
            iy_m4=b * h**3 / 12.0,
            iz_m4=h * b**3 / 12.0,
            j_m4=rectangle_torsion_constant(b, h),
            shear_area_y_m2=b * h / k,
            shear_area_z_m2=b * h / k,
            name=label,
        ),
    )


def hollow_rectangle(
    width_y_m: float,
    height_z_m: float,
    wall_m: float,
    *,
    shear_factor: float = DEFAULT_SHEAR_FACTOR,
    name: str = "",
) -> Section:
    """Hollow rectangular (box) section with uniform wall thickness.

    Args:
        width_y_m: Outer extent along local y in m.
        height_z_m: Outer extent along local z in m.
        wall_m: Wall thickness t in m, ``0 < t < min(width, height)/2``.
        shear_factor: k (dimensionless), default 6/5: both shear areas A/k.
        name: Label.

    Returns:
        Section with exact A, Iy, Iz, Ip and Bredt thin-walled J
        ``2 t (b−t)² (h−t)² / (b + h − 2t)`` (approximation, see module doc).

    Raises:
        FEMInputError: If a dimension is invalid or the wall is not thinner
            than half the smaller outer dimension.
    """
    b = positive(width_y_m, "hollow_rectangle width_y_m", "m")
    h = positive(height_z_m, "hollow_rectangle height_z_m", "m")
    t = positive(wall_m, "hollow_rectangle wall_m", "m")
    if t >= 0.5 * min(b, h):
        raise FEMInputError(
            f"hollow_rectangle wall_m = {wall_m!r} m must be smaller than half the smaller outer "
            f"dimension ({0.5 * min(b, h):g} m). Use rectangle() for a solid section."
        )
    bi, hi = b - 2.0 * t, h - 2.0 * t
    k = positive(shear_factor, "hollow_rectangle shear_factor", "(dimensionless)")
    label = text(name, "hollow_rectangle name") or f"box {b:g} x {h:g} x {t:g} m"
    return _built(
        label,
        lambda: Section(
            area_m2=b * h - bi * hi,
            iy_m4=(b * h**3 - bi * hi**3) / 12.0,
            iz_m4=(h * b**3 - hi * bi**3) / 12.0,
            j_m4=2.0 * t * (b - t) ** 2 * (h - t) ** 2 / (b + h - 2.0 * t),
            shear_area_y_m2=(b * h - bi * hi) / k,
            shear_area_z_m2=(b * h - bi * hi) / k,
            name=label,
        ),
    )


def circle(diameter_m: float, *, shear_factor: float = DEFAULT_SHEAR_FACTOR, name: str = "") -> Section:
    """Solid circular section of diameter ``diameter_m`` (m); J = Ip exact.

    Raises:
        FEMInputError: If the diameter is not finite and > 0.
    """
    d = positive(diameter_m, "circle diameter_m", "m")
    k = positive(shear_factor, "circle shear_factor", "(dimensionless)")
    label = text(name, "circle name") or f"circle d={d:g} m"

    def make() -> Section:
        i = math.pi * d**4 / 64.0
        return Section(
            area_m2=math.pi * d**2 / 4.0,
            iy_m4=i,
            iz_m4=i,
            j_m4=2.0 * i,
            shear_area_y_m2=math.pi * d**2 / 4.0 / k,
            shear_area_z_m2=math.pi * d**2 / 4.0 / k,
            name=label,
        )

    return _built(label, make)


def tube(
    outer_diameter_m: float, wall_m: float, *, shear_factor: float = DEFAULT_SHEAR_FACTOR, name: str = ""
) -> Section:
    """Circular tube; J = Ip = π (D⁴ − d⁴)/32 exact.

    Args:
        outer_diameter_m: Outer diameter D in m.
        wall_m: Wall thickness in m, ``0 < wall < D/2``.
        shear_factor: k (dimensionless), default 6/5: both shear areas A/k.
        name: Label.

    Raises:
        FEMInputError: If a dimension is invalid or ``wall >= D/2``.
    """
    D = positive(outer_diameter_m, "tube outer_diameter_m", "m")
    t = positive(wall_m, "tube wall_m", "m")
    if t >= 0.5 * D:
        raise FEMInputError(
            f"tube wall_m = {wall_m!r} m must be smaller than half the outer diameter "
            f"({0.5 * D:g} m). Use circle() for a solid section."
        )
    d = D - 2.0 * t
    k = positive(shear_factor, "tube shear_factor", "(dimensionless)")
    label = text(name, "tube name") or f"tube D={D:g} t={t:g} m"

    def make() -> Section:
        i = math.pi * (D**4 - d**4) / 64.0
        return Section(
            area_m2=math.pi * (D**2 - d**2) / 4.0,
            iy_m4=i,
            iz_m4=i,
            j_m4=2.0 * i,
            shear_area_y_m2=math.pi * (D**2 - d**2) / 4.0 / k,
            shear_area_z_m2=math.pi * (D**2 - d**2) / 4.0 / k,
            name=label,
        )

    return _built(label, make)
