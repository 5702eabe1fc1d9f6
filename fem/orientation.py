"""Member orientation: the 3×3 rotation t (rows = local x, y, z in world axes).

Two ways to orient a member's section are offered.

1. **Paper roll angle** (eqs. (21)–(26) of the paper): ``t = t2 · t1`` with
   (l, m, n) the direction cosines of the member axis and λ = √(l² + m²)::

       t1 = [[ l,      m,      n ],
             [-m/λ,    l/λ,    0 ],
             [-n l/λ, -m n/λ,  λ ]]
       t2 = [[1, 0, 0], [0, cos α, sin α], [0, -sin α, cos α]]

   α (rad) is the roll angle of the section about the member axis.  For a
   member parallel to the world z axis (λ < :data:`VERTICAL_TOLERANCE`) the
   paper uses::

       t = [[0, 0, 1], [-sin α, cos α, 0], [-cos α, -sin α, 0]]

   which is what :func:`paper_rotation` returns for a member pointing along
   +z.  For a member pointing along −z we use ``t = t2 · t1v`` with
   ``t1v = [[0, 0, n], [0, 1, 0], [-n, 0, 0]]`` (n = −1), which reduces to the
   printed matrix for n = +1 and keeps t right-handed for n = −1.

   **Discontinuity.**  The α = 0 frame of the general case has local z equal
   to the projection of world Z; as the member tilts towards the vertical from
   the azimuth φ (direction (λ cos φ, λ sin φ, n)), local y tends to
   (−sin φ, cos φ, 0), but the special case always uses local y = (0, 1, 0).
   So the special case is the limit only for φ = 0; a member whose axis passes
   through the vertical (e.g. a rotating robot link) has its section axes
   flipped/rotated by φ.  Use a reference vector to avoid this.

2. **Reference vector** (default in :class:`fem.model.Frame`): a vector given
   in world coordinates, the desired direction of local ``z`` (or local ``y``)
   projected orthogonally to the member axis.  This is continuous for every
   member direction not parallel to the reference vector.  It is the same
   convention as OpenSees ``geomTransf ... vecxz`` when ``ref_axis="z"``.

:func:`roll_to_reference_vector` and :func:`reference_vector_to_roll` convert
between the two so that both give identical matrices wherever α is defined.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from ._validate import finite, finite_array
from .errors import FEMInputError

__all__ = [
    "VERTICAL_TOLERANCE",
    "axis_and_length",
    "block_rotation",
    "is_vertical",
    "paper_rotation",
    "reference_vector_rotation",
    "reference_vector_to_roll",
    "roll_to_reference_vector",
]

#: A member is treated as parallel to world z when λ = √(l² + m²) is below this
#: value (dimensionless direction cosines).
VERTICAL_TOLERANCE = 1e-9


def axis_and_length(xi_m: npt.ArrayLike, xj_m: npt.ArrayLike) -> tuple[FloatArray, float]:
    """Unit axis vector (world) and length (m) of the member from ``xi`` to ``xj``.

    Raises:
        FEMInputError: If the member has (numerically) zero length.
    """
    xi = finite_array(xi_m, "node i coordinates", "m", (3,))
    xj = finite_array(xj_m, "node j coordinates", "m", (3,))
    d = xj - xi
    L = float(np.linalg.norm(d))
    scale = max(float(np.linalg.norm(xi)), float(np.linalg.norm(xj)), 1.0)
    if L <= 1e-12 * scale:
        raise FEMInputError(
            f"member has zero length ({L:g} m) between points {xi.tolist()} and "
            f"{xj.tolist()} m; move one of the nodes."
        )
    return d / L, L


def _unit_axis(axis: npt.ArrayLike) -> FloatArray:
    """The member axis as a float 3-vector, checked to have unit length (within 1e-9)."""
    x = finite_array(axis, "member axis", "unit vector, world axes", (3,))
    n = float(np.linalg.norm(x))
    if abs(n - 1.0) > 1e-9:
        raise FEMInputError(f"member axis must be a unit vector, got {x.tolist()} (length {n:.12g}); normalise it.")
    return x


def is_vertical(axis: npt.ArrayLike) -> bool:
    """True if the unit ``axis`` is parallel to world z (paper special case)."""
    x = _unit_axis(axis)
    return math.hypot(float(x[0]), float(x[1])) < VERTICAL_TOLERANCE


def paper_rotation(axis: npt.ArrayLike, roll_rad: float = 0.0) -> FloatArray:
    """Rotation ``t = t2·t1`` of the paper (rows: local x, y, z in world axes).

    Args:
        axis: Unit member axis (world).
        roll_rad: Roll angle α of the section about the member axis, rad.

    Returns:
        3×3 orthonormal, right-handed rotation matrix.
    """
    a = finite(roll_rad, "roll_rad", "rad")
    l, m, n = (float(c) for c in _unit_axis(axis))
    c, s = math.cos(a), math.sin(a)
    t2 = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    lam = math.hypot(l, m)
    if lam < VERTICAL_TOLERANCE:
        sg = 1.0 if n > 0 else -1.0
        t1 = np.array([[0.0, 0.0, sg], [0.0, 1.0, 0.0], [-sg, 0.0, 0.0]])
    else:
        t1 = np.array(
            [
                [l, m, n],
                [-m / lam, l / lam, 0.0],
                [-n * l / lam, -m * n / lam, lam],
            ]
        )
    t: FloatArray = t2 @ t1
    return t


def reference_vector_rotation(axis: npt.ArrayLike, ref_vector: npt.ArrayLike, ref_axis: str = "z") -> FloatArray:
    """Rotation from a section reference vector.

    Args:
        axis: Unit member axis (world).
        ref_vector: Vector (world) giving the direction of local ``ref_axis``
            after projection orthogonal to the member axis.
        ref_axis: ``"z"`` (default, like OpenSees vecxz) or ``"y"``.

    Returns:
        3×3 rotation (rows local x, y, z in world axes).

    Raises:
        FEMInputError: If ``ref_axis`` is invalid or ``ref_vector`` is
            (nearly) parallel to the member axis.
    """
    if not isinstance(ref_axis, str) or ref_axis not in ("y", "z"):
        raise FEMInputError(f"ref_axis must be 'y' or 'z', got {ref_axis!r}.")
    x = _unit_axis(axis)
    r = finite_array(ref_vector, "ref_vector", "world axes", (3,))
    rn = float(np.linalg.norm(r))
    if rn == 0.0:
        raise FEMInputError(f"ref_vector must be non-zero, got {list(r)}.")
    p = r - float(r @ x) * x
    pn = float(np.linalg.norm(p))
    if pn < 1e-9 * rn:
        raise FEMInputError(
            f"ref_vector {list(map(float, r))} is parallel to the member axis {list(map(float, x))}; "
            "choose a reference vector with a component orthogonal to the member."
        )
    p /= pn
    if ref_axis == "z":
        z = p
        y = np.cross(z, x)
    else:
        y = p
        z = np.cross(x, y)
    t: FloatArray = np.vstack([x, y, z])
    return t


def roll_to_reference_vector(axis: npt.ArrayLike, roll_rad: float, ref_axis: str = "z") -> FloatArray:
    """Local ``ref_axis`` direction (world, unit) of the paper frame with roll α.

    Feeding the result to :func:`reference_vector_rotation` reproduces
    :func:`paper_rotation` ``(axis, roll_rad)`` to round-off.
    """
    if not isinstance(ref_axis, str) or ref_axis not in ("y", "z"):
        raise FEMInputError(f"ref_axis must be 'y' or 'z', got {ref_axis!r}.")
    t = paper_rotation(axis, roll_rad)
    row: FloatArray = t[2 if ref_axis == "z" else 1].copy()
    return row


def reference_vector_to_roll(axis: npt.ArrayLike, ref_vector: npt.ArrayLike, ref_axis: str = "z") -> float:
    """Paper roll angle α (rad, in (−π, π]) equivalent to a reference vector.

    Uses the α = 0 paper frame (general or vertical special case) and returns
    the angle from its local z to the local z of the reference-vector frame,
    measured positive about the member axis.
    """
    t = reference_vector_rotation(axis, ref_vector, ref_axis)
    t0 = paper_rotation(axis, 0.0)
    z = t[2]
    # t2 maps (y0, z0) -> y = c y0 + s z0, z = -s y0 + c z0
    return math.atan2(-float(z @ t0[1]), float(z @ t0[2]))


def block_rotation(t: npt.ArrayLike) -> FloatArray:
    """12×12 ``R = blockdiag(t, t, t, t)``; ``K_global = Rᵀ K_local R``.

    Raises:
        FEMInputError: If ``t`` is not a finite 3×3 array.
    """
    t3 = finite_array(t, "rotation t", "dimensionless", (3, 3))
    R = np.zeros((12, 12))
    for k in range(4):
        R[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = t3
    return R
