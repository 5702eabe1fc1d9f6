"""Lowest modes of ``K φ = λ M φ`` by inverse subspace iteration, warm-started from a guess.

A sweep over nearby geometries (the poses of a workspace map) asks for the lowest modes of
many systems whose modes barely differ. Started from the previous system's modes, inverse
subspace iteration with Rayleigh–Ritz (Bathe's subspace iteration) converges in a few
steps, each one multi-right-hand-side solve with the system's cached factorisation of K
(:attr:`AssembledSystem.stiffness_factor`, which the static solves share), one sparse
product with M and an eigen-solution of the small projected pencil -- instead of a cold Lanczos
(ARPACK) run per system.

The block holds ``p = max(⌈5 n / 2⌉, n + 8)`` vectors (at most the DOFs): the guess's columns,
then columns of a fixed pseudo-random matrix (:data:`START_VECTOR_SEED`), so the same
system and guess give the same modes, bit for bit, in any process. A step's cost is mostly
fixed (Python calls and one multi-right-hand-side solve), while each step divides the error of
mode n by about ``(λ_n / λ_{p+1})²``: for the beam models of the maps (333 DOFs, 16 modes) a
warm start takes 5.1 steps with 2 n vectors and 3.2 with 5 n / 2 (3.1 with 3 n, whose steps
cost more), measured. Each step:
``Z = K⁻¹ M X``; the projected pencil on span(Z) is solved inverted, ``(ZᵀMZ) w =
μ (ZᵀKZ) w`` (``ZᵀKZ = Zᵀ M X``, no product with K) with ``μ = 1/λ`` (as :func:`fem.modal._dense_modes`, so that the low modes
carry a relative error of a few ε rather than ε λ_max/λ_i); ``X = Q W``.

Stopping rule (a bound, not a change between steps). For the inverted pencil ``M x = μ K x``
with ``xᵀ K x = 1`` and Rayleigh quotient μ, the residual ``s = M x − μ K x`` measured in the
``K⁻¹`` norm, ``η = ‖s‖_{K⁻¹}``, is the residual of the symmetric standard problem
``K^-½ M K^-½ z = μ z`` at ``z = K^½ x`` (‖z‖ = 1), so

* some eigenvalue lies within η of μ (Krylov–Weinstein), and
* within η²/δ (Kato–Temple), δ being the distance from μ to the rest of the spectrum.

``K⁻¹ s = K⁻¹ M x − μ x`` is what the next step computes anyway, so η costs no extra solve
(its columns of the wanted and guard vectors are solved first, the others only if the step has not
converged),
and ``K x = K Z w = (M X_prev) w`` no product with K.
δ is bounded below from the block's own Ritz values: for mode i, the distance to every other
Ritz value of the wanted modes and one guard mode (index n), each less its own
Krylov–Weinstein radius (which holds the true eigenvalue it approximates). The relative
eigenvalue error bound of mode i is therefore ``min(η_i, η_i²/δ_i) / μ_i`` (the relative
error of λ_i = 1/μ_i is the same to first order), and the iteration stops when it is below
``rtol`` for every wanted mode. The bound assumes what every iterative eigen-solver does,
that the block has not missed an eigenvalue among the lowest n + 1 (a warm start from the
modes of a nearby system and the pseudo-random columns make a missed mode as unlikely as it
is for ARPACK's start vector); the natural frequency's relative error is half the bound.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._types import FloatArray, SparseMatrix, sparse_dot
from .errors import FEMError, FEMInputError

__all__ = ["DEFAULT_MAX_ITERATIONS", "DEFAULT_RTOL", "EXTRAPOLATION_BLOCKS", "START_VECTOR_SEED", "block_size", "extrapolated_guess", "subspace_modes"]

#: Default bound on the relative eigenvalue error (λ = ω²) of every returned mode: 1e-12 leaves
#: the frequencies within 5e-13 of the exact ones, four orders below the 1e-8 the maps promise
#: against the shift-invert Lanczos solution, while a warm start still needs only a few steps.
DEFAULT_RTOL = 1e-12
#: Steps before the solver gives up (a cold start from random columns takes tens).
DEFAULT_MAX_ITERATIONS = 300
#: Seed of the pseudo-random columns that fill the block beyond the guess.
START_VECTOR_SEED = 20240607
#: Ritz blocks of a path's last systems :func:`extrapolated_guess` uses at most (a cubic in the step:
#: 1.8-1.95 steps a pose on three rows of D's 41 x 41 grid against 2.15 from two blocks; five
#: took 1.73-1.83, six no fewer: higher degrees amplify the unconverged columns' noise).
EXTRAPOLATION_BLOCKS = 4


def block_size(n_modes: int, n_dof: int) -> int:
    """Vectors iterated for ``n_modes`` wanted modes: ``max(⌈5 n / 2⌉, n + 8)``, at most ``n_dof``."""
    return int(min(n_dof, max(-(-5 * n_modes // 2), n_modes + 8)))


def extrapolated_guess(blocks: Sequence[FloatArray]) -> FloatArray:
    """The guess for the next system of a path at about equal steps from the Ritz blocks of the
    last ones, ``blocks`` (newest first): the polynomial through the newest
    :data:`EXTRAPOLATION_BLOCKS` of the same shape, at the next step, column by column
    (``2 X_k − X_{k−1}`` from two, ``4 X_k − 6 X_{k−1} + 4 X_{k−2} − X_{k−3}`` from four: binomial
    weights; each older column signed to agree with its counterpart in ``X_k``, a Ritz vector's sign
    being arbitrary). From ``k`` blocks the error is of order ``k`` in the step, where ``X_k`` alone
    leaves one of first order (on the maps' grid rows: 3.1 steps a pose from one block, 2.15 from
    two, 1.8-1.95 from four). The newest block itself when it is the only one of its shape (the
    path's first system, or more modes asked at the last). A column that does not follow (modes that
    cross) only slows the iteration: the stopping bound does not depend on the guess.

    Raises:
        FEMInputError: ``blocks`` is empty.
    """
    if len(blocks) == 0:
        raise FEMInputError("extrapolated_guess needs at least one Ritz block (the newest first).")
    X = np.asarray(blocks[0], dtype=float)
    same = [X]
    for block in blocks[1:EXTRAPOLATION_BLOCKS]:
        if np.shape(block) != X.shape:
            break
        P = np.asarray(block, dtype=float)
        same.append(P * np.where(np.einsum("ij,ij->j", X, P) < 0.0, -1.0, 1.0))
    k = len(same)
    if k == 1:
        return X
    guess: FloatArray = k * X  # the binomial weights summed in place, newest first (each term as its own product)
    for j, P in enumerate(same[1:], start=1):
        guess += (-1) ** j * math.comb(k, j + 1) * P
    return guess


@functools.lru_cache(maxsize=32)
def _random_columns(n_dof: int, p: int) -> FloatArray:
    """The fixed pseudo-random block (read-only; cached per shape)."""
    X = np.random.default_rng(START_VECTOR_SEED).standard_normal((n_dof, p))
    X.flags.writeable = False
    return X


def _start_block(n_dof: int, p: int, guess: npt.ArrayLike | None) -> FloatArray:
    """An orthonormal basis of the guess's columns (at most p) and fixed pseudo-random
    columns up to p; a guess of p columns or more as it is (its first p columns: a Ritz
    block of a nearby system, or one extrapolated from two, is independent already and close
    to K-orthogonal, which the first step's Rayleigh–Ritz wants more than Euclidean
    orthogonality; :func:`subspace_modes` orthonormalises it after all if its columns turn out dependent)."""
    if guess is None:
        return np.linalg.qr(_random_columns(n_dof, p))[0]
    G = np.asarray(guess, dtype=float)
    if G.ndim == 1:
        G = G[:, None]
    if G.ndim != 2 or G.shape[0] != n_dof or not np.all(np.isfinite(G)):
        raise FEMInputError(f"guess must be finite modes of shape ({n_dof}, k) (reduced DOFs), got shape {G.shape}.")
    if G.shape[1] >= p:
        return np.array(G[:, :p], order="F")
    X: FloatArray = _random_columns(n_dof, p).copy()
    X[:, : G.shape[1]] = G
    return np.linalg.qr(X)[0]  # the guess's and the random columns independent


def _error_bounds(mu: FloatArray, eta: FloatArray, n: int) -> FloatArray:
    """Relative eigenvalue error bounds ``min(η, η²/δ)/μ`` of the first n Ritz values
    (descending μ), δ from the Ritz values 0..n (n: the guard) less their radii η."""
    m = min(n + 1, mu.size)
    distance = np.abs(mu[:n, None] - mu[None, :m]) - eta[None, :m]
    distance[np.arange(n), np.arange(n)] = np.inf  # not itself
    delta = distance.min(axis=1) if m > 1 else np.full(n, np.inf)
    temple = np.divide(eta[:n] ** 2, delta, out=np.full(n, np.inf), where=delta > 0)
    bounds: FloatArray = np.minimum(eta[:n], temple) / mu[:n]
    return bounds


def _csr(A: SparseMatrix) -> SparseMatrix:
    """``A`` as a CSR matrix: itself when it is one (a new scipy matrix object costs a format check)."""
    return A if isinstance(A, sp.csr_matrix) else sp.csr_matrix(A)


#: LAPACK's ``dsygvd``, typed as it is called here: ``w, v, info = dsygvd(a, b, ...)``.
_SYGVD: Callable[..., tuple[FloatArray, FloatArray, int]] = sla.lapack.dsygvd


def _ritz(Kr: FloatArray, Mr: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Ritz pairs of the projected inverted pencil ``Mr w = μ Kr w`` (``Wᵀ Kr W = I``), μ descending
    (one LAPACK call, ``sygvd``: Cholesky of Kr, the standard problem, back-substitution; called
    directly, as ``scipy.linalg.eigh(Mr, Kr)`` calls it, without that wrapper's checks of its arguments:
    ~25 µs of ~190 a call)."""
    mu, W, info = _SYGVD(0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T), uplo="L", overwrite_a=1, overwrite_b=1)
    if info != 0:  # > n: Kr not positive definite; in 1..n: no convergence (both only for a singular or indefinite K)
        raise FEMError("subspace iteration: the projected stiffness is not positive definite; K must be positive definite "
                       f"(not a mechanism; LAPACK sygvd info = {info}).")
    return mu[::-1], W[:, ::-1]


def subspace_modes(
    stiffness: SparseMatrix,
    mass: SparseMatrix,
    n_modes: int,
    *,
    factor: spla.SuperLU | None = None,
    guess: npt.ArrayLike | None = None,
    rtol: float = DEFAULT_RTOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> tuple[FloatArray, FloatArray, FloatArray, int, FloatArray]:
    """The lowest ``n_modes`` eigenpairs of the pencil (K, M), K and M symmetric positive definite.

    Args:
        stiffness, mass: K and M (sparse, n_dof x n_dof; e.g. an AssembledSystem's reduced ones).
        factor: A factorisation of K with ``solve`` (e.g. :attr:`AssembledSystem.stiffness_factor`);
            default: SuperLU of K, made here.
        n_modes: Modes wanted (1 .. n_dof − 2).
        guess: Approximate modes in reduced DOFs, (n_dof, k), e.g. a nearby system's
            ``ModalResult.modes_reduced``; any scaling.
        rtol: Bound on every returned eigenvalue's relative error (module docstring), in
            [1e-15, 1e-2].
        max_iterations: Steps before giving up (1 .. 10000).

    Returns:
        ``(eigenvalues_rad2_s2, modes, error_bounds, iterations, block)``: ascending λ
        (rad²/s²), mass-normalised modes (n_dof, n_modes), the relative eigenvalue error bound
        of each mode, the steps taken and the whole block of Ritz vectors (n_dof,
        :func:`block_size`), the best ``guess`` for a nearby system (its guard vectors
        converged too).

    Raises:
        FEMInputError: a bad ``n_modes``, ``guess``, ``rtol`` or ``max_iterations``.
        FEMError: K singular, the projected pencil not definite, or no convergence.
    """
    n_dof = int(stiffness.shape[0])
    if not isinstance(n_modes, (int, np.integer)) or isinstance(n_modes, (bool, np.bool_)) or not 1 <= n_modes <= n_dof - 2:
        raise FEMInputError(f"n_modes must be an integer in 1..{n_dof - 2} for the subspace solver, got {n_modes!r}.")
    if not (isinstance(rtol, (int, float)) and not isinstance(rtol, bool) and 1e-15 <= rtol <= 1e-2):
        raise FEMInputError(f"rtol = {rtol!r} must be a number in [1e-15, 1e-2] (relative eigenvalue error).")
    if not (isinstance(max_iterations, (int, np.integer)) and not isinstance(max_iterations, bool) and 1 <= max_iterations <= 10000):
        raise FEMInputError(f"max_iterations = {max_iterations!r} must be an integer in 1..10000.")
    n = int(n_modes)
    p = block_size(n, n_dof)
    m = n + 1  # the wanted vectors and the guard (p > n + 1: n <= n_dof - 2)
    M = _csr(mass)  # K only through its factor: K X = (M X_prev) W
    if factor is None:
        try:
            factor = spla.splu(sp.csc_matrix(stiffness), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise FEMError(f"subspace iteration: K is singular ({exc}); it must be positive definite.") from None
    lu = factor
    X = _start_block(n_dof, p, guess)
    as_given = guess is not None and np.shape(guess)[-1] >= p  # a full guess is not orthonormalised
    MXprev = sparse_dot(M, X)
    Z = lu.solve(np.asfortranarray(MXprev))
    bounds = np.full(n, np.inf)
    iteration = 0
    while iteration < int(max_iterations):
        iteration += 1
        # Rayleigh-Ritz on span(Z): K Z = M X, so Zᵀ K Z = Zᵀ (M X) needs no product with K;
        # columns scaled to unit K-norm (after the first step they are close to K-orthogonal),
        # on the projected matrices: D (Zᵀ K Z) D with D = diag(Zᵀ K Z)^-½, and W's rows by D
        MZ = sparse_dot(M, Z)
        Kr, Mr = Z.T @ MXprev, Z.T @ MZ
        scale = 1.0 / np.sqrt(np.abs(np.diagonal(Kr)))
        scales = np.outer(scale, scale)
        try:
            mu, W = _ritz(Kr * scales, Mr * scales)
        except FEMError:
            if not as_given:
                raise
            # the full guess's columns were dependent: start again from an orthonormal basis of them
            as_given, iteration = False, 0
            X = np.linalg.qr(X)[0]
            MXprev = sparse_dot(M, X)
            Z = lu.solve(np.asfortranarray(MXprev))
            continue
        if not mu[n] > 0.0:
            raise FEMError("subspace iteration: non-positive Ritz values; K must be positive definite (not a mechanism).")
        W = W * scale[:, None]
        X, MX = Z @ W, MZ @ W  # Xᵀ K X = I, Xᵀ M X = diag(μ)
        # the bounds need K⁻¹ s of the wanted and the guard vectors only: those columns of the next
        # step's K⁻¹ M X first, the others only if the step does not converge (~120 of ~250 µs saved
        # at the step that converges, ~40 µs more at the others: a second call)
        KX = MXprev @ W[:, :m]  # K X = K Z W = (M X_prev) W: no product with K (Z solved K Z = M X_prev)
        Zm = lu.solve(np.asfortranarray(MX[:, :m]))
        eta2 = np.einsum("ij,ij->j", MX[:, :m] - KX * mu[:m], Zm - X[:, :m] * mu[:m])
        eta = np.sqrt(np.clip(eta2, 0.0, None))
        bounds = _error_bounds(mu, eta, n)
        if np.all(bounds <= rtol):
            break
        Z = np.empty_like(X, order="F")  # the next step's K⁻¹ M X
        Z[:, :m] = Zm
        Z[:, m:] = lu.solve(np.asfortranarray(MX[:, m:]))
        MXprev = MX
    if not np.all(bounds <= rtol):
        raise FEMError(f"subspace iteration did not converge in {max_iterations} steps: the largest relative eigenvalue error "
                       f"bound is {float(np.max(bounds)):.3g} > rtol = {rtol:g}; give more steps or a better guess.")
    lam = 1.0 / mu[:n]
    modes = X[:, :n] / np.sqrt(mu[:n])  # xᵀ M x = μ: unit modal mass
    block = X
    block.flags.writeable = False
    return lam, modes, bounds, iteration, block
