"""Undamped modal analysis ``K φ = ω² M φ`` of an :class:`~fem.model.AssembledSystem`.

Modes are mass-normalised (``Φᵀ M Φ = I``).  ``method="dense"`` uses
``scipy.linalg.eigh`` on the inverted pencil (M, K − σM) of the reduced
matrices (all or the lowest ``n_modes`` modes; see :func:`_dense_modes` for
why the pencil is inverted), ``method="sparse"`` uses shift-invert
``scipy.sparse.linalg.eigsh`` about ``sigma`` (rad²/s², default slightly
negative so that rigid-body modes are found and K − σM is regular),
``method="subspace"`` inverse subspace iteration with K's cached factorisation, warm-started
from ``guess`` (the modes of a nearby system) and stopped on a bound of every eigenvalue's
error (:mod:`fem.subspace`; K must be regular); ``"auto"`` picks dense up to :data:`DENSE_LIMIT` DOFs or when more than a
quarter of the modes are requested.  Tiny negative eigenvalues of
rigid-body modes (round-off) are reported as-is in ``eigenvalues_rad2_s2``
and clipped to 0 in ``omega_rad_s`` / ``frequencies_hz``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._threads import blas_threads
from ._types import FloatArray, SparseMatrix, sparse_dot
from ._validate import choice, finite, relative_tolerance
from .errors import FEMError, FEMInputError
from .subspace import DEFAULT_RTOL, START_VECTOR_SEED, subspace_modes
from .system import AssembledSystem

__all__ = ["DENSE_LIMIT", "START_VECTOR_SEED", "ModalResult", "modal_analysis"]

#: ``method="auto"`` solves dense up to this many reduced DOFs.
DENSE_LIMIT = 1500
#: Dense solutions up to this size run with a single OpenBLAS thread (see fem._threads).
SINGLE_THREAD_LIMIT = 3000


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Natural frequencies and mass-normalised mode shapes.

    Attributes:
        eigenvalues_rad2_s2: ω² of each mode (rad²/s²), ascending.
        omega_rad_s: Circular frequencies ω = √max(ω², 0) in rad/s.
        frequencies_hz: Natural frequencies f = ω/2π in Hz.
        modes_reduced: (n_red × n_modes) mass-normalised shapes in reduced DOFs.
        modes_full: (6 n_nodes × n_modes) shapes in full DOFs (m and rad per
            unit modal coordinate, i.e. per √kg·m).
        system: The analysed system.
        method: ``"dense"``, ``"sparse"`` or ``"subspace"``.
        error_bounds: Bound of each eigenvalue's relative error (``"subspace"``; None otherwise).
        iterations: Subspace iteration steps taken (``"subspace"``; 0 otherwise).
        ritz_block: All Ritz vectors of the subspace iteration (reduced DOFs; ``"subspace"``;
            None otherwise): the ``guess`` to warm-start a nearby system from.
    """

    eigenvalues_rad2_s2: FloatArray
    omega_rad_s: FloatArray
    frequencies_hz: FloatArray
    modes_reduced: FloatArray = field(repr=False)
    modes_full: FloatArray = field(repr=False)
    system: AssembledSystem = field(repr=False)
    method: str = "dense"
    error_bounds: FloatArray | None = field(default=None, repr=False)
    iterations: int = 0
    ritz_block: FloatArray | None = field(default=None, repr=False)

    @property
    def n_modes(self) -> int:
        """Number of modes computed."""
        return int(self.omega_rad_s.size)

    def orthonormality_residual(self) -> float:
        """max |Φᵀ M Φ − I| (dimensionless)."""
        P = self.modes_reduced
        G = P.T @ sparse_dot(self.system.mass, P)
        return float(np.abs(G - np.eye(P.shape[1])).max())

    def stiffness_residual(self) -> float:
        """max |Φᵀ K Φ − diag(ω²)| / max(ω²) (dimensionless)."""
        P = self.modes_reduced
        G = P.T @ sparse_dot(self.system.stiffness, P)
        lam = self.eigenvalues_rad2_s2
        return float(np.abs(G - np.diag(lam)).max() / max(float(np.abs(lam).max()), 1e-300))

    def eigen_residual(self) -> float:
        """max_i ‖K φ_i − ω_i² M φ_i‖ / ‖K φ_i‖ over elastic modes (dimensionless)."""
        P = self.modes_reduced
        KP = sparse_dot(self.system.stiffness, P)
        MP = sparse_dot(self.system.mass, P)
        r = KP - MP * self.eigenvalues_rad2_s2
        nk = np.linalg.norm(KP, axis=0)
        ok = nk > 1e-8 * nk.max()
        return float((np.linalg.norm(r, axis=0)[ok] / nk[ok]).max()) if ok.any() else 0.0

    def closest_mode(self, frequency_hz: float) -> tuple[int, float]:
        """(index, frequency in Hz) of the mode closest to ``frequency_hz`` (a finite number >= 0).

        Raises:
            FEMInputError: If ``frequency_hz`` is not a finite number >= 0.
        """
        f = finite(frequency_hz, "frequency_hz", "Hz")
        if f < 0.0:
            raise FEMInputError(f"frequency_hz must be >= 0 Hz, got {frequency_hz!r}.")
        i = int(np.argmin(np.abs(self.frequencies_hz - f)))
        return i, float(self.frequencies_hz[i])

    def n_rigid_body_modes(self, rtol: float = 1e-8) -> int:
        """Modes with |ω²| < rtol × the largest computed ω² (rtol in (0, 1)).

        Raises:
            FEMInputError: If ``rtol`` is not in (0, 1).
        """
        rtol = relative_tolerance(rtol, "rtol")
        lam = self.eigenvalues_rad2_s2
        return int((np.abs(lam) < rtol * float(np.abs(lam).max())).sum())


def _dense_modes(K: FloatArray, M: FloatArray, n_modes: int | None) -> tuple[FloatArray, FloatArray]:
    """Lowest modes from the inverted pencil (M, K − σM): μ = 1/(ω² − σ).

    The dense solver works on the inverted pencil because LAPACK's error in
    an eigenvalue is of order ε × (largest eigenvalue): solving (K, M)
    directly gives the low modes — which dominate the response — a relative
    error of order ε ω_max²/ω_i² (≈1e-8 for a typical frame), whereas on the
    inverted pencil they are accurate to a few ε.  σ = 0 when K is positive
    definite; otherwise (rigid-body modes) σ = −(lowest elastic ω²).
    """
    n = K.shape[0]
    sub = None if n_modes is None else [n - int(n_modes), n - 1]
    sigma = 0.0
    try:
        sla.cho_factor(K)
        mu, Y = sla.eigh(M, K, subset_by_index=sub)
        if not mu.min() > 0.0 or 1.0 / mu.max() < 1e-12 * (np.trace(K) / np.trace(M)):
            raise np.linalg.LinAlgError("near-singular K")
    except np.linalg.LinAlgError:
        try:
            lam0 = sla.eigvalsh(K, M)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise FEMError(f"dense eigen-solution failed: {exc}. Check that M is positive definite.") from None
        elastic = lam0[lam0 > 1e-9 * lam0[-1]]
        sigma = -float(elastic[0] if elastic.size else lam0[-1])
        try:
            mu, Y = sla.eigh(M, K - sigma * M, subset_by_index=sub)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise FEMError(f"dense eigen-solution failed: {exc}. Check that M is positive definite.") from None
    o = np.argsort(-mu)
    mu, Y = mu[o], Y[:, o]
    lam = sigma + 1.0 / mu
    P = Y / np.sqrt(mu)
    # Re-establish M-orthonormality (the inverted pencil leaves the *high*
    # modes orthonormal only to ~ε ω_max²/ω_1²).  Cholesky-based
    # Gram–Schmidt in ascending frequency order keeps the accurate low modes
    # and corrects the high ones.
    try:
        R = sla.cholesky(P.T @ M @ P)
        P = sla.solve_triangular(R, P.T, trans="T").T
    except np.linalg.LinAlgError:
        pass
    return lam, P


def _mass_factor(M: sp.csc_matrix[np.float64]) -> SparseMatrix:
    """A sparse factor L of the mass matrix, ``M = L Lᵀ`` (SuperLU without pivoting in
    symmetric mode on a fill-reducing ordering, ``P M Pᵀ = L₀ D L₀ᵀ``, ``L = Pᵀ L₀ D^½``).

    Raises:
        FEMError: If M is not positive definite.
    """
    try:
        lu = spla.splu(M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError as exc:
        raise FEMError(f"the mass matrix cannot be factorised ({exc}); it must be positive definite.") from None
    d = lu.U.diagonal()
    if not (d > 0).all() or not np.array_equal(lu.perm_r, lu.perm_c):
        raise FEMError("the mass matrix is not positive definite (a non-positive pivot); add mass or rotary inertia.")
    n = M.shape[0]
    P = sp.csc_matrix((np.ones(n), (lu.perm_r, np.arange(n))), shape=(n, n))
    L: SparseMatrix = (P.T @ lu.L @ sp.diags(np.sqrt(d))).tocsr()
    return L


def _sparse_modes(system: AssembledSystem, n_modes: int, sigma: float | None) -> tuple[FloatArray, FloatArray]:
    """Lowest modes by shift-invert ARPACK from a fixed start vector, unit modal mass.

    With ``sigma = 0`` the pencil is made standard and symmetric with a factor of the mass
    matrix, ``M = L Lᵀ``: the largest eigenvalues μ = 1/ω² of ``Lᵀ K⁻¹ L`` (the system's
    cached factorisation of K), modes ``φ = K⁻¹ L y / μ``. ARPACK then asks for one
    operator product per step instead of one plus two mass products (a third of the Python
    round trips for systems of a few hundred DOFs). Otherwise ``(K − σM)⁻¹ M`` in ARPACK's
    generalised mode.
    """
    K = system.stiffness.tocsc()
    M = system.mass.tocsc()
    n = K.shape[0]
    v0 = np.random.default_rng(START_VECTOR_SEED).standard_normal(n)
    try:
        if sigma == 0.0:
            lu = system.stiffness_factor
            L = _mass_factor(M)
            Lt = L.T.tocsr()
            operator = spla.LinearOperator((n, n), matvec=lambda x: Lt @ lu.solve(L @ np.asarray(x).reshape(-1)), dtype=float)
            mu, Y = spla.eigsh(operator, k=n_modes, which="LA", v0=v0)
            lam, P = 1.0 / mu, lu.solve(sparse_dot(L, Y)) / mu
        else:
            if sigma is None:
                sigma = -1e-6 * float(K.diagonal().mean() / M.diagonal().mean())
            lam, P = spla.eigsh(K, k=n_modes, M=M, sigma=sigma, which="LM", v0=v0)
    except FEMError:
        raise
    except Exception as exc:  # ARPACK errors are of several types
        raise FEMError(f"sparse eigen-solution failed: {exc}. Try method='dense'.") from None
    o = np.argsort(lam)
    lam, P = lam[o], P[:, o]
    mm = np.einsum("ij,ij->j", P, sparse_dot(M, P))  # re-normalise to unit modal mass
    return lam, P / np.sqrt(mm)


def modal_analysis(
    system: AssembledSystem,
    n_modes: int | None = None,
    *,
    method: str = "auto",
    sigma_rad2_s2: float | None = None,
    guess: npt.ArrayLike | None = None,
    rtol: float = DEFAULT_RTOL,
) -> ModalResult:
    """Natural frequencies (Hz) and mass-normalised modes.

    Args:
        system: Assembled system.
        n_modes: Number of lowest modes; ``None`` = all (dense only).
        method: ``"auto"``, ``"dense"``, ``"sparse"`` or ``"subspace"``.
        sigma_rad2_s2: Shift for the sparse solver (rad²/s²); default
            ``-1e-6 × mean(diag K)/mean(diag M)`` (rigid-body modes allowed). With 0 the
            system's cached factorisation of K (:attr:`AssembledSystem.stiffness_factor`)
            is used, which then also serves static solves; K must be regular.
        guess: ``"subspace"`` only: approximate modes (reduced DOFs, (n_dof, k)) to start
            from, e.g. the ``modes_reduced`` of a nearby system; default none (pseudo-random).
        rtol: ``"subspace"`` only: bound on every eigenvalue's relative error (default 1e-12).

    Raises:
        FEMInputError: On a bad ``system``, ``n_modes``, ``method`` or ``sigma_rad2_s2``,
            or matrices with inf/NaN entries.
        FEMError: If the eigen-solver fails or returns non-finite modes.
    """
    if not isinstance(system, AssembledSystem):
        raise FEMInputError(f"system must be a fem.AssembledSystem (Frame.assemble()), got {system!r}.")
    system.require_finite()
    n = system.n_dof
    if n == 0:
        raise FEMInputError("the system has no free DOFs; nothing to analyse.")
    method = choice(method, "method", ("auto", "dense", "sparse", "subspace"))
    if method != "subspace" and guess is not None:
        raise FEMInputError(f"guess is used by method='subspace' only (method={method!r}).")
    if n_modes is not None:
        if not isinstance(n_modes, (int, np.integer)) or isinstance(n_modes, (bool, np.bool_)) or not 1 <= n_modes <= n:
            raise FEMInputError(f"n_modes must be an integer in 1..{n} (number of free DOFs), got {n_modes!r}.")
        n_modes = int(n_modes)
    if method == "auto":
        method = "dense" if (n <= DENSE_LIMIT or n_modes is None or n_modes > n // 4) else "sparse"
    if method in ("sparse", "subspace") and (n_modes is None or n_modes >= n - 1):
        raise FEMInputError(
            f"method={method!r} needs n_modes < {n - 1} (got {n_modes!r}); use method='dense' for all modes."
        )
    bounds, iterations, block = None, 0, None
    with blas_threads(1 if n <= SINGLE_THREAD_LIMIT else 1 << 16):
        if method == "dense":
            lam, P = _dense_modes(system.stiffness_dense, system.mass_dense, n_modes)
        elif method == "subspace":
            assert n_modes is not None  # checked above
            lam, P, bounds, iterations, block = subspace_modes(system.stiffness, system.mass, n_modes, factor=system.stiffness_factor,
                                                       guess=guess, rtol=rtol)
        else:
            assert n_modes is not None  # checked above: the sparse method needs n_modes
            sigma = None if sigma_rad2_s2 is None else finite(sigma_rad2_s2, "sigma_rad2_s2", "rad²/s²")
            lam, P = _sparse_modes(system, int(n_modes), sigma)
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(P))):
        raise FEMError(
            f"the {method} eigen-solution returned non-finite modes (ω² range {np.nanmin(lam):g} .. "
            f"{np.nanmax(lam):g} rad²/s²): K and M are too ill-scaled for float64; check the model's inputs "
            "for extreme values."
        )
    # deterministic sign: largest component positive
    k = np.argmax(np.abs(P), axis=0)
    P = P * np.sign(P[k, np.arange(P.shape[1])])
    omega = np.sqrt(np.clip(lam, 0.0, None))
    P.flags.writeable = False
    lam.flags.writeable = False
    full = system.expand(P)
    full.flags.writeable = False
    return ModalResult(
        eigenvalues_rad2_s2=lam,
        omega_rad_s=omega,
        frequencies_hz=omega / (2.0 * np.pi),
        modes_reduced=P,
        modes_full=full,
        system=system,
        method=method,
        error_bounds=bounds,
        iterations=iterations,
        ritz_block=block,
    )
