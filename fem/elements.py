"""Two-node 3-D beam elements (12 DOF) in local and global coordinates.

Local DOF order (local x along the member, y/z principal section axes)::

    0 u1  1 v1  2 w1  3 θx1  4 θy1  5 θz1  6 u2  7 v2  8 w2  9 θx2  10 θy2  11 θz2

Units: translations m, rotations rad, forces N, moments N·m; stiffness
entries N/m, N, N·m/rad; mass entries kg, kg·m, kg·m².  Bending in the x–y
plane (v, θz) uses Iz, bending in the x–z plane (w, θy) uses Iy; θz = +v′
and θy = −w′ in the Euler–Bernoulli limit, hence the sign flips of the
coupling terms in the x–z blocks.

Formulations (``formulation=``):

``"timoshenko"`` (default)
    Shear-deformable "exact" two-node element (Przemieniecki): cubic
    interdependent interpolation, shear parameter Φ = 12 E I k /(G A l²)
    (shear area A/k).  Nodally exact for a prismatic Timoshenko beam: a
    cantilever tip load gives P l³/(3EI) + P l k/(GA) with one element.
    Consistent mass from the same shape functions (Friedman & Kosmatka 1993),
    translational + rotary inertia (ρ I) parts.
``"euler-bernoulli"``
    Φ = 0, no shear deformation, cubic Hermite consistent mass (+ rotary
    inertia of the bending rotations if ``rotary_inertia``).
``"paper"``
    Paper eq. (14): linear shape functions for u, v, w, θ with one-point
    (reduced) integration of the shear term.  With a2 = GA/(kl),
    a3 = GA/(2k), a6 = GAl/(4k) + EI/l, a8 = GAl/(4k) − EI/l the (v, θz)
    block is [[a2, a3, −a2, a3], [a3, a6, −a3, a8], [−a2, −a3, a2, −a3],
    [a3, a8, −a3, a6]] (the paper prints GA/(4kl) for a2 — a typo, since a
    rigid rotation would then produce force).  This element is exactly the
    Przemieniecki element with Φ replaced by Φ − 1, i.e. it is too stiff in
    bending: an n-element cantilever gives P L³/(3EI)(1 − 1/(4n²)) + P L k/(GA).
    Mass eq. (16), read as linear consistent mass: ρAl/6·[[2, 1], [1, 2]] for
    u, v, w, ρ·Ip·l/6·[[2, 1], [1, 2]] for θx (the paper writes J/A; we use
    the polar moment, see ``torsional_inertia``) and, where the paper prints
    zeros for the bending rotations, ρ·I·l/6·[[2, 1], [1, 2]] for θy (Iy) and
    θz (Iz) when ``rotary_inertia`` is True (default).  With
    ``rotary_inertia=False`` the bending-rotation mass is zero and the mass
    matrix is singular unless nodal rotary inertia is added.

Torsional rotary inertia (``torsional_inertia=``): ``"polar"`` (default)
uses ρ·Ip, the physically correct mass moment of inertia of the section;
``"torsion_constant"`` uses ρ·J, the convention of OpenSees
``ElasticTimoshenkoBeam3d`` (``rho/A*Jx``) and of many other codes — offered
only for apples-to-apples peer comparisons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._types import FloatArray, IntArray
from ._validate import MAX_MAGNITUDE, positive
from .errors import FEMInputError
from .material import Material
from .orientation import axis_and_length, block_rotation
from .sections import Section

__all__ = [
    "FORMULATIONS",
    "TORSIONAL_INERTIA_OPTIONS",
    "BeamProperties",
    "ElementMatrices",
    "element_matrices",
    "local_mass",
    "local_stiffness",
]

#: Accepted values of ``formulation``.
FORMULATIONS = ("timoshenko", "euler-bernoulli", "paper")
#: Accepted values of ``torsional_inertia``.
TORSIONAL_INERTIA_OPTIONS = ("polar", "torsion_constant")

_XY = np.array([1, 5, 7, 11])  # v1, θz1, v2, θz2
_XZ = np.array([2, 4, 8, 10])  # w1, θy1, w2, θy2
_S = np.diag([1.0, -1.0, 1.0, -1.0])  # maps the x–y pattern to the x–z plane


@dataclass(frozen=True)
class BeamProperties:
    """Material + section data needed by an element (SI units).

    Attributes:
        E_pa: Young's modulus, Pa.
        G_pa: Shear modulus, Pa.
        rho_kgm3: Density, kg/m³.
        area_m2: Area, m².
        iy_m4: Iy, m⁴.
        iz_m4: Iz, m⁴.
        j_m4: Torsion constant, m⁴.
        ip_m4: Polar moment, m⁴.
        shear_area_y_m2: Shear area for shear along local y (bending in x–y), m².
        shear_area_z_m2: Shear area for shear along local z (bending in x–z), m².
    """

    E_pa: float
    G_pa: float
    rho_kgm3: float
    area_m2: float
    iy_m4: float
    iz_m4: float
    j_m4: float
    ip_m4: float
    shear_area_y_m2: float
    shear_area_z_m2: float

    def __post_init__(self) -> None:
        for attr, unit in (
            ("E_pa", "Pa"), ("G_pa", "Pa"), ("rho_kgm3", "kg/m³"), ("area_m2", "m²"), ("iy_m4", "m⁴"),
            ("iz_m4", "m⁴"), ("j_m4", "m⁴"), ("ip_m4", "m⁴"), ("shear_area_y_m2", "m²"), ("shear_area_z_m2", "m²"),
        ):
            object.__setattr__(self, attr, positive(getattr(self, attr), f"BeamProperties {attr}", unit))

    @classmethod
    def from_material_section(cls, material: Material, section: Section) -> BeamProperties:
        """Combine a :class:`Material` and a :class:`Section`."""
        if not isinstance(material, Material):
            raise FEMInputError(f"material must be a fem.Material, got {material!r}.")
        if not isinstance(section, Section):
            raise FEMInputError(f"section must be a fem.Section, got {section!r}.")
        assert section.ip_m4 is not None and section.shear_area_y_m2 is not None and section.shear_area_z_m2 is not None
        return cls(
            E_pa=material.E_pa,
            G_pa=material.G_pa,
            rho_kgm3=material.rho_kgm3,
            area_m2=section.area_m2,
            iy_m4=section.iy_m4,
            iz_m4=section.iz_m4,
            j_m4=section.j_m4,
            ip_m4=section.ip_m4,
            shear_area_y_m2=section.shear_area_y_m2,
            shear_area_z_m2=section.shear_area_z_m2,
        )

    def phi(self, length_m: float) -> tuple[float, float]:
        """Shear parameters Φ_y = 12 E Iz / (G A_sy l²), Φ_z = 12 E Iy / (G A_sz l²) (dimensionless).

        Φ_y belongs to bending in the x–y plane (deflection along y: Iz and the shear
        area along y), Φ_z to the x–z plane.

        Raises:
            FEMInputError: If Φ exceeds 1e100 (its square enters the consistent mass and would
                overflow): the shear area is negligible compared with 12 E I / (G l²).
        """
        c = 12.0 * self.E_pa / (self.G_pa * length_m * length_m)
        phi_y, phi_z = c * self.iz_m4 / self.shear_area_y_m2, c * self.iy_m4 / self.shear_area_z_m2
        if not (phi_y <= MAX_MAGNITUDE and phi_z <= MAX_MAGNITUDE):
            raise FEMInputError(
                f"shear parameters Phi_y = {phi_y:g}, Phi_z = {phi_z:g} = 12 E I / (G A_s l^2) of a {length_m:g} m "
                f"element exceed {MAX_MAGNITUDE:g}: the shear areas (A_sy = {self.shear_area_y_m2:g}, "
                f"A_sz = {self.shear_area_z_m2:g} m²) or G = {self.G_pa:g} Pa are far too small for E = "
                f"{self.E_pa:g} Pa and the bending moments; check them."
            )
        return phi_y, phi_z


def _check_options(props: BeamProperties, formulation: str, torsional_inertia: str = "polar") -> None:
    if not isinstance(props, BeamProperties):
        raise FEMInputError(f"props must be a fem.BeamProperties, got {props!r}.")
    if not isinstance(formulation, str) or formulation not in FORMULATIONS:
        raise FEMInputError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}.")
    if not isinstance(torsional_inertia, str) or torsional_inertia not in TORSIONAL_INERTIA_OPTIONS:
        raise FEMInputError(
            f"torsional_inertia must be one of {TORSIONAL_INERTIA_OPTIONS}, got {torsional_inertia!r}."
        )


def _put(M: FloatArray, idx: IntArray, block: FloatArray) -> None:
    M[np.ix_(idx, idx)] += block


def _bar(c: float) -> FloatArray:
    # typed local: numpy's stubs type ``float * ndarray`` as Any (mypy --strict, no-any-return)
    block: FloatArray = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return block


def _hermite_stiffness(EI: float, L: float, phi: float) -> FloatArray:
    c = EI / ((1.0 + phi) * L**3)
    block: FloatArray = c * np.array(
        [
            [12.0, 6.0 * L, -12.0, 6.0 * L],
            [6.0 * L, (4.0 + phi) * L**2, -6.0 * L, (2.0 - phi) * L**2],
            [-12.0, -6.0 * L, 12.0, -6.0 * L],
            [6.0 * L, (2.0 - phi) * L**2, -6.0 * L, (4.0 + phi) * L**2],
        ]
    )
    return block


def _paper_bending_stiffness(EI: float, GAk: float, L: float) -> FloatArray:
    a2 = GAk / L
    a3 = GAk / 2.0
    a6 = GAk * L / 4.0 + EI / L
    a8 = GAk * L / 4.0 - EI / L
    return np.array(
        [
            [a2, a3, -a2, a3],
            [a3, a6, -a3, a8],
            [-a2, -a3, a2, -a3],
            [a3, a8, -a3, a6],
        ]
    )


def local_stiffness(props: BeamProperties, length_m: float, formulation: str = "timoshenko") -> FloatArray:
    """Local 12×12 element stiffness matrix (N/m, N, N·m/rad entries).

    Args:
        props: Material/section properties.
        length_m: Element length in m (> 0).
        formulation: ``"timoshenko"``, ``"euler-bernoulli"`` or ``"paper"``.

    Raises:
        FEMInputError: On an unknown formulation or non-positive length.
    """
    _check_options(props, formulation)
    L = positive(length_m, "element length_m", "m")
    K = np.zeros((12, 12))
    E, G = props.E_pa, props.G_pa
    _put(K, np.array([0, 6]), _bar(E * props.area_m2 / L))
    _put(K, np.array([3, 9]), _bar(G * props.j_m4 / L))
    if formulation == "paper":
        kxy = _paper_bending_stiffness(E * props.iz_m4, G * props.shear_area_y_m2, L)
        kxz = _paper_bending_stiffness(E * props.iy_m4, G * props.shear_area_z_m2, L)
    else:
        phi_y, phi_z = props.phi(L) if formulation == "timoshenko" else (0.0, 0.0)
        kxy = _hermite_stiffness(E * props.iz_m4, L, phi_y)
        kxz = _hermite_stiffness(E * props.iy_m4, L, phi_z)
    _put(K, _XY, kxy)
    _put(K, _XZ, _S @ kxz @ _S)
    return K


def _translational_mass(mass_per_length: float, L: float, phi: float) -> FloatArray:
    """Timoshenko consistent translational-inertia block (v, θz order)."""
    c = mass_per_length * L / (1.0 + phi) ** 2
    p, p2 = phi, phi * phi
    m11 = 13.0 / 35.0 + 7.0 / 10.0 * p + p2 / 3.0
    m12 = (11.0 / 210.0 + 11.0 / 120.0 * p + p2 / 24.0) * L
    m13 = 9.0 / 70.0 + 3.0 / 10.0 * p + p2 / 6.0
    m14 = -(13.0 / 420.0 + 3.0 / 40.0 * p + p2 / 24.0) * L
    m22 = (1.0 / 105.0 + p / 60.0 + p2 / 120.0) * L**2
    m24 = -(1.0 / 140.0 + p / 60.0 + p2 / 120.0) * L**2
    block: FloatArray = c * np.array(
        [
            [m11, m12, m13, m14],
            [m12, m22, -m14, m24],
            [m13, -m14, m11, -m12],
            [m14, m24, -m12, m22],
        ]
    )
    return block


def _rotary_mass(rho_I: float, L: float, phi: float) -> FloatArray:
    """Timoshenko consistent rotary-inertia block (v, θz order), ρI in kg·m."""
    c = rho_I / ((1.0 + phi) ** 2 * L)
    p, p2 = phi, phi * phi
    r12 = (1.0 / 10.0 - p / 2.0) * L
    r22 = (2.0 / 15.0 + p / 6.0 + p2 / 3.0) * L**2
    r24 = (-1.0 / 30.0 - p / 6.0 + p2 / 6.0) * L**2
    block: FloatArray = c * np.array(
        [
            [6.0 / 5.0, r12, -6.0 / 5.0, r12],
            [r12, r22, -r12, r24],
            [-6.0 / 5.0, -r12, 6.0 / 5.0, -r12],
            [r12, r24, -r12, r22],
        ]
    )
    return block


def _linear_mass(c: float) -> FloatArray:
    block: FloatArray = c / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    return block


def local_mass(
    props: BeamProperties,
    length_m: float,
    formulation: str = "timoshenko",
    *,
    rotary_inertia: bool = True,
    torsional_inertia: str = "polar",
) -> FloatArray:
    """Local 12×12 element mass matrix (kg, kg·m, kg·m² entries).

    Args:
        props: Material/section properties.
        length_m: Element length in m (> 0).
        formulation: ``"timoshenko"``, ``"euler-bernoulli"`` or ``"paper"``.
        rotary_inertia: Include the rotary inertia ρI of the bending
            rotations (default True).
        torsional_inertia: ``"polar"`` (ρ·Ip, default) or
            ``"torsion_constant"`` (ρ·J, OpenSees convention).

    Raises:
        FEMInputError: On an unknown option or non-positive length.
    """
    _check_options(props, formulation, torsional_inertia)
    if not isinstance(rotary_inertia, (bool, np.bool_)):
        raise FEMInputError(f"rotary_inertia must be True or False, got {rotary_inertia!r}.")
    L = positive(length_m, "element length_m", "m")
    rho = props.rho_kgm3
    mA = rho * props.area_m2
    ix = props.ip_m4 if torsional_inertia == "polar" else props.j_m4
    M = np.zeros((12, 12))
    _put(M, np.array([0, 6]), _linear_mass(mA * L))
    _put(M, np.array([3, 9]), _linear_mass(rho * ix * L))
    if formulation == "paper":
        for idx in (np.array([1, 7]), np.array([2, 8])):
            _put(M, idx, _linear_mass(mA * L))
        if rotary_inertia:
            _put(M, np.array([5, 11]), _linear_mass(rho * props.iz_m4 * L))
            _put(M, np.array([4, 10]), _linear_mass(rho * props.iy_m4 * L))
        return M
    phi_y, phi_z = props.phi(L) if formulation == "timoshenko" else (0.0, 0.0)
    mxy = _translational_mass(mA, L, phi_y)
    mxz = _translational_mass(mA, L, phi_z)
    if rotary_inertia:
        mxy = mxy + _rotary_mass(rho * props.iz_m4, L, phi_y)
        mxz = mxz + _rotary_mass(rho * props.iy_m4, L, phi_z)
    _put(M, _XY, mxy)
    _put(M, _XZ, _S @ mxz @ _S)
    return M


@dataclass(frozen=True, eq=False)
class ElementMatrices:
    """Element matrices in global coordinates.

    Attributes:
        stiffness: 12×12 global stiffness ``Rᵀ K_local R``.
        mass: 12×12 global mass ``Rᵀ M_local R``.
        rotation: 3×3 t (rows: local x, y, z in world axes).
        length_m: Element length in m.
    """

    stiffness: FloatArray
    mass: FloatArray
    rotation: FloatArray
    length_m: float


def element_matrices(
    xi_m: npt.ArrayLike,
    xj_m: npt.ArrayLike,
    material: Material,
    section: Section,
    formulation: str = "timoshenko",
    *,
    ref_vector: npt.ArrayLike | None = None,
    ref_axis: str = "z",
    roll_rad: float | None = None,
    rotary_inertia: bool = True,
    torsional_inertia: str = "polar",
) -> ElementMatrices:
    """Global 12×12 stiffness and mass of one member from node i to node j.

    Orientation: ``roll_rad`` → paper ``t = t2·t1``; ``ref_vector`` →
    reference-vector frame (see :mod:`fem.orientation`); neither → paper
    frame with α = 0 (local z along the projection of world Z, or local
    y = world Y for a vertical member).

    Args:
        xi_m: Coordinates of node i (m, world).
        xj_m: Coordinates of node j (m, world).
        material: Material.
        section: Section.
        formulation: See module docstring.
        ref_vector: Section reference vector (world), optional.
        ref_axis: Which local axis ``ref_vector`` defines (``"z"``/``"y"``).
        roll_rad: Paper roll angle α in rad, optional.
        rotary_inertia: See :func:`local_mass`.
        torsional_inertia: See :func:`local_mass`.

    Raises:
        FEMInputError: On zero length, both orientation inputs given, or bad
            options.
    """
    from .orientation import paper_rotation, reference_vector_rotation

    axis, L = axis_and_length(xi_m, xj_m)
    if ref_vector is not None and roll_rad is not None:
        raise FEMInputError("give either ref_vector or roll_rad, not both.")
    if ref_vector is not None:
        t = reference_vector_rotation(axis, ref_vector, ref_axis)
    else:
        t = paper_rotation(axis, 0.0 if roll_rad is None else roll_rad)
    props = BeamProperties.from_material_section(material, section)
    R = block_rotation(t)
    K = R.T @ local_stiffness(props, L, formulation) @ R
    M = R.T @ local_mass(props, L, formulation, rotary_inertia=rotary_inertia, torsional_inertia=torsional_inertia) @ R
    return ElementMatrices(stiffness=K, mass=M, rotation=t, length_m=L)
