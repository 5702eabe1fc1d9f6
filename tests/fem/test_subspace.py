"""fem.subspace: warm-started subspace iteration against analytic eigenvalues and
scipy.linalg.eigh, its error bound checked to hold, warm starts, clusters and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from cmrobot import fem
from cmrobot.fem.subspace import DEFAULT_RTOL, block_size, subspace_modes

EPS = np.finfo(float).eps


def chain(n: int, k_n_per_m: float = 1.0e4, m_kg: float = 2.0) -> tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray]:
    """A fixed-free chain of n equal masses and springs, and its exact ω² [rad²/s²]:
    ω_j = 2 sqrt(k/m) sin((2j − 1) π / (2 (2n + 1))), j = 1..n."""
    main = np.full(n, 2.0 * k_n_per_m)
    main[-1] = k_n_per_m
    K = sp.diags([main, np.full(n - 1, -k_n_per_m), np.full(n - 1, -k_n_per_m)], [0, -1, 1], format="csr")
    M = sp.identity(n, format="csr") * m_kg
    j = np.arange(1, n + 1)
    omega = 2.0 * np.sqrt(k_n_per_m / m_kg) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1)))
    return K, M, omega**2


def random_pencil(n: int, seed: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """A sparse SPD pencil: K a banded diagonally dominant matrix, M a positive diagonal plus a small band."""
    rng = np.random.default_rng(seed)
    B = sp.random(n, n, density=0.05, random_state=rng, format="csr")
    K = B @ B.T + sp.diags(rng.uniform(0.5, 2.0, n))
    C = sp.random(n, n, density=0.02, random_state=rng, format="csr") * 0.1
    M = C @ C.T + sp.diags(rng.uniform(1.0, 3.0, n))
    return sp.csr_matrix(K), sp.csr_matrix(M)


def reference(K, M, n: int) -> np.ndarray:
    """Lowest n eigenvalues from the dense inverted pencil (M, K) (a few ε relative for the low modes)."""
    mu = sla.eigh(M.toarray(), K.toarray(), eigvals_only=True)
    return np.sort(1.0 / mu)[:n]


def test_chain_matches_the_analytic_frequencies():
    K, M, exact = chain(80)
    lam, modes, bounds, iterations, _ = subspace_modes(K, M, 6)
    # the chain's ω² come in a closed form; the computed ones carry the round-off of the
    # pencil (condition λ_max/λ_1 ~ 1e4 here, so ~1e4 ε) plus the iteration's bound
    assert np.all(np.abs(lam / exact[:6] - 1.0) <= bounds + 1e4 * EPS)
    assert np.all(bounds <= DEFAULT_RTOL) and iterations > 1
    assert np.allclose(modes.T @ (M @ modes), np.eye(6), atol=1e-10)  # unit modal mass


@pytest.mark.parametrize("seed", range(5))
def test_random_pencils_agree_with_eigh_within_the_bound(seed):
    K, M = random_pencil(150, seed)
    n = 8
    lam, modes, bounds, _, _ = subspace_modes(K, M, n)
    ref = reference(K, M, n)
    # the bound is on the distance to the exact eigenvalue of these matrices; eigh's own
    # error on the inverted pencil is a few hundred ε for these conditionings
    assert np.all(np.abs(lam / ref - 1.0) <= bounds + 500 * EPS)
    # the residual of every returned pair is small in the sense of the bound (independent check)
    r = K @ modes - (M @ modes) * lam
    assert np.linalg.norm(r, axis=0).max() <= 1e-5 * np.linalg.norm(K @ modes, axis=0).max()


def test_warm_start_from_a_nearby_pencil_takes_fewer_steps_and_gives_the_cold_answer():
    K, M = random_pencil(200, 11)
    rng = np.random.default_rng(3)
    D = sp.diags(1.0 + 1e-3 * rng.standard_normal(K.shape[0]))
    K2 = sp.csr_matrix(D @ K @ D)  # a nearby system (the next pose of a sweep)
    _, near_modes, _, _, near_block = subspace_modes(K, M, 10)
    cold = subspace_modes(K2, M, 10)
    warm = subspace_modes(K2, M, 10, guess=near_modes)
    warmer = subspace_modes(K2, M, 10, guess=near_block)  # the whole Ritz block: its guard vectors too
    assert warmer[3] <= warm[3] < cold[3]
    ref = reference(K2, M, 10)
    for lam, _, bounds, _, _ in (cold, warm, warmer):
        assert np.all(np.abs(lam / ref - 1.0) <= bounds + 500 * EPS)


def test_double_eigenvalues_converge_on_the_residual_bound():
    K1, M1, exact = chain(40)
    K, M = sp.block_diag([K1, K1], format="csr"), sp.block_diag([M1, M1], format="csr")  # every ω² twice
    lam, _, bounds, _, _ = subspace_modes(K, M, 6)
    assert np.all(np.abs(lam / np.repeat(exact[:3], 2) - 1.0) <= bounds + 1e4 * EPS)


def test_same_inputs_give_the_same_bits():
    K, M = random_pencil(120, 4)
    a, b = subspace_modes(K, M, 5), subspace_modes(K, M, 5)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_modal_analysis_subspace_matches_sparse_on_a_frame(make_frame):
    frame, _ = make_frame()
    system = frame.assemble()
    sparse = fem.modal_analysis(system, 6, method="sparse", sigma_rad2_s2=0.0)
    sub = fem.modal_analysis(system, 6, method="subspace")
    assert sub.method == "subspace" and sub.iterations > 0
    dense = fem.modal_analysis(system, method="dense").eigenvalues_rad2_s2[:6]
    assert np.all(np.abs(sub.eigenvalues_rad2_s2 / dense - 1.0) <= sub.error_bounds + 1e-12)  # dense's own ~1e3 ε
    # mode shapes: the same up to sign (deterministic sign rule) where the modes are well separated
    overlap = np.abs(np.einsum("ij,ij->j", sub.modes_reduced, system.mass @ sparse.modes_reduced))
    assert np.allclose(overlap, 1.0, atol=1e-5)


def test_bad_input_names_the_value():
    K, M, _ = chain(20)
    with pytest.raises(fem.FEMInputError, match="n_modes"):
        subspace_modes(K, M, 19)
    with pytest.raises(fem.FEMInputError, match="guess"):
        subspace_modes(K, M, 3, guess=np.ones((7, 2)))
    with pytest.raises(fem.FEMInputError, match="rtol"):
        subspace_modes(K, M, 3, rtol=0.5)
    with pytest.raises(fem.FEMError, match="did not converge"):
        subspace_modes(K, M, 3, max_iterations=1)
    with pytest.raises(fem.FEMError, match="singular|positive definite"):
        subspace_modes(sp.csr_matrix((20, 20)), M, 3)


def test_an_extrapolated_guess_along_a_path_takes_fewer_steps_and_gives_the_same_modes():
    """Pencils K(t) = D(t) K D(t) at equal steps of t (a sweep's path): the guess 2 X_k - X_(k-1)
    from the last two Ritz blocks starts closer than X_k alone (an error of second order in the
    step), the cubic from the last four closer still, whatever the signs of the older blocks'
    columns; the modes are the same within the bounds."""
    K, M = random_pencil(200, 5)
    rng = np.random.default_rng(8)
    drift = 1e-3 * rng.standard_normal(K.shape[0])

    def at(t: float) -> sp.csr_matrix:
        D = sp.diags(1.0 + t * drift + 0.3 * (t * drift) ** 2)
        return sp.csr_matrix(D @ K @ D)

    n = 10
    blocks = [subspace_modes(at(0.0), M, n)[4]]
    for t in (1.0, 2.0, 3.0):
        blocks.insert(0, subspace_modes(at(t), M, n, guess=blocks[0])[4])  # newest first
    plain = subspace_modes(at(4.0), M, n, guess=blocks[0])
    linear = fem.extrapolated_guess(blocks[:2])
    assert np.array_equal(linear, 2.0 * blocks[0] - blocks[1] * np.sign(np.einsum("ij,ij->j", blocks[0], blocks[1])))
    cubic = fem.extrapolated_guess(blocks)
    flipped = [blocks[0], *(b * np.where(np.arange(b.shape[1]) % 2 == k % 2, -1.0, 1.0) for k, b in enumerate(blocks[1:]))]
    assert np.array_equal(fem.extrapolated_guess(flipped), cubic)  # Ritz vectors' signs are arbitrary
    from_two, from_four = subspace_modes(at(4.0), M, n, guess=linear), subspace_modes(at(4.0), M, n, guess=cubic)
    assert from_four[3] < from_two[3] < plain[3]
    ref = reference(at(4.0), M, n)
    for lam, _, bounds, _, _ in (plain, from_two, from_four):
        assert np.all(np.abs(lam / ref - 1.0) <= bounds + 500 * EPS)
    # one block, or older ones of another shape (more modes were asked at the last system): the newest alone
    assert np.array_equal(fem.extrapolated_guess(blocks[:1]), blocks[0])
    assert np.array_equal(fem.extrapolated_guess([blocks[0], blocks[1][:, :-1], blocks[2]]), blocks[0])
    with pytest.raises(fem.FEMInputError, match="at least one"):
        fem.extrapolated_guess([])


def test_the_extrapolated_guess_continues_a_cubic_exactly():
    """Blocks that follow a cubic in the step (columns that keep their signs) are continued to the
    next step to round-off: the binomial weights 4, -6, 4, -1 are the cubic through four points."""
    rng = np.random.default_rng(3)
    A, B, C, D = (rng.standard_normal((30, 5)) for _ in range(4))
    A += 10.0  # every block's columns agree in sign with the newest's

    def at(s: float) -> np.ndarray:
        return A + s * B + s**2 * C + 0.1 * s**3 * D

    blocks = [at(s) for s in (0.3, 0.2, 0.1, 0.0, -0.1)]  # newest first, one step of 0.1 apart; the fifth unused
    np.testing.assert_allclose(fem.extrapolated_guess(blocks), at(0.4), rtol=0, atol=1e-12)  # ~15 x ε x |A|: the weights' sum of |.|


def test_a_full_guess_with_dependent_columns_is_orthonormalised_and_converges():
    """A guess of a whole block is used as it is (a nearby system's Ritz block is independent);
    one whose columns are dependent is orthonormalised after all and gives the cold answer."""
    K, M = random_pencil(150, 2)
    n = 6
    p = fem.subspace.block_size(n, K.shape[0])
    _, modes, _, _, _ = subspace_modes(K, M, n)
    dependent = np.hstack([modes] * (-(-p // n)))[:, :p]  # every mode repeated: rank n < p
    lam, _, bounds, _, _ = subspace_modes(K, M, n, guess=dependent)
    assert np.all(np.abs(lam / reference(K, M, n) - 1.0) <= bounds + 500 * EPS)


class _CountingFactor:
    """A factor of K that counts the right-hand sides it solves."""

    def __init__(self, K):
        self.lu = spla.splu(sp.csc_matrix(K))
        self.columns = 0

    def solve(self, b):
        self.columns += 1 if b.ndim == 1 else b.shape[1]
        return self.lu.solve(b)


def test_a_step_solves_the_other_columns_only_when_it_has_not_converged():
    """The bounds need K⁻¹ s of the wanted and guard vectors only: a run of k steps solves the
    block once to start, then n + 1 columns a step and the other p − n − 1 at the k − 1 steps
    that did not converge (before: p columns a step); the answer within the bound of the dense one."""
    K, M = random_pencil(200, 11)
    n, p = 10, block_size(10, 200)
    for guess in (None, subspace_modes(K, M, n)[4]):
        factor = _CountingFactor(K)
        lam, _, bounds, steps, _ = subspace_modes(K, M, n, factor=factor, guess=guess)
        assert factor.columns == p + steps * (n + 1) + (steps - 1) * (p - n - 1)
        np.testing.assert_array_less(np.abs(lam / reference(K, M, n) - 1.0), bounds + 500 * EPS)
