"""Sparse assembly of a :class:`~fem.model.Frame` and the constraint transformation.

Constraints are applied with a sparse transformation ``u_full = T q``
(master–slave elimination):

* a *support* removes the chosen DOFs of a node (u = 0);
* a *hinge* joins a slave node to a master node at the same point: the slave
  shares the master's three translations and its rotation vector is
  ``θ_slave = θ_master + φ a`` with ``a`` the pin axis (world unit vector) and
  φ (rad) one new generalised DOF.  A torsional spring ``k_rot`` (N·m/rad)
  adds ``½ k_rot φ²``; a locked hinge drops φ (rigid joint).  Chains of
  hinges (a master that is itself a slave) are resolved.

The reduced matrices are ``K = Tᵀ K_full T + diag(springs)`` and
``M = Tᵀ M_full T``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ._threads import blas_threads
from ._types import FloatArray, IntArray, SparseMatrix
from ._validate import boolean, relative_tolerance
from .entities import DOF_NAMES, dof_code, readonly
from .errors import FEMInputError
from .system import DENSE_CHECK_LIMIT, AssembledSystem

if TYPE_CHECKING:  # pragma: no cover
    from .model import Frame

__all__ = ["ConstraintPattern", "assemble_frame", "constraint_transformation"]


def assemble_frame(
    frame: Frame, *, check: bool = True, allow_free_modes: bool = False, mechanism_rtol: float = 1e-10
) -> AssembledSystem:
    """Assemble sparse K and M, apply supports and hinges, run checks.

    Args:
        frame: The frame model.
        check: Run the symmetry / semi-definiteness / mechanism / mass checks.
        allow_free_modes: Accept zero-stiffness modes (e.g. a free–free
            frame with six rigid-body modes) instead of raising.
        mechanism_rtol: A mode of the diagonally scaled stiffness
            ``D^-½ K D^-½`` with eigenvalue below ``mechanism_rtol × λ_max``
            counts as zero-stiffness (mechanism) mode.

    Returns:
        The :class:`AssembledSystem`.

    Raises:
        FEMInputError: If the frame has no nodes or inconsistent constraints.
        MechanismError: If zero-stiffness modes remain and
            ``allow_free_modes`` is False.
        FEMError: If M is not positive definite (names the DOF).
    """
    check = boolean(check, "check")
    allow_free_modes = boolean(allow_free_modes, "allow_free_modes")
    mechanism_rtol = relative_tolerance(mechanism_rtol, "mechanism_rtol")
    if not frame.nodes:
        raise FEMInputError("the frame has no nodes; add nodes and elements before assembling.")
    K_full, M_full = _full_matrices(frame)
    T, labels, hinge_cols, springs = constraint_transformation(frame)
    K, M = _reduced_matrices(K_full, M_full, T, springs)
    system = AssembledSystem(
        n_nodes=len(frame.nodes),
        node_names=tuple(n.name for n in frame.nodes),
        node_xyz_m=readonly(np.array([n.xyz_m for n in frame.nodes])),
        stiffness_full=K_full,
        mass_full=M_full,
        transform=T,
        stiffness=K,
        mass=M,
        dof_labels=tuple(labels),
        hinge_dofs={h: c for h, c in hinge_cols.items()},
        hinge_labels={h.index: (h.label(), h.master, h.slave, tuple(h.axis)) for h in frame.hinges},
        char_length_m=frame.characteristic_length_m,
    )
    if check:
        with blas_threads(1 if system.n_dof <= DENSE_CHECK_LIMIT else 1 << 16):
            system.check(allow_free_modes=allow_free_modes, mechanism_rtol=mechanism_rtol)
    return system


def _full_matrices(frame: Frame) -> tuple[SparseMatrix, SparseMatrix]:
    """The unconstrained K and M (6 DOF per node, CSR) of the frame's elements and point masses."""
    n_full = 6 * len(frame.nodes)
    rows: list[IntArray] = []
    cols: list[IntArray] = []
    kv: list[FloatArray] = []
    mv: list[FloatArray] = []
    for e in frame.elements:
        Ke, Me = e.global_matrices()
        dofs = np.r_[6 * e.node_i : 6 * e.node_i + 6, 6 * e.node_j : 6 * e.node_j + 6]
        rr, cc = np.meshgrid(dofs, dofs, indexing="ij")
        rows.append(rr.ravel())
        cols.append(cc.ravel())
        kv.append(Ke.ravel())
        mv.append(Me.ravel())
    for m in frame.masses:
        b = 6 * m.node
        blk = m.block()
        dofs = np.arange(b, b + 6)
        rr, cc = np.meshgrid(dofs, dofs, indexing="ij")
        rows.append(rr.ravel())
        cols.append(cc.ravel())
        kv.append(np.zeros(36))
        mv.append(blk.ravel())
    if rows:
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        K_full = sp.csr_matrix((np.concatenate(kv), (r, c)), shape=(n_full, n_full))
        M_full = sp.csr_matrix((np.concatenate(mv), (r, c)), shape=(n_full, n_full))
    else:
        K_full = sp.csr_matrix((n_full, n_full))
        M_full = sp.csr_matrix((n_full, n_full))
    return K_full, M_full


def _reduced_matrices(K_full: SparseMatrix, M_full: SparseMatrix, T: SparseMatrix,
                      springs: list[tuple[int, float]]) -> tuple[SparseMatrix, SparseMatrix]:
    """``K = Tᵀ K_full T + diag(springs)`` and ``M = Tᵀ M_full T``, symmetrised (CSR)."""
    K = (T.T @ K_full @ T).tocsr()
    if springs:
        idx = np.array([c for c, _ in springs], dtype=np.intp)
        val = np.array([k for _, k in springs], dtype=np.float64)
        K = (K + sp.csr_matrix((val, (idx, idx)), shape=K.shape)).tocsr()
    M = (T.T @ M_full @ T).tocsr()
    K = (0.5 * (K + K.T)).tocsr()
    M = (0.5 * (M + M.T)).tocsr()
    return K, M


def constraint_transformation(frame: Frame) -> tuple[SparseMatrix, list[str], dict[int, int], list[tuple[int, float]]]:
    """Master–slave transformation of a frame.

    Returns:
        ``(T, labels, hinge_cols, springs)``: T (6n × n_red CSR) with
        ``u_full = T q``, a label per reduced DOF, ``{hinge: reduced index of φ}``
        and ``[(reduced index, k_rot in N·m/rad)]``.
    """
    pattern = ConstraintPattern.of(frame)
    axes = np.array([h.axis for h in frame.hinges]).reshape(-1, 3)
    values = pattern.values(axes)
    keep = values != 0.0  # a zero axis component adds no coupling
    T = sp.csr_matrix((values[keep], (pattern.rows[keep], pattern.cols[keep])), shape=(6 * len(frame.nodes), pattern.n_dof))
    return T, pattern.labels(frame, axes), dict(pattern.hinge_cols), list(pattern.springs)


class ConstraintPattern:
    """Which entries of the master–slave transformation T are non-zero and where their
    values come from: every entry is 1 (a node DOF) or one component of a hinge axis, so
    T of the same frame with other hinge axes is ``values(axes)`` on a fixed pattern.

    Attributes:
        rows, cols: Positions of the entries in T (6n × n_dof).
        source: Per entry, 0 for the value 1, or ``1 + 3 h + r`` for component r of hinge h's axis.
        n_dof: Number of reduced DOFs.
        hinge_cols: ``{hinge: reduced index of φ}``.
        springs: ``[(reduced index, k_rot in N·m/rad)]``.
    """

    def __init__(self, rows: IntArray, cols: IntArray, source: IntArray, n_dof: int, node_labels: list[str],
                 hinge_cols: dict[int, int], springs: list[tuple[int, float]]) -> None:
        self.rows, self.cols, self.source = rows, cols, source
        self.n_dof = n_dof
        self._node_labels = node_labels
        self.hinge_cols = hinge_cols
        self.springs = springs

    def values(self, axes: FloatArray) -> FloatArray:
        """Entry values of T for hinge axes ``axes`` (n_hinges × 3, unit)."""
        entries: FloatArray = np.concatenate([[1.0], np.asarray(axes, float).ravel()])[self.source]
        return entries

    def labels(self, frame: Frame, axes: FloatArray) -> list[str]:
        """A label per reduced DOF (hinge DOFs name their axis)."""
        labels = list(self._node_labels)
        shown = np.round(axes, 6).tolist()  # every axis rounded at once (a frame is re-labelled at every pose of a sweep)
        for h in frame.hinges:
            if h.index in self.hinge_cols:
                labels[self.hinge_cols[h.index]] = f"{h.label()} phi about {shown[h.index]}"
        return labels

    @classmethod
    def of(cls, frame: Frame) -> ConstraintPattern:
        """The pattern of ``frame``'s supports and hinges.

        Raises:
            FEMInputError: A slave node carries supports, or the hinges' master/slave
                relations form a loop.
        """
        n = len(frame.nodes)
        supports = {nd: {dof_code(d) for d in dofs} for nd, dofs in frame.supports.items()}
        slave_of = {h.slave: h for h in frame.hinges}
        for nd in slave_of:
            if nd in supports:
                raise FEMInputError(
                    f"node {nd} is the slave of {slave_of[nd].label()} and cannot carry supports; "
                    f"fix the master node {slave_of[nd].master} instead."
                )
        labels: list[str] = []
        colmap: dict[tuple[int, int], int] = {}
        for nd in range(n):
            if nd in slave_of:
                continue
            fixed = supports.get(nd, set())
            for d in range(6):
                if d not in fixed:
                    colmap[(nd, d)] = len(labels)
                    labels.append(f"{frame.nodes[nd].label()} {DOF_NAMES[d]}")
        hinge_cols: dict[int, int] = {}
        springs: list[tuple[int, float]] = []
        for h in frame.hinges:
            if not h.locked:
                hinge_cols[h.index] = len(labels)
                labels.append("")  # named with its axis by labels()
                if h.stiffness_nm_per_rad > 0.0:
                    springs.append((len(labels) - 1, h.stiffness_nm_per_rad))
        # rows of T as dicts {col: source}
        trows: dict[int, dict[int, int]] = {}
        for nd in range(n):
            if nd in slave_of:
                continue
            for d in range(6):
                trows[6 * nd + d] = {colmap[(nd, d)]: 0} if (nd, d) in colmap else {}
        pending = dict(slave_of)
        while pending:
            progressed = False
            for s, h in list(pending.items()):
                if h.master in pending:
                    continue
                for d in range(6):
                    trows[6 * s + d] = dict(trows[6 * h.master + d])
                if h.index in hinge_cols:
                    c = hinge_cols[h.index]
                    for r in range(3):  # the master's rows cannot hold this hinge's own column
                        trows[6 * s + 3 + r][c] = 1 + 3 * h.index + r
                del pending[s]
                progressed = True
            if not progressed:
                raise FEMInputError(
                    f"hinges form a closed loop of master/slave relations among nodes {sorted(pending)}; "
                    "break the loop."
                )
        ri, ci, si = [], [], []
        for r, row in trows.items():
            for c, v in row.items():
                ri.append(r)
                ci.append(c)
                si.append(v)
        return cls(np.array(ri, dtype=np.int64), np.array(ci, dtype=np.int64), np.array(si, dtype=np.int64),
                   len(labels), labels, hinge_cols, springs)
