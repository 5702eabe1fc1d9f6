"""Model entities of a frame: DOF naming, nodes, elements, masses, hinges.

Global DOF numbering: node ``i`` owns full DOFs ``6 i + d`` with
``d = 0..5`` ↔ ``("ux", "uy", "uz", "rx", "ry", "rz")`` (translations in m,
rotations in rad, world axes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from ._validate import integer
from .elements import BeamProperties, local_mass, local_stiffness
from .errors import FEMInputError
from .orientation import block_rotation

__all__ = ["DOF_NAMES", "Element", "Hinge", "Member", "NodalMass", "Node", "dof_code", "node_dof_pair", "node_dof_pairs"]

#: Names of the six DOFs of a node, in storage order.
DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")


def dof_code(dof: str | int) -> int:
    """Index 0..5 of a DOF given by name (``"ux"``..``"rz"``) or index.

    Raises:
        FEMInputError: If the DOF is unknown.
    """
    if isinstance(dof, (int, np.integer)) and not isinstance(dof, bool):
        if 0 <= int(dof) < 6:
            return int(dof)
    elif isinstance(dof, str) and dof.lower() in DOF_NAMES:
        return DOF_NAMES.index(dof.lower())
    raise FEMInputError(f"unknown DOF {dof!r}; use one of {DOF_NAMES} or 0..5.")


def node_dof_pair(value: object, name: str) -> tuple[int, str]:
    """``value`` as a ``(node, dof name)`` pair, e.g. ``(3, "uy")`` (the node's existence is
    checked by the system it is used with).

    Raises:
        FEMInputError: If ``value`` is not a pair of a node index (an integer >= 0, not a
            bool) and a DOF (:func:`dof_code`).
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2:
        raise FEMInputError(f"{name} must be a (node, dof) pair such as (3, 'uy'), got {value!r}.")
    return integer(value[0], f"{name} node"), DOF_NAMES[dof_code(value[1])]


def node_dof_pairs(value: object, name: str) -> tuple[tuple[int, str], ...]:
    """``value`` (a non-empty list of ``(node, dof)`` pairs) as ``(node, dof name)`` pairs.

    Raises:
        FEMInputError: If ``value`` is not a list or is empty, or an item is not a pair
            (:func:`node_dof_pair`; the item's index is named).
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise FEMInputError(f"{name} must be a list of (node, dof) pairs, got {value!r}.")
    if not value:
        raise FEMInputError(f"{name} is empty; request at least one (node, dof) pair.")
    return tuple(node_dof_pair(item, f"{name}[{k}]") for k, item in enumerate(value))


@dataclass(frozen=True, eq=False)
class Node:
    """A node: ``xyz_m`` coordinates (m, world) and an optional name."""

    index: int
    xyz_m: FloatArray
    name: str = ""

    def label(self) -> str:
        """Human-readable label ``node 3 ('tip')``."""
        return f"node {self.index}" + (f" ({self.name!r})" if self.name else "")


@dataclass(frozen=True, eq=False)
class Element:
    """A beam element between nodes ``node_i`` and ``node_j``.

    Attributes:
        index: Element index.
        node_i: First node index.
        node_j: Second node index.
        properties: Material and section data (SI units).
        formulation: ``"timoshenko"``, ``"euler-bernoulli"`` or ``"paper"``.
        rotation: 3×3 t (rows: local x, y, z in world axes).
        length_m: Length in m.
        rotary_inertia: Bending rotary inertia included in the mass.
        torsional_inertia: ``"polar"`` (ρ Ip) or ``"torsion_constant"`` (ρ J).
        name: Label.
    """

    index: int
    node_i: int
    node_j: int
    properties: BeamProperties
    formulation: str
    rotation: FloatArray
    length_m: float
    rotary_inertia: bool = True
    torsional_inertia: str = "polar"
    name: str = ""

    def label(self) -> str:
        """Human-readable label ``element 2 ('upper arm')``."""
        return f"element {self.index}" + (f" ({self.name!r})" if self.name else "")

    def local_matrices(self) -> tuple[FloatArray, FloatArray]:
        """Local 12×12 (K, M) of this element."""
        K = local_stiffness(self.properties, self.length_m, self.formulation)
        M = local_mass(
            self.properties,
            self.length_m,
            self.formulation,
            rotary_inertia=self.rotary_inertia,
            torsional_inertia=self.torsional_inertia,
        )
        return K, M

    def global_matrices(self) -> tuple[FloatArray, FloatArray]:
        """Global 12×12 (K, M) = Rᵀ (K, M)_local R."""
        K, M = self.local_matrices()
        R = block_rotation(self.rotation)
        return R.T @ K @ R, R.T @ M @ R


@dataclass(frozen=True, eq=False)
class NodalMass:
    """A rigid body carried by a node: mass (kg), rotary inertia about its centre of mass
    (kg·m², world axes) and the centre of mass's offset from the node (m, world axes).

    With a zero offset this is a concentrated mass; with an offset it is an eccentric
    rigid body whose 6×6 mass block (:meth:`block`) couples the node's translations and
    rotations, so that any rigid motion of the node gives the body's exact kinetic energy.
    """

    node: int
    mass_kg: float
    inertia_kgm2: FloatArray
    name: str = ""
    offset_m: FloatArray = field(default_factory=lambda: readonly(np.zeros(3)))

    def block(self) -> FloatArray:
        """6×6 mass matrix of the body at its node's DOFs (ux..rz), kg, kg·m, kg·m².

        With d the offset and [d]× its cross-product matrix, the centre of mass moves
        with ``v_c = v_n − [d]× ω``, so the block is
        ``[[m I, −m [d]×], [m [d]×, I_c − m [d]×²]]``.
        """
        d = np.asarray(self.offset_m, dtype=float)
        dx = np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])
        m = self.mass_kg
        blk = np.zeros((6, 6))
        blk[:3, :3] = m * np.eye(3)
        blk[:3, 3:] = -m * dx
        blk[3:, :3] = m * dx
        blk[3:, 3:] = np.asarray(self.inertia_kgm2) - m * dx @ dx
        return blk


@dataclass(frozen=True, eq=False)
class Hinge:
    """Pin joint between ``master`` and ``slave`` nodes at the same point.

    Attributes:
        index: Hinge index.
        master: Master node index.
        slave: Slave node index.
        axis: Pin axis, unit vector in world axes.
        stiffness_nm_per_rad: Torsional spring about the axis (N·m/rad), 0 = free.
        locked: If True the hinge is rigid (φ eliminated).
        name: Label.
    """

    index: int
    master: int
    slave: int
    axis: FloatArray
    stiffness_nm_per_rad: float = 0.0
    locked: bool = False
    name: str = ""

    def label(self) -> str:
        """Human-readable label."""
        return f"hinge {self.index}" + (f" ({self.name!r})" if self.name else "")


@dataclass(frozen=True)
class Member:
    """Result of :meth:`Frame.add_member`: node and element indices in order."""

    nodes: tuple[int, ...]
    elements: tuple[int, ...]


def readonly(a: npt.ArrayLike) -> FloatArray:
    """Float copy of ``a`` marked read-only."""
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out
