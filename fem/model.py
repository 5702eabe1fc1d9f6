"""Frame model builder: nodes, beam elements, nodal masses, supports, hinges.

:class:`Frame` collects the model (all SI units, world axes) and
:meth:`Frame.assemble` turns it into an :class:`~fem.system.AssembledSystem`
(see :mod:`fem.assembly` for the constraint handling and :mod:`fem.system`
for the checks).  The entity classes live in :mod:`fem.entities` and are
re-exported here.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from ._validate import (
    MAX_MAGNITUDE,
    boolean,
    choice,
    finite_array,
    integer,
    non_negative,
    text,
    unit_vector,
)
from .elements import FORMULATIONS, TORSIONAL_INERTIA_OPTIONS, BeamProperties
from .entities import DOF_NAMES, Element, Hinge, Member, NodalMass, Node, dof_code
from .entities import readonly as _readonly
from .errors import FEMInputError
from .geometry import FrameGeometry, check_geometry
from .material import Material
from .orientation import paper_rotation, reference_vector_rotation
from .sections import Section
from .system import AssembledSystem

__all__ = [
    "DOF_NAMES",
    "MAX_ELEMENTS_PER_MEMBER",
    "MAX_MATRIX_ENTRY",
    "AssembledSystem",
    "Element",
    "Frame",
    "Hinge",
    "Member",
    "NodalMass",
    "Node",
    "dof_code",
]

#: Most elements :meth:`Frame.add_member` makes of one member: the paper's linear
#: element needs ~4 per half-wave for 1 % on a bending frequency, the Timoshenko
#: element one, so 10 000 already resolve thousands of half-waves; a larger count is
#: a typo that would build a huge model.
MAX_ELEMENTS_PER_MEMBER = 10_000

#: Largest magnitude accepted for an entry of an element or nodal-mass matrix (SI).
#: LAPACK and ARPACK form products of two entries (norms, Rayleigh quotients); keeping
#: entries below 1e150 keeps those products below 1e300, inside float64's 1.8e308.
MAX_MATRIX_ENTRY = 1e150


def _check_matrices(matrices: tuple[FloatArray, ...], what: str) -> None:
    """Raise FEMInputError if an entry of ``matrices`` is inf/NaN or above MAX_MATRIX_ENTRY."""
    worst = max(float(np.max(np.abs(m))) for m in matrices)
    if not worst <= MAX_MATRIX_ENTRY:
        raise FEMInputError(
            f"{what}: its matrices have an entry of magnitude {worst:g} (allowed: finite, at most "
            f"{MAX_MATRIX_ENTRY:g}); the inputs combine to values float64 cannot hold. Check them for "
            "extreme or inconsistent values (e.g. a shear area or length far smaller than the others)."
        )


def _element_options(
    label: str,
    formulation: str,
    torsional_inertia: str,
    rotary_inertia: bool,
    ref_axis: str,
    ref_vector: npt.ArrayLike | None,
    roll_rad: float | None,
    local_axes: npt.ArrayLike | None,
) -> tuple[str, str, bool, str]:
    """Checked formulation, torsional inertia, rotary-inertia flag and ref axis of element ``label``."""
    formulation = choice(formulation, f"{label}: formulation", FORMULATIONS)
    torsional_inertia = choice(torsional_inertia, f"{label}: torsional_inertia", TORSIONAL_INERTIA_OPTIONS)
    rotary = boolean(rotary_inertia, f"{label}: rotary_inertia")
    ref_axis = choice(ref_axis, f"{label}: ref_axis", ("z", "y"))
    given = [x is not None for x in (ref_vector, roll_rad, local_axes)]
    if sum(given) > 1:
        raise FEMInputError(f"{label}: give at most one of ref_vector, roll_rad, local_axes.")
    if ref_axis != "z" and ref_vector is None:
        raise FEMInputError(f"{label}: ref_axis={ref_axis!r} applies to a ref_vector; give ref_vector too.")
    return formulation, torsional_inertia, rotary, ref_axis


def _element_rotation(
    axis: FloatArray,
    ref_vector: npt.ArrayLike | None,
    ref_axis: str,
    roll_rad: float | None,
    local_axes: npt.ArrayLike | None,
) -> FloatArray:
    """Local-to-world rotation (3×3 rows local x, y, z) of an element along the unit ``axis``."""
    if ref_vector is not None:
        return reference_vector_rotation(axis, ref_vector, ref_axis)
    if local_axes is not None:
        t = finite_array(local_axes, "local_axes", "dimensionless", (3, 3))
        err = float(np.abs(t @ t.T - np.eye(3)).max())
        if err > 1e-9 or np.linalg.det(t) < 0 or float(np.abs(t[0] - axis).max()) > 1e-9:
            raise FEMInputError(
                f"local_axes must be a right-handed orthonormal 3x3 matrix whose first row is the "
                f"member axis {axis.tolist()}; got {t.tolist()}."
            )
        return t
    return paper_rotation(axis, 0.0 if roll_rad is None else roll_rad)


def _check_element_matrices(element: Element, label: str) -> None:
    """Raise FEMInputError if the element's local matrices (SI) cannot be formed or overflow."""
    try:
        matrices = element.local_matrices()
    except FEMInputError as exc:
        raise FEMInputError(f"{label}: {exc}") from None
    _check_matrices(matrices, f"{label} (length {element.length_m:g} m, {element.properties})")


class Frame:
    """Mutable builder of a 3-D frame model (all quantities SI, world axes).

    Typical use::

        f = Frame()
        a = f.add_node(0, 0, 0); b = f.add_node(1, 0, 0)
        f.add_element(a, b, ALUMINIUM_6061_T6, rectangle(0.02, 0.04))
        f.fix(a)
        system = f.assemble()
    """

    def __init__(self) -> None:
        self._nodes: list[Node] = []
        self._elements: list[Element] = []
        self._masses: list[NodalMass] = []
        self._hinges: list[Hinge] = []
        self._supports: dict[int, set[int]] = {}

    # ------------------------------------------------------------------ access
    @property
    def nodes(self) -> tuple[Node, ...]:
        """Nodes in index order."""
        return tuple(self._nodes)

    @property
    def elements(self) -> tuple[Element, ...]:
        """Elements in index order."""
        return tuple(self._elements)

    @property
    def masses(self) -> tuple[NodalMass, ...]:
        """Concentrated masses."""
        return tuple(self._masses)

    @property
    def hinges(self) -> tuple[Hinge, ...]:
        """Hinges."""
        return tuple(self._hinges)

    @property
    def supports(self) -> dict[int, tuple[str, ...]]:
        """Fixed DOFs per node, ``{node: ("ux", ...)}``."""
        return {n: tuple(DOF_NAMES[d] for d in sorted(s)) for n, s in sorted(self._supports.items())}

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self._nodes)

    def _node(self, node: int, what: str) -> Node:
        if (
            not isinstance(node, (int, np.integer))
            or isinstance(node, (bool, np.bool_))
            or not 0 <= node < len(self._nodes)
        ):
            raise FEMInputError(
                f"{what}: node {node!r} does not exist; valid node indices are 0..{len(self._nodes) - 1}."
            )
        return self._nodes[int(node)]

    @property
    def characteristic_length_m(self) -> float:
        """Diagonal of the nodes' bounding box in m (>= 1e-9; 1 for an empty frame)."""
        return self._char_length()

    def _char_length(self) -> float:
        if not self._nodes:
            return 1.0
        xyz = np.array([n.xyz_m for n in self._nodes])
        return max(float(np.linalg.norm(xyz.max(0) - xyz.min(0))), 1e-9)

    # ---------------------------------------------------------------- building
    def add_node(self, x_m: float, y_m: float, z_m: float, *, name: str = "") -> int:
        """Add a node at (x, y, z) in m (world); returns its index.

        Raises:
            FEMInputError: If a coordinate is not a finite number (magnitude at most
                1e100 m) or the name is not a string.
        """
        xyz = finite_array([x_m, y_m, z_m], "node coordinates", "m")
        label = text(name, "node name")
        self._nodes.append(Node(len(self._nodes), _readonly(xyz), label))
        return len(self._nodes) - 1

    def add_element(
        self,
        node_i: int,
        node_j: int,
        material: Material,
        section: Section,
        *,
        formulation: str = "timoshenko",
        ref_vector: npt.ArrayLike | None = None,
        ref_axis: str = "z",
        roll_rad: float | None = None,
        local_axes: npt.ArrayLike | None = None,
        rotary_inertia: bool = True,
        torsional_inertia: str = "polar",
        name: str = "",
    ) -> int:
        """Add a beam element; returns its index.

        Orientation (at most one of): ``ref_vector`` (world vector giving the
        local ``ref_axis`` direction after projection ⟂ axis; recommended),
        ``roll_rad`` (paper t = t2·t1 roll angle α, rad), ``local_axes``
        (explicit 3×3 rows local x, y, z in world axes; used by the JSON
        import for an exact rebuild).  None given: paper frame with α = 0,
        i.e. local z = projection of world Z, or local y = world Y for a
        member parallel to Z — equal to ``ref_vector=(0, 0, 1)`` except at
        the vertical, where it inherits the paper's discontinuity (see
        :mod:`fem.orientation`); give ``ref_vector`` for members that can
        pass through the vertical.

        Args:
            node_i: First node index.
            node_j: Second node index.
            material: Material (E, G in Pa, ρ in kg/m³).
            section: Section (A in m², I, J in m⁴).
            formulation: ``"timoshenko"`` | ``"euler-bernoulli"`` | ``"paper"``.
            ref_vector: Reference vector (world), optional.
            ref_axis: ``"z"`` or ``"y"`` (only with ``ref_vector``).
            roll_rad: Roll angle α (rad), optional.
            local_axes: Explicit rotation, optional.
            rotary_inertia: Include bending rotary inertia (default True).
            torsional_inertia: ``"polar"`` (ρIp, default) or ``"torsion_constant"`` (ρJ).
            name: Label.

        Raises:
            FEMInputError: On unknown nodes, coincident/zero-length members
                (naming the element and nodes), conflicting orientation
                inputs, bad options, or material/section values whose element
                matrices would overflow float64 (inf/NaN entries).
        """
        idx = len(self._elements)
        label = f"element {idx}" + (f" ({name!r})" if isinstance(name, str) and name else "")
        name = text(name, f"{label} name")
        ni, nj, L, axis = self._element_ends(node_i, node_j, label)
        formulation, torsional_inertia, rotary, ref_axis = _element_options(
            label, formulation, torsional_inertia, rotary_inertia, ref_axis, ref_vector, roll_rad, local_axes
        )
        try:
            t = _element_rotation(axis, ref_vector, ref_axis, roll_rad, local_axes)
            props = BeamProperties.from_material_section(material, section)
        except FEMInputError as exc:
            raise FEMInputError(f"{label}: {exc}") from None
        element = Element(
            index=idx,
            node_i=ni.index,
            node_j=nj.index,
            properties=props,
            formulation=formulation,
            rotation=_readonly(t),
            length_m=L,
            rotary_inertia=rotary,
            torsional_inertia=torsional_inertia,
            name=name,
        )
        _check_element_matrices(element, label)
        self._elements.append(element)
        return idx

    def _element_ends(self, node_i: int, node_j: int, label: str) -> tuple[Node, Node, float, FloatArray]:
        """End nodes, length (m) and unit axis of a new element, after the same-node and zero-length checks."""
        ni = self._node(node_i, label)
        nj = self._node(node_j, label)
        if ni.index == nj.index:
            raise FEMInputError(
                f"{label} connects {ni.label()} to itself; an element needs two different nodes."
            )
        d = nj.xyz_m - ni.xyz_m
        L = float(np.linalg.norm(d))
        if L <= 1e-9 * self._char_length():
            raise FEMInputError(
                f"{label} has zero length ({L:g} m): {ni.label()} at {ni.xyz_m.tolist()} m and "
                f"{nj.label()} at {nj.xyz_m.tolist()} m coincide. Use a hinge (add_hinge) to connect "
                "coincident nodes, or move a node."
            )
        axis = d / L
        return ni, nj, L, axis

    def add_member(
        self,
        node_i: int,
        node_j: int,
        n_elements: int,
        material: Material,
        section: Section,
        *,
        formulation: str = "timoshenko",
        ref_vector: npt.ArrayLike | None = None,
        ref_axis: str = "z",
        roll_rad: float | None = None,
        local_axes: npt.ArrayLike | None = None,
        rotary_inertia: bool = True,
        torsional_inertia: str = "polar",
        name: str = "",
    ) -> Member:
        """Add a straight member subdivided into ``n_elements`` equal elements.

        Intermediate nodes are created on the straight line between the end
        nodes; the keyword options are those of :meth:`add_element` (same
        orientation and name for every sub-element).

        Raises:
            FEMInputError: If ``n_elements`` is not an integer in
                1..:data:`MAX_ELEMENTS_PER_MEMBER` or an element is invalid.
        """
        n = integer(n_elements, "n_elements", minimum=1, maximum=MAX_ELEMENTS_PER_MEMBER)
        a = self._node(node_i, "add_member").xyz_m
        b = self._node(node_j, "add_member").xyz_m
        nodes = [int(node_i)]
        for k in range(1, n):
            p = a + (b - a) * (k / n)
            nodes.append(self.add_node(*p))
        nodes.append(int(node_j))
        elems = [
            self.add_element(
                nodes[k], nodes[k + 1], material, section, formulation=formulation, ref_vector=ref_vector,
                ref_axis=ref_axis, roll_rad=roll_rad, local_axes=local_axes, rotary_inertia=rotary_inertia,
                torsional_inertia=torsional_inertia, name=name,
            )
            for k in range(n)
        ]
        return Member(tuple(nodes), tuple(elems))

    def add_mass(
        self,
        node: int,
        mass_kg: float,
        *,
        inertia_kgm2: npt.ArrayLike | None = None,
        offset_m: npt.ArrayLike | None = None,
        name: str = "",
    ) -> int:
        """Attach a rigid body (e.g. a motor) to a node.

        Args:
            node: Node index.
            mass_kg: Mass in kg (>= 0).
            inertia_kgm2: Rotary inertia about the body's centre of mass, kg·m², world
                axes: ``None`` (point mass), 3 diagonal values (Ixx, Iyy, Izz) or a
                symmetric positive semi-definite 3×3 tensor.
            offset_m: Centre of mass relative to the node, m, world axes (default: at
                the node). An offset body couples the node's translations and rotations
                (:meth:`NodalMass.block`).
            name: Label.

        Returns:
            Index of the mass entry.

        Raises:
            FEMInputError: On negative/NaN mass, an invalid inertia tensor or offset.
        """
        self._node(node, "add_mass")
        label = text(name, "nodal mass name")
        m = non_negative(mass_kg, "nodal mass_kg", "kg", "Masses must be >= 0.")
        if inertia_kgm2 is None:
            J = np.zeros((3, 3))
        else:
            arr = finite_array(inertia_kgm2, "nodal inertia_kgm2", "kg·m²")
            if arr.shape == (3,):
                J = np.diag(arr)
            elif arr.shape == (3, 3):
                J = arr
            else:
                raise FEMInputError(
                    f"nodal inertia_kgm2 must be 3 diagonal values or a 3x3 tensor (kg·m²), got shape {arr.shape}."
                )
            if float(np.abs(J - J.T).max()) > 1e-12 * max(float(np.abs(J).max()), 1e-300):
                raise FEMInputError(f"nodal inertia_kgm2 must be symmetric, got {J.tolist()} kg·m².")
            w = np.linalg.eigvalsh(0.5 * (J + J.T))
            if w.min() < -1e-12 * max(float(np.abs(w).max()), 1e-300):
                raise FEMInputError(
                    f"nodal inertia_kgm2 must be positive semi-definite; eigenvalues {w.tolist()} kg·m² "
                    f"for {J.tolist()}."
                )
            J = 0.5 * (J + J.T)
        d = np.zeros(3) if offset_m is None else finite_array(offset_m, "nodal mass offset_m", "m", (3,))
        body = NodalMass(int(node), m, _readonly(J), label, _readonly(d))
        _check_matrices((body.block(),), f"nodal mass at node {int(node)} (mass {m:g} kg, offset {d.tolist()} m)")
        self._masses.append(body)
        return len(self._masses) - 1

    def fix(self, node: int, dofs: Iterable[str | int] | str = DOF_NAMES) -> None:
        """Fix (u = 0) the given DOFs of a node (default: all six, a clamp).

        Args:
            node: Node index.
            dofs: DOF names/indices, e.g. ``("ux", "uy", "uz")``, or ``"all"``.

        Raises:
            FEMInputError: On an unknown node or DOF, or an empty DOF list.
        """
        self._node(node, "fix")
        if isinstance(dofs, str):
            dofs = DOF_NAMES if dofs == "all" else (dofs,)
        try:
            items = list(dofs)
        except TypeError:
            raise FEMInputError(
                f"fix: dofs must be 'all' or a list of DOF names/indices {DOF_NAMES} / 0..5, got {dofs!r}."
            ) from None
        if not items:
            raise FEMInputError(f"fix: dofs is empty; name at least one of {DOF_NAMES} (or 'all').")
        codes = {dof_code(d) for d in items}
        self._supports.setdefault(int(node), set()).update(codes)

    def add_hinge(
        self,
        master: int,
        slave: int,
        axis: npt.ArrayLike,
        *,
        stiffness_nm_per_rad: float = 0.0,
        locked: bool = False,
        name: str = "",
    ) -> int:
        """Join two coincident nodes by a pin (revolute joint) about ``axis``.

        Args:
            master: Master node index.
            slave: Slave node index (its DOFs are eliminated).
            axis: Pin axis (world), normalised internally.
            stiffness_nm_per_rad: Torsional spring about the axis, N·m/rad (>= 0).
            locked: Rigid joint (φ eliminated) if True.
            name: Label.

        Returns:
            Hinge index.

        Raises:
            FEMInputError: If the nodes are the same or not coincident, the
                slave is already a slave, or the spring is negative/NaN.
        """
        label = f"hinge {len(self._hinges)}" + (f" ({name!r})" if isinstance(name, str) and name else "")
        name = text(name, f"{label} name")
        m = self._node(master, label)
        s = self._node(slave, label)
        if m.index == s.index:
            raise FEMInputError(f"{label}: master and slave are the same node {m.index}.")
        gap = float(np.linalg.norm(m.xyz_m - s.xyz_m))
        if gap > 1e-9 * self._char_length() + 1e-12:
            raise FEMInputError(
                f"{label}: {m.label()} at {m.xyz_m.tolist()} m and {s.label()} at {s.xyz_m.tolist()} m "
                f"are {gap:g} m apart; hinge nodes must coincide."
            )
        for h in self._hinges:
            if h.slave == s.index:
                raise FEMInputError(
                    f"{label}: {s.label()} is already the slave of {h.label()}; use it as master instead."
                )
        k = non_negative(stiffness_nm_per_rad, f"{label} stiffness_nm_per_rad", "N·m/rad")
        a = unit_vector(axis, f"{label} axis")
        rigid = boolean(locked, f"{label} locked")
        self._hinges.append(Hinge(len(self._hinges), m.index, s.index, _readonly(a), k, rigid, name))
        return len(self._hinges) - 1

    def transformed(self, rotation: npt.ArrayLike, translation_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> Frame:
        """Copy of the frame moved rigidly: ``x' = R x + t``.

        Element section axes, hinge axes and nodal inertia tensors are rotated
        with the frame (``t' = t Rᵀ``, ``a' = R a``, ``J' = R J Rᵀ``).

        Args:
            rotation: 3×3 proper rotation matrix R.
            translation_m: Translation t in m.

        Raises:
            FEMInputError: If R is not a proper rotation, or the frame has
                partial supports (world-axis DOFs) and R is not the identity.
        """
        R = finite_array(rotation, "rotation", "dimensionless", (3, 3))
        if float(np.abs(R @ R.T - np.eye(3)).max()) > 1e-12 or np.linalg.det(R) < 0:
            raise FEMInputError(f"rotation must be a proper orthonormal 3x3 matrix, got {R.tolist()}.")
        tr = finite_array(translation_m, "translation_m", "m", (3,))
        if float(np.abs(R - np.eye(3)).max()) > 0.0:
            for support_node, fixed in self._supports.items():
                if len(fixed) != 6:
                    raise FEMInputError(
                        f"node {support_node} has partial supports {sorted(DOF_NAMES[d] for d in fixed)} defined "
                        "in world axes; they are not invariant under rotation."
                    )
        f = Frame()
        for n in self._nodes:
            moved = R @ n.xyz_m + tr
            if not np.all(np.abs(moved) <= MAX_MAGNITUDE):
                raise FEMInputError(
                    f"translation_m {tr.tolist()} moves {n.label()} to {moved.tolist()} m, beyond "
                    f"{MAX_MAGNITUDE:g} m."
                )
            f._nodes.append(Node(n.index, _readonly(moved), n.name))
        for e in self._elements:
            f._elements.append(
                Element(
                    e.index, e.node_i, e.node_j, e.properties, e.formulation, _readonly(e.rotation @ R.T),
                    e.length_m, e.rotary_inertia, e.torsional_inertia, e.name,
                )
            )
        for m in self._masses:
            f._masses.append(
                NodalMass(m.node, m.mass_kg, _readonly(R @ m.inertia_kgm2 @ R.T), m.name, _readonly(R @ m.offset_m))
            )
        for h in self._hinges:
            f._hinges.append(
                Hinge(h.index, h.master, h.slave, _readonly(R @ h.axis), h.stiffness_nm_per_rad, h.locked, h.name)
            )
        f._supports = {n: set(s) for n, s in self._supports.items()}
        return f

    def geometry(self) -> FrameGeometry:
        """The frame's current :class:`~fem.geometry.FrameGeometry` (copies, SI units)."""
        return FrameGeometry(
            node_xyz_m=np.array([n.xyz_m for n in self._nodes]).reshape(-1, 3),
            element_rotations=np.array([e.rotation for e in self._elements]).reshape(-1, 3, 3),
            hinge_axes=np.array([h.axis for h in self._hinges]).reshape(-1, 3),
            mass_inertias_kgm2=np.array([m.inertia_kgm2 for m in self._masses]).reshape(-1, 3, 3),
            mass_offsets_m=np.array([m.offset_m for m in self._masses]).reshape(-1, 3),
        )

    def with_geometry(self, geometry: FrameGeometry) -> Frame:
        """Copy of the frame with another geometry: the same nodes, elements (sections,
        formulations), masses, hinges (springs, locks) and supports, placed and turned as
        ``geometry`` says (element lengths follow the nodes).

        Raises:
            FEMInputError: If ``geometry`` does not fit the frame (see
                :func:`fem.geometry.check_geometry`).
        """
        g, lengths = check_geometry(self, geometry)
        f = Frame()
        f._nodes = [Node(n.index, _readonly(g.node_xyz_m[n.index]), n.name) for n in self._nodes]
        f._elements = [
            Element(e.index, e.node_i, e.node_j, e.properties, e.formulation, _readonly(g.element_rotations[e.index]),
                    float(lengths[e.index]), e.rotary_inertia, e.torsional_inertia, e.name)
            for e in self._elements
        ]
        f._masses = [NodalMass(m.node, m.mass_kg, _readonly(g.mass_inertias_kgm2[k]), m.name, _readonly(g.mass_offsets_m[k]))
                     for k, m in enumerate(self._masses)]
        f._hinges = [Hinge(h.index, h.master, h.slave, _readonly(g.hinge_axes[h.index]), h.stiffness_nm_per_rad, h.locked, h.name)
                     for h in self._hinges]
        f._supports = {n: set(s) for n, s in self._supports.items()}
        return f

    # ---------------------------------------------------------------- assembly

    def assemble(
        self, *, check: bool = True, allow_free_modes: bool = False, mechanism_rtol: float = 1e-10
    ) -> AssembledSystem:
        """Assemble sparse K and M, apply supports and hinges, run checks.

        See :func:`fem.assembly.assemble_frame` for the arguments.
        """
        from .assembly import assemble_frame

        return assemble_frame(
            self, check=check, allow_free_modes=allow_free_modes, mechanism_rtol=mechanism_rtol
        )
