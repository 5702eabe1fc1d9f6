"""Modal superposition time integration for Rayleigh-damped systems.

Each mass-normalised mode is a unit-mass oscillator ``q̈ + c q̇ + ω² q = p(t)``
with ``c = α + β ω²``.  Its one-step map ``x_{n+1} = E x_n + G0 p_n + G1 p_{n+1}``
(x = (q, q̇)) is either exact for a piecewise-linear p (matrix exponential of
the balanced augmented 4×4 system, Van Loan) or the Newmark-β recurrence.
The map is evaluated over all steps with ``scipy.signal.lfilter`` (a
2nd-order IIR filter with initial state), so the work is O(modes × steps)
in compiled code.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ._types import FloatArray, sparse_dot
from .damping import RayleighDamping
from .errors import FEMInputError
from .newmark import newmark_constants
from .system import AssembledSystem

if TYPE_CHECKING:  # pragma: no cover - a type only (modal imports the system, not this module)
    from .modal import ModalResult

__all__ = ["modal_response", "modal_step_matrices"]


def _expm_stack(A: FloatArray) -> FloatArray:
    """exp(A) of a stack of small matrices (m, k, k).

    Scaling and squaring with a degree-18 Taylor polynomial (‖A/2^s‖₁ ≤ 1/4,
    truncation error < 1e-27), evaluated with ``einsum`` so that no
    multi-threaded BLAS call is made for tiny matrices (OpenBLAS threading
    made ``scipy.linalg.expm`` on (360, 4, 4) stacks erratic, 3–140 ms).
    """
    m, k, _ = A.shape
    norm = np.abs(A).sum(axis=1).max(axis=1)
    s = np.ceil(np.log2(np.maximum(norm, 1e-300) / 0.25)).clip(0, None).astype(int)
    X = A / np.ldexp(1.0, s)[:, None, None]
    eye = np.broadcast_to(np.eye(k), A.shape)
    E: FloatArray = eye.copy()
    for j in range(18, 0, -1):
        E = eye + np.einsum("mij,mjk->mik", X, E) / j
    for r in range(int(s.max()) if m else 0):
        sel = s > r
        Es = E[sel]
        E[sel] = np.einsum("mij,mjk->mik", Es, Es)
    return E


#: Underdamped modes with ``omega_d dt >= CLOSED_FORM_MIN_PHASE`` and ``omega_d >= CLOSED_FORM_MIN_RATIO omega`` take
#: the closed form (:func:`_underdamped_maps`): its imaginary parts lose ~eps / (omega_d dt) (<= 1e-14 here) and
#: omega_d = sqrt(omega^2 - sigma^2) ~eps (omega / omega_d)^2 (<= 3e-14); the others the Taylor exponential.
CLOSED_FORM_MIN_PHASE = 1e-2
CLOSED_FORM_MIN_RATIO = 0.1


def _phi12(z: npt.NDArray[np.complex128]) -> tuple[npt.NDArray[np.complex128], npt.NDArray[np.complex128]]:
    """``phi1(z) = (e^z - 1) / z`` and ``phi2(z) = (e^z - 1 - z) / z^2`` of complex z: where |z| < 1
    ``phi2`` by its Taylor series (degree 17, truncation < |z|^18 / 20! < 1e-18) and ``phi1 = 1 + z phi2``,
    elsewhere ``phi1 = expm1(z) / z`` and ``phi2 = (phi1 - 1) / z`` (no cancellation there)."""
    small = np.abs(z) < 1.0
    zs = np.where(small, z, 0.0)
    series = np.ones_like(z)
    for j in range(17, 0, -1):  # Horner on sum_j z^j / (j + 2)! = (1 + z/3 (1 + z/4 (...))) / 2
        series = series * zs / (j + 2) + 1.0
    zl = np.where(small, 1.0, z)
    phi1 = np.where(small, 1.0 + 0.5 * zs * series, np.expm1(zl) / zl)
    return phi1, np.where(small, 0.5 * series, (phi1 - 1.0) / zl)


def _underdamped_maps(k: FloatArray, c: FloatArray, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The exact one-step maps of underdamped oscillators in closed form. With ``A = [[0, 1], [-k, -c]]``,
    eigenvalues ``lambda = -sigma +- i omega_d`` and ``z = lambda dt``, any ``f(A dt)`` is
    ``(Im f(z) A dt - Im(f(z) conj(z)) I) / (omega_d dt)``: ``E = exp(A dt)``, and for a load linear
    over the step ``G1 = dt phi2(A dt) b``, ``G0 = dt (phi1 - phi2)(A dt) b`` (``b = (0, 1)``)."""
    sigma = 0.5 * c
    wd = np.sqrt(k - sigma**2)
    z = (-sigma + 1j * wd) * dt
    ez = np.exp(z)
    phi1, phi2 = _phi12(z)
    m = k.size
    E = np.empty((m, 2, 2))
    E[:, 0, 0] = ez.real + sigma * ez.imag / wd
    E[:, 0, 1] = ez.imag / wd
    E[:, 1, 0] = -k * ez.imag / wd
    E[:, 1, 1] = ez.real - sigma * ez.imag / wd

    def on_b(f: npt.NDArray[np.complex128]) -> FloatArray:  # dt f(A dt) b
        out: FloatArray = dt * np.stack([f.imag / wd, f.real - sigma * f.imag / wd], axis=1)
        return out

    G1 = on_b(phi2)
    return E, on_b(phi1) - G1, G1


def _augmented_maps(k: FloatArray, c: FloatArray, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The exact one-step maps of any oscillators (rigid, overdamped, near-critical or slow ones
    included) from the exponential of the augmented 4 x 4 system (Van Loan)."""
    m = k.size
    # Augmented state (q, q̇, p, ṗ) with ṗ = (p1 - p0)/dt constant (Van Loan).  Balanced by the
    # similarity S = diag(w, 1, 1/w, 1/w²), w = max(ω, 1/dt), so that ‖S A S⁻¹ dt‖ ~ ω dt + c dt
    # instead of ω² dt (fewer squarings, round-off ~ε·ω·dt).
    w = np.maximum(np.sqrt(k), 1.0 / dt)
    A = np.zeros((m, 4, 4))
    A[:, 0, 1] = w
    A[:, 1, 0] = -k / w
    A[:, 1, 1] = -c
    A[:, 1, 2] = w
    A[:, 2, 3] = w
    Xs = _expm_stack(A * dt)
    sc = np.stack([w, np.ones(m), 1.0 / w, 1.0 / w**2], axis=1)  # S diagonal
    X = Xs * sc[:, None, :] / sc[:, :, None]  # exp(A dt) = S⁻¹ exp(S A S⁻¹ dt) S
    E = X[:, :2, :2].copy()
    phi1 = X[:, :2, 2]
    phi2 = X[:, :2, 3]
    return E, phi1 - phi2 / dt, phi2 / dt


def modal_step_matrices(
    omega2_rad2_s2: npt.ArrayLike,
    c_per_s: npt.ArrayLike,
    dt_s: float,
    kind: str = "exact",
    gamma: float = 0.5,
    beta: float = 0.25,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One-step maps of unit-mass oscillators ``q̈ + c q̇ + ω² q = p(t)``.

    ``x_{n+1} = E x_n + G0 p_n + G1 p_{n+1}`` with ``x = (q, q̇)``.

    Args:
        omega2_rad2_s2: ω² per mode (rad²/s²), shape (m,).
        c_per_s: Modal damping c = 2ζω per mode (1/s), shape (m,).
        dt_s: Step (s).
        kind: ``"exact"`` (piecewise-linear load integrated exactly) or
            ``"newmark"`` (Newmark-β recurrence).
        gamma: Newmark γ.
        beta: Newmark β.

    Returns:
        ``E`` (m, 2, 2), ``G0`` (m, 2), ``G1`` (m, 2).
    """
    k = np.asarray(omega2_rad2_s2, float)
    c = np.asarray(c_per_s, float)
    m = k.size
    dt = float(dt_s)
    if kind == "exact":
        E = np.empty((m, 2, 2))
        G0, G1 = np.empty((m, 2)), np.empty((m, 2))
        wd2 = k - 0.25 * c**2
        closed = (wd2 >= CLOSED_FORM_MIN_RATIO**2 * k) & (np.sqrt(np.maximum(wd2, 0.0)) * dt >= CLOSED_FORM_MIN_PHASE)
        if closed.any():
            E[closed], G0[closed], G1[closed] = _underdamped_maps(k[closed], c[closed], dt)
        if not closed.all():
            rest = ~closed
            E[rest], G0[rest], G1[rest] = _augmented_maps(k[rest], c[rest], dt)
        return E, G0, G1
    if kind != "newmark":
        raise FEMInputError(f"kind must be 'exact' or 'newmark', got {kind!r}.")
    a0, a1, a2, a3, a4, a5 = newmark_constants(dt, gamma, beta)
    keff = k + a0 + a1 * c

    def step(u: FloatArray, v: FloatArray, p0: FloatArray, p1: FloatArray) -> FloatArray:
        acc = p0 - c * v - k * u
        u1 = (p1 + (a0 + a1 * c) * u + (a2 + a4 * c) * v + (a3 + a5 * c) * acc) / keff
        acc1 = a0 * (u1 - u) - a2 * v - a3 * acc
        v1 = v + dt * ((1.0 - gamma) * acc + gamma * acc1)
        x1: FloatArray = np.stack([u1, v1], axis=-1)
        return x1

    one, zero = np.ones(m), np.zeros(m)
    E = np.stack([step(one, zero, zero, zero), step(zero, one, zero, zero)], axis=-1)
    return E, step(zero, zero, one, zero), step(zero, zero, zero, one)


def _filter_coefficients(E: FloatArray, H: FloatArray, d: float, comp: int) -> tuple[FloatArray, FloatArray]:
    """IIR (b, a) of y_n = x_n[comp] for w_{n+1} = E w_n + H p_n, y = c w + d p."""
    tau = E[0, 0] + E[1, 1]
    delta = E[0, 0] * E[1, 1] - E[0, 1] * E[1, 0]
    if comp == 0:
        n1, n0 = H[0], E[0, 1] * H[1] - E[1, 1] * H[0]
    else:
        n1, n0 = H[1], E[1, 0] * H[0] - E[0, 0] * H[1]
    b = np.array([d, n1 - d * tau, n0 + d * delta])
    a = np.array([1.0, -tau, delta])
    return b, a


def _modal_histories(
    E: FloatArray, G0: FloatArray, G1: FloatArray, x0: FloatArray, P: FloatArray, comp: int, i: int
) -> FloatArray:
    """History of component ``comp`` (0: q, 1: q̇) of mode i for modal load row P."""
    Ei, g0, g1 = E[i], G0[i], G1[i]
    H = Ei @ g1 + g0
    b, a = _filter_coefficients(Ei, H, float(g1[comp]), comp)
    w0 = x0[i] - g1 * P[0]
    y0 = w0[comp]
    y1 = (Ei @ w0)[comp]
    zi = np.array([y0, y1 - (Ei[0, 0] + Ei[1, 1]) * y0])
    import scipy.signal as ss  # here, not at import: scipy.signal costs ~0.7 s to import

    y: FloatArray = ss.lfilter(b, a, P, zi=zi)[0]
    return y


def modal_response(
    system: AssembledSystem,
    modal: ModalResult,
    m: int,
    damping: RayleighDamping,
    F: FloatArray,
    G: FloatArray,
    q0: FloatArray,
    v0: FloatArray,
    dt_s: float,
    method: str,
    gamma: float,
    beta: float,
    S: FloatArray,
    record_energy: bool,
) -> tuple[FloatArray, FloatArray | None]:
    """Output history (n_t × n_out) and optional modal energy of the lowest ``m`` modes.

    Args: reduced load shapes ``F`` (n_red × n_loads) and sampled histories
    ``G`` (n_loads × n_t, N), initial reduced displacement/velocity, time step
    ``dt_s`` (s), ``method`` ("modal-exact" | "modal-newmark"), output matrix
    ``S`` (n_out × n_red).
    """
    Phi = np.asarray(modal.modes_reduced[:, :m])
    k = np.clip(modal.eigenvalues_rad2_s2[:m], 0.0, None)
    c = damping.alpha_per_s + damping.beta_s * k
    E, G0, G1 = modal_step_matrices(k, c, dt_s, "exact" if method == "modal-exact" else "newmark", gamma, beta)
    Mq0 = sparse_dot(system.mass, q0)
    Mv0 = sparse_dot(system.mass, v0)
    x0 = np.column_stack([Phi.T @ Mq0, Phi.T @ Mv0])
    Pm = Phi.T @ F  # (m, n_loads)
    Co = S @ Phi  # (n_out, m)
    n_t = G.shape[1]
    YT = np.zeros((S.shape[0], n_t))
    En = np.zeros(n_t) if record_energy else None
    chunk = 64
    for s0 in range(0, m, chunk):
        s1 = min(m, s0 + chunk)
        Pc = Pm[s0:s1] @ G if G.shape[0] else np.zeros((s1 - s0, n_t))
        Q = np.empty((s1 - s0, n_t))
        for r, i in enumerate(range(s0, s1)):
            Q[r] = _modal_histories(E, G0, G1, x0, Pc[r], 0, i)
            if En is not None:
                qd = _modal_histories(E, G0, G1, x0, Pc[r], 1, i)
                En += 0.5 * (qd * qd + k[i] * Q[r] * Q[r])
        YT += Co[:, s0:s1] @ Q
    Y = np.ascontiguousarray(YT.T)
    return Y, En
