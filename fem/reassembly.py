"""Assembling one frame again and again as its parts move (same topology, other geometry).

:meth:`Frame.assemble` rebuilds every element's matrices and the constraint
transformation from scratch. When only the geometry changes (the parts of a mechanism
at another pose: nodes move, sections and pins turn, lengths stay),
:class:`FrameAssembler` does the work that does not depend on the geometry once:

* each element's *local* 12×12 stiffness and mass (they depend on the section, the
  formulation and the length only; an element whose length changes gets them again);
* the sparsity patterns of the full matrices and of the master–slave transformation T
  (:class:`~fem.assembly.ConstraintPattern`: every entry of T is 1 or a component of a
  hinge axis), so that a new geometry only fills in values.

:meth:`FrameAssembler.assemble` then rotates the local matrices to world axes in one
vectorised pass (``Rᵀ K R`` with ``R = blockdiag(t, t, t, t)``), sums them into the fixed
patterns, builds the concentrated bodies' 6×6 blocks and reduces with T. The result is the
:class:`~fem.system.AssembledSystem` that ``frame.with_geometry(geometry).assemble(check=False)``
gives (the tests check it to round-off); the mechanism and definiteness checks are the
caller's, e.g. :meth:`AssembledSystem.check` once.
"""

from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp

from ._types import FloatArray, IntArray, SparseMatrix
from .assembly import ConstraintPattern
from .elements import local_mass, local_stiffness
from .entities import readonly
from .errors import FEMInputError
from .geometry import FrameGeometry, check_geometry
from .model import Frame
from .system import AssembledSystem

__all__ = ["FrameAssembler"]

#: An element whose length changes by more than this (relative) gets new local matrices.
LENGTH_RTOL = 1e-12


class _Pattern:
    """A fixed CSR sparsity pattern filled from COO entries (duplicates summed)."""

    def __init__(self, rows: IntArray, cols: IntArray, shape: tuple[int, int]) -> None:
        keys = rows.astype(np.int64) * shape[1] + cols
        unique, self.slot = np.unique(keys, return_inverse=True)
        self.indices = (unique % shape[1]).astype(np.int32)
        self.indptr = np.searchsorted(unique // shape[1], np.arange(shape[0] + 1)).astype(np.int32)
        self.shape = shape
        self.nnz = unique.size
        if shape[0] == shape[1]:  # data position of the transposed entry (symmetric patterns)
            rows_of = np.repeat(np.arange(shape[0]), np.diff(self.indptr))
            self.transposed = np.searchsorted(unique, self.indices.astype(np.int64) * shape[1] + rows_of)
        # built (and format-checked) once; each matrix is a shallow copy given its own arrays
        self._template = sp.csr_matrix((np.ones(self.nnz), self.indices, self.indptr), shape=shape)

    def data(self, values: FloatArray) -> FloatArray:
        # float64 already (float weights); numpy's stubs type bincount as integer counts
        return np.bincount(self.slot, weights=values, minlength=self.nnz).astype(np.float64, copy=False)

    def matrix(self, data: FloatArray) -> SparseMatrix:
        """The matrix with these values (its own index arrays: the pattern stays intact). A shallow
        copy of the checked template with new arrays, not a new scipy matrix: scipy's constructor
        checks the format again (~20 µs, five matrices a pose of a sweep) of a pattern known valid."""
        out = copy.copy(self._template)
        out.data, out.indices, out.indptr = data, self.indices.copy(), self.indptr.copy()
        return out


class _Reduction:
    """``Tᵀ A T`` on fixed patterns: every entry (r, c) of A meets the entries of T's rows r
    and c, so the reduced matrix is a weighted sum of A's entries with weights that are
    products of two entries of T (1 or hinge-axis components).

    Only the terms whose weight involves a hinge axis (about a fifth in the robot's frames) are
    multiplied by their weights; the others' weight is exactly 1 (the same bits as multiplying)."""

    def __init__(self, rows: IntArray, cols: IntArray, t_rows: IntArray, t_cols: IntArray, t_source: IntArray, n_dof: int,
                 extra_diagonal: IntArray) -> None:
        by_row: dict[int, list[int]] = {}
        for k, r in enumerate(t_rows):
            by_row.setdefault(int(r), []).append(k)
        entry, left, right = [], [], []
        for p, (r, c) in enumerate(zip(rows.tolist(), cols.tolist())):
            for a in by_row.get(r, ()):
                for b in by_row.get(c, ()):
                    entry.append(p)
                    left.append(a)
                    right.append(b)
        n_values = rows.size
        entry_a = np.array(entry, dtype=np.int64)
        left_a = np.array(left, dtype=np.int64)
        right_a = np.array(right, dtype=np.int64)
        reduced_rows = np.concatenate([t_cols[left_a], extra_diagonal])
        reduced_cols = np.concatenate([t_cols[right_a], extra_diagonal])
        self.pattern = _Pattern(reduced_rows, reduced_cols, (n_dof, n_dof))
        # every term's position in [A's values, extra values]; the terms weighted by hinge-axis components
        self.source = np.concatenate([entry_a, n_values + np.arange(extra_diagonal.size)])
        self.weighted = np.flatnonzero((t_source[left_a] != 0) | (t_source[right_a] != 0))
        self.left, self.right = left_a[self.weighted], right_a[self.weighted]

    def matrix(self, values: FloatArray, t_values: FloatArray, extra: FloatArray) -> SparseMatrix:
        terms = np.concatenate([values, extra])[self.source]
        terms[self.weighted] = terms[self.weighted] * t_values[self.left] * t_values[self.right]
        data = self.pattern.data(terms)
        out = self.pattern.matrix(0.5 * (data + data[self.pattern.transposed]))
        if not out.data.all():
            out.eliminate_zeros()  # entries of hinge-axis components that are 0 in this geometry
        return out


class FrameAssembler:
    """Assembles ``frame`` (its topology, sections and supports) for any geometry.

    Args:
        frame: The frame; its nodes, elements, hinges, masses and supports are fixed from
            now on (later changes to ``frame`` are not seen).

    Raises:
        FEMInputError: If ``frame`` is not a :class:`~fem.model.Frame`, has no nodes or has
            inconsistent constraints.
    """

    def __init__(self, frame: Frame) -> None:
        if not isinstance(frame, Frame):
            raise FEMInputError(f"frame must be a fem.Frame, got {type(frame).__name__}.")
        if not frame.nodes:
            raise FEMInputError("the frame has no nodes; add nodes and elements before assembling.")
        self.frame = frame.with_geometry(frame.geometry())  # a private copy
        frame = self.frame
        n_full = 6 * frame.n_nodes
        self._elements = frame.elements
        self._lengths = np.array([e.length_m for e in self._elements])
        self._ends = np.array([(e.node_i, e.node_j) for e in self._elements], dtype=np.int64).reshape(-1, 2)
        local = [e.local_matrices() for e in self._elements]
        self._local_k = np.array([k for k, _ in local]).reshape(-1, 12, 12)
        self._local_m = np.array([m for _, m in local]).reshape(-1, 12, 12)
        dofs = np.array([np.r_[6 * e.node_i : 6 * e.node_i + 6, 6 * e.node_j : 6 * e.node_j + 6] for e in self._elements],
                        dtype=np.int64).reshape(-1, 12)
        er, ec = np.repeat(dofs, 12, axis=1).ravel(), np.tile(dofs, (1, 12)).ravel()
        masses = frame.masses
        self._mass_kg = np.array([m.mass_kg for m in masses])
        mdofs = np.array([np.arange(6 * m.node, 6 * m.node + 6) for m in masses], dtype=np.int64).reshape(-1, 6)
        mr, mc = np.repeat(mdofs, 6, axis=1).ravel(), np.tile(mdofs, (1, 6)).ravel()
        mr, mc = np.concatenate([er, mr]), np.concatenate([ec, mc])
        self._k_pattern = _Pattern(er, ec, (n_full, n_full))
        self._m_pattern = _Pattern(mr, mc, (n_full, n_full))
        self._constraints = c = ConstraintPattern.of(frame)
        self._t_pattern = _Pattern(c.rows, c.cols, (n_full, c.n_dof))
        springs = np.array([i for i, _ in c.springs], dtype=np.int64)
        self._spring_values = np.array([k for _, k in c.springs], dtype=float)
        self._k_reduction = _Reduction(er, ec, c.rows, c.cols, c.source, c.n_dof, springs)
        self._m_reduction = _Reduction(mr, mc, c.rows, c.cols, c.source, c.n_dof, np.zeros(0, dtype=np.int64))
        self._node_names = tuple(n.name for n in frame.nodes)
        self._hinges = tuple((h.index, h.label(), h.master, h.slave) for h in frame.hinges)

    def assemble(self, geometry: FrameGeometry, *, checked: bool = True) -> AssembledSystem:
        """The assembled, reduced system of the frame in ``geometry`` (no checks of the system run).

        Args:
            geometry: Where the frame's parts are.
            checked: Validate ``geometry`` first (:func:`fem.geometry.check_geometry`); False only
                for a geometry of float arrays made by rigid motions of a valid one (e.g. a
                mechanism's parts placed by its kinematics at every pose of a sweep), which
                keeps every property that check tests.

        Raises:
            FEMInputError: If ``geometry`` does not fit the frame (``checked``).
        """
        frame = self.frame
        if checked:
            g, lengths = check_geometry(frame, geometry)
        else:
            g = geometry
            lengths = np.linalg.norm(g.node_xyz_m[self._ends[:, 1]] - g.node_xyz_m[self._ends[:, 0]], axis=1)
        local_k, local_m = self._local_k, self._local_m
        changed = np.flatnonzero(np.abs(lengths - self._lengths) > LENGTH_RTOL * self._lengths)
        if changed.size:
            local_k, local_m = local_k.copy(), local_m.copy()
            for e in changed:
                el = self._elements[e]
                local_k[e] = local_stiffness(el.properties, float(lengths[e]), el.formulation)
                local_m[e] = local_mass(el.properties, float(lengths[e]), el.formulation,
                                        rotary_inertia=el.rotary_inertia, torsional_inertia=el.torsional_inertia)
        t = g.element_rotations
        tt = np.ascontiguousarray(t.transpose(0, 2, 1))[:, None]

        def to_world(local: FloatArray) -> FloatArray:  # R^T K R, R = blockdiag(t, t, t, t)
            ne = local.shape[0]
            right = (local.reshape(ne, 48, 3) @ t).reshape(ne, 4, 3, 12)
            world: FloatArray = (tt @ right).reshape(-1)  # typed local: numpy's stubs give this product Any
            return world

        k_values = to_world(local_k)
        m_values = to_world(local_m)
        if self._mass_kg.size:
            m_values = np.concatenate([m_values, _mass_blocks(self._mass_kg, g.mass_inertias_kgm2, g.mass_offsets_m).ravel()])
        c = self._constraints
        t_values = c.values(g.hinge_axes)
        K_full = self._k_pattern.matrix(self._k_pattern.data(k_values))
        M_full = self._m_pattern.matrix(self._m_pattern.data(m_values))
        T = self._t_pattern.matrix(self._t_pattern.data(t_values))
        T.eliminate_zeros()
        K = self._k_reduction.matrix(k_values, t_values, self._spring_values)
        M = self._m_reduction.matrix(m_values, t_values, np.zeros(0))
        xyz = g.node_xyz_m
        axes = np.asarray(g.hinge_axes, dtype=float).tolist()
        size = max(float(np.linalg.norm(xyz.max(axis=0) - xyz.min(axis=0))), 1e-9)
        return AssembledSystem(
            n_nodes=frame.n_nodes,
            node_names=self._node_names,
            node_xyz_m=readonly(xyz),
            stiffness_full=K_full,
            mass_full=M_full,
            transform=T,
            stiffness=K,
            mass=M,
            dof_labels=tuple(c.labels(frame, g.hinge_axes)),
            hinge_dofs=dict(c.hinge_cols),
            hinge_labels={index: (label, master, slave, tuple(axes[index])) for index, label, master, slave in self._hinges},
            char_length_m=size,
        )


def _mass_blocks(mass_kg: FloatArray, inertia: FloatArray, offset: FloatArray) -> FloatArray:
    """6×6 blocks of eccentric rigid bodies (see :meth:`fem.entities.NodalMass.block`), shape (n, 6, 6)."""
    n = mass_kg.size
    dx = np.zeros((n, 3, 3))
    dx[:, 0, 1], dx[:, 0, 2], dx[:, 1, 2] = -offset[:, 2], offset[:, 1], -offset[:, 0]
    dx[:, 1, 0], dx[:, 2, 0], dx[:, 2, 1] = offset[:, 2], -offset[:, 1], offset[:, 0]
    m = mass_kg[:, None, None]
    blk = np.zeros((n, 6, 6))
    blk[:, :3, :3] = m * np.eye(3)
    blk[:, :3, 3:] = -m * dx
    blk[:, 3:, :3] = m * dx
    blk[:, 3:, 3:] = inertia - m * (dx @ dx)
    return blk
