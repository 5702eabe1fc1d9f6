"""Newmark-β on the full reduced system (one factorisation of K_eff).

``newmark_constants`` are the usual integration constants
a0 = 1/(β dt_s²), a1 = γ/(β dt_s), a2 = 1/(β dt_s), a3 = 1/(2β) − 1,
a4 = γ/β − 1, a5 = dt_s (γ/(2β) − 1) (dt_s in s).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeAlias

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import dpbtrs
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ._types import BoolArray, CompressedMatrix, FloatArray, IntArray, SparseMatrix, sparse_dot
from .damping import RayleighDamping
from .errors import FEMError, FEMInputError
from .system import AssembledSystem

__all__ = ["newmark_constants", "newmark_full"]

#: Reduced (u, v, a) state: displacement (m, rad), velocity (/s) and acceleration (/s²).
_State: TypeAlias = tuple[FloatArray, FloatArray, FloatArray]
#: Permuted reduced (M, K, C) matrices (kg, N/m, N s/m and their rotational counterparts).
_Matrices: TypeAlias = tuple[SparseMatrix, SparseMatrix, SparseMatrix]


def newmark_constants(dt_s: float, gamma: float, beta: float) -> tuple[float, ...]:
    """Newmark constants (a0..a5) for step dt_s (s) and parameters γ, β."""
    a0 = 1.0 / (beta * dt_s * dt_s)
    a1 = gamma / (beta * dt_s)
    a2 = 1.0 / (beta * dt_s)
    a3 = 1.0 / (2.0 * beta) - 1.0
    a4 = gamma / beta - 1.0
    a5 = dt_s * (gamma / (2.0 * beta) - 1.0)
    return a0, a1, a2, a3, a4, a5


def _banded_cholesky(A: CompressedMatrix) -> tuple[IntArray, int, FloatArray]:
    """RCM permutation, band width and upper banded Cholesky factor of SPD ``A``."""
    Ac = sp.csr_matrix(A)
    perm = reverse_cuthill_mckee(Ac, symmetric_mode=True).astype(np.intp)
    Ap = Ac[perm][:, perm].tocoo()
    up = Ap.row <= Ap.col
    r, c, v = Ap.row[up], Ap.col[up], Ap.data[up]
    bw = int((c - r).max()) if r.size else 0
    ab = np.zeros((bw + 1, Ac.shape[0]))
    np.add.at(ab, (bw + r - c, c), v)
    try:
        cb = sla.cholesky_banded(ab, lower=False, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise FEMError(f"effective stiffness is not positive definite ({exc}).") from None
    return perm, bw, cb


def newmark_full(
    system: AssembledSystem,
    damping: RayleighDamping,
    F: FloatArray,
    G: FloatArray,
    q0: FloatArray,
    v0: FloatArray,
    dt_s: float,
    gamma: float,
    beta: float,
    S: FloatArray,
    record_energy: bool,
    solver: str,
) -> tuple[FloatArray, FloatArray | None]:
    """Newmark-β on the full reduced system; one factorisation of K_eff.

    ``"dense"``: Cholesky, update matrices pre-multiplied by K_eff⁻¹.
    ``"banded"``: RCM-permuted banded Cholesky (LAPACK dpbtrs per step).
    ``"sparse"``: SuperLU.  For the banded/sparse solvers the step uses the
    equivalent three-level form of Newmark's method (Hughes, *The Finite
    Element Method*, §9.1) unless energies are recorded::

        A1 u_{n+1} = −B1 u_n − B2 u_{n−1} + β f_{n+1} + (½ − 2β + γ) f_n + (½ + β − γ) f_{n−1}
        A1 = M/dt_s² + γC/dt_s + βK,  B1 = −2M/dt_s² + (1 − 2γ)C/dt_s + (½ − 2β + γ)K,
        B2 = M/dt_s² − (1 − γ)C/dt_s + (½ + β − γ)K,

    started with one step of the (u, v, a) form.

    Args: the system, its damping, reduced load shapes ``F`` (n_red × n_loads) and
    sampled histories ``G`` (n_loads × n_t, N), initial reduced displacement ``q0`` and
    velocity ``v0``, step ``dt_s`` (s), Newmark γ and β, output matrix ``S``
    (n_out × n_red), whether to record the energy (J) and the solver name.

    Returns:
        Output history (n_t × n_out) and the energy history (n_t,) or ``None``.
    """
    solver = _solver_name(solver, system.n_dof)
    a = newmark_constants(dt_s, gamma, beta)
    n_t = G.shape[1]
    has_load = np.any(G != 0.0, axis=0) if G.shape[0] else np.zeros(n_t, bool)
    Y = np.empty((n_t, S.shape[0]))
    En = np.empty(n_t) if record_energy else None
    Cs = damping.matrix(system.mass, system.stiffness)
    acc = _initial_acceleration(system, Cs, F, G, q0, v0)
    u, v = q0.copy(), v0.copy()
    Y[0] = S @ u
    if En is not None:
        En[0] = _energy_j(u, v, system.mass, system.stiffness)
    if solver == "dense":
        _march_dense(system, damping, F, G, has_load, (u, v, acc), a, dt_s, gamma, S, Y, En)
        return Y, En
    perm, solve = _factorise_k_eff(system, Cs, a, solver)
    Mp, Kp, Cp = (X[perm][:, perm].tocsr() for X in (system.mass, system.stiffness, Cs))
    state = (u[perm], v[perm], acc[perm])
    if En is not None:
        _march_uva(solve, (Mp, Kp, Cp), F[perm], G, has_load, state, a, dt_s, gamma, S[:, perm], Y, En)
    elif n_t >= 2:
        _march_three_level(solve, (Mp, Kp, Cp), F[perm], G, has_load, state, a, dt_s, gamma, beta, S[:, perm], Y)
    return Y, En


def _solver_name(solver: str, n_dof: int) -> str:
    """The solver to use: ``"auto"`` resolved by the DOF count (dense up to 100 DOFs)."""
    if solver == "auto":
        solver = "dense" if n_dof <= 100 else "banded"
    if solver not in ("dense", "banded", "sparse"):
        raise FEMInputError(f"newmark_solver must be 'auto', 'dense', 'banded' or 'sparse', got {solver!r}.")
    return solver


def _initial_acceleration(
    system: AssembledSystem, Cs: SparseMatrix, F: FloatArray, G: FloatArray, q0: FloatArray, v0: FloatArray
) -> FloatArray:
    """Reduced acceleration (m/s², rad/s²) at t = 0 from M a0 = P(0) − C v0 − K q0."""
    P0 = F @ G[:, 0] if G.shape[0] else np.zeros(system.n_dof)
    acc: FloatArray = spla.splu(system.mass.tocsc()).solve(P0 - sparse_dot(Cs, v0) - sparse_dot(system.stiffness, q0))
    return acc


def _energy_j(u: FloatArray, v: FloatArray, Ms: SparseMatrix, Ks: SparseMatrix) -> float:
    """Mechanical energy ½vᵀMv + ½uᵀKu (J) of the state (u, v)."""
    return 0.5 * float(v @ sparse_dot(Ms, v)) + 0.5 * float(u @ sparse_dot(Ks, u))


def _march_dense(
    system: AssembledSystem,
    damping: RayleighDamping,
    F: FloatArray,
    G: FloatArray,
    has_load: BoolArray,
    state: _State,
    a: tuple[float, ...],
    dt_s: float,
    gamma: float,
    S: FloatArray,
    Y: FloatArray,
    En: FloatArray | None,
) -> None:
    """Steps 1..n_t−1 with dense Cholesky and pre-multiplied updates, into ``Y`` (m, rad) and ``En`` (J)."""
    a0, a1, a2, a3, a4, a5 = a
    c1, c2 = dt_s * (1.0 - gamma), dt_s * gamma
    K = system.stiffness_dense
    M = system.mass_dense
    C = damping.matrix(M, K)
    cf = sla.cho_factor(K + a0 * M + a1 * C)
    W = sla.cho_solve(cf, np.hstack([a0 * M + a1 * C, a2 * M + a4 * C, a3 * M + a5 * C]))
    KF = sla.cho_solve(cf, F) if F.shape[1] else F
    n = system.n_dof
    s = np.concatenate(state)
    su, sv, sa = s[:n], s[n : 2 * n], s[2 * n :]
    for j in range(1, G.shape[1]):
        u1 = W @ s
        if has_load[j]:
            u1 += KF @ G[:, j]
        a_new = a0 * (u1 - su) - a2 * sv - a3 * sa
        sv += c1 * sa + c2 * a_new
        sa[:] = a_new
        su[:] = u1
        Y[j] = S @ su
        if En is not None:
            En[j] = _energy_j(su, sv, system.mass, system.stiffness)


def _factorise_k_eff(
    system: AssembledSystem, Cs: SparseMatrix, a: tuple[float, ...], solver: str
) -> tuple[IntArray, Callable[[FloatArray], FloatArray]]:
    """DOF permutation and solve b ↦ K_eff⁻¹ b in it (``"banded"``: RCM + dpbtrs, ``"sparse"``: SuperLU)."""
    a0, a1 = a[0], a[1]
    Keff = (system.stiffness + a0 * system.mass + a1 * Cs).tocsr()
    solve: Callable[[FloatArray], FloatArray]
    if solver == "banded":
        perm, _, cb = _banded_cholesky(Keff)

        def solve(b: FloatArray) -> FloatArray:
            x: FloatArray = dpbtrs(cb, b, lower=0)[0]
            return x
    else:
        perm = np.arange(system.n_dof)
        lu = spla.splu(Keff.tocsc())

        def solve(b: FloatArray) -> FloatArray:
            x: FloatArray = lu.solve(b)
            return x
    return perm, solve


def _march_uva(
    solve: Callable[[FloatArray], FloatArray],
    matrices: _Matrices,
    Fp: FloatArray,
    G: FloatArray,
    has_load: BoolArray,
    state: _State,
    a: tuple[float, ...],
    dt_s: float,
    gamma: float,
    Sp: FloatArray,
    Y: FloatArray,
    En: FloatArray,
) -> None:
    """Steps 1..n_t−1 in the (u, v, a) form (permuted DOFs), into ``Y`` (m, rad) and ``En`` (J)."""
    a0, a1, a2, a3, a4, a5 = a
    c1, c2 = dt_s * (1.0 - gamma), dt_s * gamma
    Mp, Kp, Cp = matrices
    u, v, acc = state
    for j in range(1, G.shape[1]):
        rhs = sparse_dot(Mp, a0 * u + a2 * v + a3 * acc) + sparse_dot(Cp, a1 * u + a4 * v + a5 * acc)
        if has_load[j]:
            rhs += Fp @ G[:, j]
        u1 = solve(rhs)
        a_new = a0 * (u1 - u) - a2 * v - a3 * acc
        v = v + c1 * acc + c2 * a_new
        acc = a_new
        u = u1
        Y[j] = Sp @ u
        En[j] = _energy_j(u, v, Mp, Kp)


def _march_three_level(
    solve: Callable[[FloatArray], FloatArray],
    matrices: _Matrices,
    Fp: FloatArray,
    G: FloatArray,
    has_load: BoolArray,
    state: _State,
    a: tuple[float, ...],
    dt_s: float,
    gamma: float,
    beta: float,
    Sp: FloatArray,
    Y: FloatArray,
) -> None:
    """Step 1 in the (u, v, a) form, then steps 2..n_t−1 in the three-level form, into ``Y`` (m, rad)."""
    a0, a1, a2, a3, a4, a5 = a
    Mp, Kp, Cp = matrices
    u, v, acc = state
    rhs = sparse_dot(Mp, a0 * u + a2 * v + a3 * acc) + sparse_dot(Cp, a1 * u + a4 * v + a5 * acc)
    if has_load[1]:
        rhs += Fp @ G[:, 1]
    u_prev, u = u, solve(rhs)
    Y[1] = Sp @ u
    B1, B2, Gc, load_on = _three_level_operators(matrices, G, dt_s, gamma, beta)
    for j in range(2, G.shape[1]):
        rhs = sparse_dot(B1, u) + sparse_dot(B2, u_prev)
        if G.shape[0] and load_on[j - 2]:
            rhs += Fp @ Gc[:, j - 2]
        u_prev, u = u, solve(rhs)
        Y[j] = Sp @ u


def _three_level_operators(
    matrices: _Matrices, G: FloatArray, dt_s: float, gamma: float, beta: float
) -> tuple[SparseMatrix, SparseMatrix, FloatArray, BoolArray]:
    """−B1/β, −B2/β (so that K_eff = A1/β is the factor) and the combined loads (N) of the three-level form."""
    Mp, Kp, Cp = matrices
    idt2 = 1.0 / (dt_s * dt_s)
    cB1, cB2 = 0.5 - 2.0 * beta + gamma, 0.5 + beta - gamma
    scale = -1.0 / beta
    B1 = (scale * ((-2.0 * idt2) * Mp + ((1.0 - 2.0 * gamma) / dt_s) * Cp + cB1 * Kp)).tocsr()
    B2 = (scale * (idt2 * Mp - ((1.0 - gamma) / dt_s) * Cp + cB2 * Kp)).tocsr()
    if G.shape[0]:
        Gc = (G[:, 2:] + (cB1 / beta) * G[:, 1:-1] + (cB2 / beta) * G[:, :-2])
        load_on = np.any(Gc != 0.0, axis=0)
    else:
        Gc, load_on = np.zeros((0, max(G.shape[1] - 2, 0))), np.zeros(max(G.shape[1] - 2, 0), bool)
    return B1, B2, Gc, load_on
