"""The assembled, constrained linear system and its sanity checks.

:meth:`AssembledSystem.check` verifies symmetry, that K is positive
semi-definite and free of mechanisms (:class:`~fem.errors.MechanismError`
names the free hinge or the node/DOF with the largest motion of the zero
mode; translations are measured relative to the model size so that they
compare with rotations) and that M is positive definite.  Zero modes are
eigenvalues of the diagonally scaled ``D^-½ K D^-½`` below
``mechanism_rtol × λ_max`` (dense LAPACK up to :data:`DENSE_CHECK_LIMIT`
DOFs, shift-invert ARPACK above).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TypeAlias

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._threads import blas_threads
from ._types import FloatArray, SparseMatrix, sparse_dot
from ._validate import boolean, finite, finite_array, relative_tolerance
from .entities import DOF_NAMES, dof_code
from .errors import FEMError, FEMInputError, MechanismError

__all__ = ["DENSE_CHECK_LIMIT", "AssembledSystem"]

#: Models with at most this many reduced DOFs are checked with dense LAPACK.
DENSE_CHECK_LIMIT = 2500

#: ``(label, master node, slave node, pin axis)`` of a hinge, as kept by the system.
HingeLabel: TypeAlias = tuple[str, int, int, tuple[float, ...]]


@dataclass(frozen=True, eq=False)
class AssembledSystem:
    """Assembled and reduced linear system ``M q̈ + C q̇ + K q = Tᵀ f``.

    Attributes:
        n_nodes: Number of nodes.
        node_names: Node labels.
        node_xyz_m: (n_nodes, 3) coordinates in m.
        stiffness_full: Full K (6n × 6n, scipy CSR), elements only (hinge
            springs act on hinge DOFs and appear only in ``stiffness``).
        mass_full: Full M (6n × 6n, CSR), elements + nodal masses.
        transform: T (6n × n_red, CSR) with ``u_full = T q``.
        stiffness: Reduced K (n_red × n_red, CSR; N/m, N, N·m/rad entries).
        mass: Reduced M (n_red × n_red, CSR; kg, kg·m, kg·m² entries).
        dof_labels: Label of each reduced DOF.
        hinge_dofs: ``{hinge index: reduced DOF index of φ}``.
        hinge_labels: ``{hinge index: (label, master, slave, axis)}``.
        char_length_m: Size of the model's bounding box (m).
    """

    n_nodes: int
    node_names: tuple[str, ...] = field(repr=False)
    node_xyz_m: FloatArray = field(repr=False)
    stiffness_full: SparseMatrix = field(repr=False)
    mass_full: SparseMatrix = field(repr=False)
    transform: SparseMatrix = field(repr=False)
    stiffness: SparseMatrix = field(repr=False)
    mass: SparseMatrix = field(repr=False)
    dof_labels: tuple[str, ...] = field(repr=False)
    hinge_dofs: dict[int, int] = field(default_factory=dict, repr=False)
    hinge_labels: dict[int, HingeLabel] = field(default_factory=dict, repr=False)
    char_length_m: float = 1.0

    def __repr__(self) -> str:
        return f"AssembledSystem(n_nodes={self.n_nodes}, n_dof={self.n_dof}, hinges={len(self.hinge_labels)})"

    @property
    def n_dof(self) -> int:
        """Number of reduced (free) DOFs."""
        return self.stiffness.shape[0]

    @property
    def n_full_dof(self) -> int:
        """Number of full DOFs (6 per node)."""
        return 6 * self.n_nodes

    @cached_property
    def stiffness_dense(self) -> FloatArray:
        """Reduced K as a dense array (cached)."""
        return self.stiffness.toarray()

    @cached_property
    def mass_dense(self) -> FloatArray:
        """Reduced M as a dense array (cached)."""
        return self.mass.toarray()

    def node_label(self, node: int) -> str:
        """Label of a node, e.g. ``node 3 ('tip')``."""
        name = self.node_names[node]
        return f"node {node}" + (f" ({name!r})" if name else "")

    def dof_index(self, node: int, dof: str | int) -> int:
        """Full DOF index ``6 node + d`` of a node DOF.

        Raises:
            FEMInputError: On an unknown node or DOF.
        """
        if (
            not isinstance(node, (int, np.integer))
            or isinstance(node, (bool, np.bool_))
            or not 0 <= node < self.n_nodes
        ):
            raise FEMInputError(f"node {node!r} does not exist; valid node indices are 0..{self.n_nodes - 1}.")
        return 6 * int(node) + dof_code(dof)

    def output_matrix(self, dofs: Sequence[tuple[int, str | int]]) -> FloatArray:
        """Dense (n_out × n_red) matrix S with ``u[dofs] = S q``."""
        return self._output_rows([self.dof_index(n, d) for n, d in dofs])

    def _output_rows(self, rows: Sequence[int]) -> FloatArray:
        """S of the full DOF indices ``rows``."""
        # each row's entries read directly: scipy's fancy indexing costs ~0.1 ms, more than a pose's static solve
        T = self.transform if self.transform.format == "csr" else self.transform.tocsr()
        S: FloatArray = np.zeros((len(rows), self.n_dof))
        for i, r in enumerate(rows):
            span = slice(T.indptr[r], T.indptr[r + 1])
            np.add.at(S[i], T.indices[span], T.data[span])
        return S

    def force_vector(self, node: int, dof: str | int, value: float) -> FloatArray:
        """Full force vector (N or N·m) with ``value`` at one node DOF.

        Raises:
            FEMInputError: On an unknown node or DOF, or a value that is not a finite number.
        """
        f = np.zeros(self.n_full_dof)
        f[self.dof_index(node, dof)] = finite(value, "force value", "N or N·m")
        return f

    def reduce(self, f_full: npt.ArrayLike) -> FloatArray:
        """Reduced load ``Tᵀ f`` from a full force vector (N, N·m).

        Raises:
            FEMInputError: On wrong length or non-finite entries.
        """
        f = finite_array(f_full, "force vector", "N or N·m", (self.n_full_dof,))
        return sparse_dot(self.transform.T, f)

    def expand(self, q: npt.ArrayLike) -> FloatArray:
        """Full displacement ``T q`` (m, rad) from reduced coordinates (a vector of
        length ``n_dof`` or an ``n_dof × k`` array of k of them).

        Raises:
            FEMInputError: If ``q`` does not have ``n_dof`` rows.
        """
        qa = np.asarray(q, dtype=np.float64)
        if qa.ndim not in (1, 2) or qa.shape[0] != self.n_dof:
            raise FEMInputError(f"reduced coordinates must have {self.n_dof} rows (n_dof), got shape {qa.shape}.")
        return sparse_dot(self.transform, qa)

    @cached_property
    def stiffness_factor(self) -> spla.SuperLU[np.float64]:
        """Sparse factorisation of the reduced K (SuperLU in symmetric mode: a fill-reducing
        ordering of K + Kᵀ and no pivoting, K being symmetric positive semi-definite; cached;
        used by :meth:`solve_static`, :meth:`flexibility` and the shift-invert modal solver).

        Raises:
            FEMError: If K is singular.
        """
        try:
            return spla.splu(self.stiffness.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise FEMError(f"stiffness matrix is singular ({exc}); add supports.") from None

    def solve_static(self, f_full: npt.ArrayLike) -> FloatArray:
        """Static displacement (full DOF vector, m and rad) for a full force vector.

        Raises:
            FEMInputError: On a bad force vector.
            FEMError: If K is singular.
        """
        b = self.reduce(f_full)
        return self.expand(self.stiffness_factor.solve(b))

    def flexibility(self, dofs: Sequence[tuple[int, str | int]]) -> FloatArray:
        """Static flexibility matrix G between node DOFs: ``G[a, b]`` is the displacement of
        DOF a under a unit load at DOF b (m/N, rad/N, m/(N·m), rad/(N·m)); ``G = S K⁻¹ Sᵀ``.

        The matrix of a set of DOFs is computed once per system (one solve; the map's pose asks
        for its compliance and its pulse response for the same DOFs' residual flexibility).

        Raises:
            FEMInputError: On an unknown node or DOF.
            FEMError: If K is singular.
        """
        rows = tuple(self.dof_index(n, d) for n, d in dofs)
        known = self._flexibilities.get(rows)
        if known is None:
            S = self._output_rows(rows)
            G = S @ self.stiffness_factor.solve(np.ascontiguousarray(S.T))
            known = self._flexibilities[rows] = 0.5 * (G + G.T)
        symmetric: FloatArray = known.copy()
        return symmetric

    @cached_property
    def _flexibilities(self) -> dict[tuple[int, ...], FloatArray]:
        """The flexibility matrices computed so far, by full DOF indices."""
        return {}

    # ------------------------------------------------------------------ checks
    def _smallest_scaled(self, A: SparseMatrix, k: int) -> tuple[FloatArray, FloatArray, float, FloatArray]:
        """Smallest eigenpairs of D^-½ A D^-½ (D = diag A); returns (w, V, w_max, d)."""
        d = A.diagonal()
        n = A.shape[0]
        s = 1.0 / np.sqrt(np.where(d > 0.0, d, 1.0))  # zero diagonals (unconnected DOFs) left unscaled
        As = sp.diags(s) @ A @ sp.diags(s)
        if n <= DENSE_CHECK_LIMIT:
            with blas_threads(1):  # hundreds of DOFs: threads gain nothing, and spin on a loaded machine
                w, V = sla.eigh(As.toarray())
            return w[: min(k, n)], V[:, : min(k, n)], float(w[-1]), s
        w_max = float(spla.eigsh(As, k=1, which="LA", return_eigenvectors=False)[0])
        w, V = spla.eigsh(As.tocsc(), k=min(k, n - 1), sigma=-1e-6 * w_max, which="LM")
        o = np.argsort(w)
        return w[o], V[:, o], w_max, s

    def _zero_diag(self, A: SparseMatrix, what: str, fix: str) -> None:
        d = A.diagonal()
        bad = np.flatnonzero(~(d > 0.0))
        if bad.size:
            i = int(bad[0])
            raise (MechanismError if what == "stiffness" else FEMError)(
                f"{what} matrix has a zero diagonal at {self.dof_labels[i]} (value {d[i]!r}); {fix}"
            )

    def _largest_motion(self, q: FloatArray) -> tuple[int, str, float]:
        u = self.expand(q)
        w = np.abs(u).reshape(-1, 6).copy()
        w[:, :3] /= self.char_length_m
        k = int(np.argmax(w))
        return k // 6, DOF_NAMES[k % 6], float(w.flat[k])

    def check(self, *, allow_free_modes: bool = False, mechanism_rtol: float = 1e-10) -> None:
        """Check symmetry, K ⪰ 0, no mechanism, M ≻ 0.

        Raises:
            MechanismError: If zero-stiffness modes exist (unless allowed);
                the message names the free hinge or the node/DOF with the
                largest motion (translations measured relative to the model
                size) in the mode.
            FEMError: If K or M is not symmetric, K is indefinite or M is
                singular.
        """
        allow_free_modes = boolean(allow_free_modes, "allow_free_modes")
        mechanism_rtol = relative_tolerance(mechanism_rtol, "mechanism_rtol")
        self.require_finite()
        if self.n_dof == 0:
            raise FEMInputError("all DOFs are fixed; nothing to analyse.")
        for A, what in ((self.stiffness, "stiffness"), (self.mass, "mass")):
            scale = abs(A).max()
            asym = abs(A - A.T).max() if A.nnz else 0.0
            if asym > 1e-12 * scale:
                raise FEMError(f"{what} matrix is not symmetric (max |A - Aᵀ| = {asym:g}).")
        if not allow_free_modes:
            self._zero_diag(
                self.stiffness, "stiffness",
                "the DOF is not connected to any element or spring; fix it or connect the node.",
            )
        self._zero_diag(
            self.mass, "mass",
            "add mass or rotary inertia at that node (e.g. rotary_inertia=True or add_mass(..., inertia_kgm2=...)).",
        )
        w, V, w_max, s = self._smallest_scaled(self.stiffness, 12)
        if w[0] < -1e-8 * w_max:
            raise FEMError(f"stiffness matrix is indefinite (scaled eigenvalue {w[0]:g}); check negative input values.")
        zero = w < mechanism_rtol * w_max
        nz = int(zero.sum())
        if nz and not allow_free_modes:
            Q = V[:, zero] * s[:, None]
            Vz = V[:, zero]
            for h, c in self.hinge_dofs.items():
                if float(np.linalg.norm(Vz[c])) > 1e-6:
                    label, master, slave, axis = self.hinge_labels[h]
                    raise MechanismError(
                        f"structure is a mechanism: {nz} zero-stiffness mode(s). {label} between "
                        f"{self.node_label(master)} and {self.node_label(slave)} rotates freely about "
                        f"{[round(float(a), 6) for a in axis]}; give it a torsional spring (stiffness_nm_per_rad > 0), lock it, "
                        "or support the parts it connects.",
                        node=slave, dof=None, hinge=h, n_modes=nz,
                    )
            node, dof, _ = self._largest_motion(Q[:, 0])
            raise MechanismError(
                f"structure is a mechanism: {nz} zero-stiffness mode(s) remain after supports; the first "
                f"one moves {self.node_label(node)} {dof} the most (free DOF). Fix more DOFs with "
                "Frame.fix() or connect that node with elements.",
                node=node, dof=dof, hinge=None, n_modes=nz,
            )
        wm, Vm, wm_max, sm = self._smallest_scaled(self.mass, 1)
        if wm[0] < 1e-13 * wm_max:
            node, dof, _ = self._largest_motion(Vm[:, 0] * sm)
            raise FEMError(
                f"mass matrix is singular (scaled eigenvalue {wm[0]:g}); the massless mode moves "
                f"{self.node_label(node)} {dof} the most. Add mass or rotary inertia there."
            )

    def n_zero_stiffness_modes(self, rtol: float = 1e-10) -> int:
        """Number of zero-stiffness modes (scaled eigenvalue < rtol·λ_max).

        Raises:
            FEMInputError: If ``rtol`` is not in (0, 1) or the matrices are not finite.
        """
        rtol = relative_tolerance(rtol, "rtol")
        self.require_finite()
        w, _, w_max, _ = self._smallest_scaled(self.stiffness, 12)
        return int((w < rtol * w_max).sum())

    def require_finite(self) -> None:
        """Check that K and M have only finite entries.

        Raises:
            FEMInputError: Naming the first DOF with an inf/NaN entry (the inputs of the
                elements or masses at that node overflow float64).
        """
        for A, what in ((self.stiffness, "stiffness"), (self.mass, "mass")):
            if np.isfinite(A.data).all():  # the usual case, without converting to find the row
                continue
            coo = A.tocoo()
            bad = np.flatnonzero(~np.isfinite(coo.data))
            if bad.size:
                i = int(coo.row[bad[0]])
                raise FEMInputError(
                    f"{what} matrix entry at {self.dof_labels[i]} is {coo.data[bad[0]]!r}: the element or mass "
                    "inputs at that node overflow float64; check them for extreme values."
                )
