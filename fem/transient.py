"""Linear transient analysis ``M q̈ + C q̇ + K q = Tᵀ f(t)`` with Rayleigh damping.

Methods (``method=``):

``"modal-exact"`` (default, fastest)
    Modal superposition with every mode integrated *exactly* for the
    piecewise-linear interpolation of the sampled load (state-transition
    matrices from the matrix exponential of the augmented 4×4 system per
    mode, Van Loan's construction).  With all modes and C = αM + βK this is
    the exact solution of the semi-discrete (spatially discretised) problem
    for that load; it has no time-step error.  Handles under-, critically-
    and over-damped and rigid-body modes.
``"modal-newmark"``
    Modal superposition with the Newmark-β recurrence applied to each modal
    oscillator.  Because Rayleigh damping is diagonal in the modal basis,
    this agrees with ``"newmark"`` (all modes) to round-off.
``"newmark"``
    Newmark-β on the full reduced system with one factorisation of the
    effective stiffness ``K + M/(β dt²) + γ C/(β dt)``: dense Cholesky with
    pre-multiplied update matrices (``newmark_solver="dense"``), RCM-ordered
    banded Cholesky (``"banded"``, LAPACK ``dpbtrs`` per step) or SuperLU
    (``"sparse"``); ``"auto"`` picks dense up to 100 DOFs and banded above
    (measured per step at 360 DOFs: dpbtrs 8 µs, SuperLU solve 41 µs).

Modal time histories are evaluated per mode with ``scipy.signal.lfilter``
(see :mod:`fem.modal_integration`), so the cost is O(n_modes × n_steps) in
compiled code; the full Newmark solvers are in :mod:`fem.newmark`.  Only the
requested output DOFs are stored.

Average acceleration (γ = 1/2, β = 1/4, default) is unconditionally stable
and, for an undamped system, conserves the energy ½vᵀMv + ½uᵀKu exactly
once the load is zero.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from ._threads import blas_threads
from ._types import FloatArray, sparse_dot
from ._validate import boolean, choice, finite, finite_array, integer, positive
from .damping import RayleighDamping
from .entities import DOF_NAMES, dof_code, node_dof_pairs
from .errors import FEMError, FEMInputError
from .loads import NodalLoad, StaticRelease, VectorLoad
from .modal import ModalResult, modal_analysis
from .modal_integration import modal_response, modal_step_matrices
from .newmark import newmark_full
from .system import DENSE_CHECK_LIMIT, AssembledSystem

__all__ = ["MAX_MEMORY_BYTES", "MAX_STEPS", "METHODS", "TransientResult", "modal_step_matrices", "simulate"]

#: Accepted values of ``method``.
METHODS = ("modal-exact", "modal-newmark", "newmark")

#: Most time steps one :func:`simulate` call takes (10⁷: 1000 s at dt = 0.1 ms, or 100 s
#: at 10 µs — far beyond a residual-vibration window; more is a typo in dt or duration).
MAX_STEPS = 10_000_000
#: Largest estimated working memory of one :func:`simulate` call (2 GiB): the estimate
#: (see :func:`_estimate_cost`) is checked before any array is allocated.
MAX_MEMORY_BYTES = 2 * 2**30


@dataclass(frozen=True, eq=False)
class TransientResult:
    """Time history of the requested DOFs.

    Attributes:
        t_s: Sample times (s), shape (n_t,).
        displacement: Response of the output DOFs, shape (n_t, n_out): m for
            ``ux, uy, uz``, rad for ``rx, ry, rz``.
        outputs: ``(node, dof name)`` of each column.
        method: Integration method used.
        dt_s: Time step (s).
        gamma: Newmark γ (used by the Newmark methods).
        beta: Newmark β.
        damping: Rayleigh damping used.
        load_end_s: Time (s) after which all loads are zero.
        n_modes: Number of modes superposed (``None`` for ``"newmark"``).
        energy_j: Total mechanical energy ½vᵀMv + ½qᵀKq (J) per sample if
            requested, else ``None`` (modal energy for the modal methods).
    """

    t_s: FloatArray
    displacement: FloatArray
    outputs: tuple[tuple[int, str], ...]
    method: str
    dt_s: float
    gamma: float
    beta: float
    damping: RayleighDamping
    load_end_s: float
    n_modes: int | None
    energy_j: FloatArray | None = None

    def series(self, node: int, dof: str | int) -> FloatArray:
        """History (m or rad) of one output DOF.

        Raises:
            FEMInputError: If that DOF was not requested.
        """
        key = (integer(node, "node"), DOF_NAMES[dof_code(dof)])
        try:
            column: FloatArray = self.displacement[:, self.outputs.index(key)]
        except ValueError:
            raise FEMInputError(f"output {key} was not requested; available: {list(self.outputs)}.") from None
        return column


def _build_loads(
    system: AssembledSystem, loads: Sequence[NodalLoad | VectorLoad], t: FloatArray, dt: float
) -> tuple[FloatArray, FloatArray, float]:
    n_full = system.n_full_dof
    shapes: list[FloatArray] = []
    hist: list[FloatArray] = []
    end = 0.0
    for i, ld in enumerate(loads):
        if isinstance(ld, NodalLoad):
            f = np.zeros(n_full)
            try:
                f[system.dof_index(ld.node, ld.dof)] = 1.0
            except FEMInputError as exc:
                raise FEMInputError(f"load {i}: {exc}") from None
        elif isinstance(ld, VectorLoad):
            if ld.shape.shape != (n_full,):
                raise FEMInputError(
                    f"load {i}: VectorLoad shape has length {ld.shape.size}, expected {n_full} (6 per node)."
                )
            f = ld.shape
        else:
            raise FEMInputError(f"load {i} must be a NodalLoad or VectorLoad, got {ld!r}.")
        g = ld.history.sample(t, dt)
        if not np.all(np.isfinite(g)):
            j = int(np.flatnonzero(~np.isfinite(g))[0])
            raise FEMInputError(f"load {i} has a non-finite value {g[j]!r} at t = {t[j]:g} s.")
        shapes.append(system.reduce(f))
        hist.append(g)
        end = max(end, ld.history.end_s)
    if not shapes:
        return np.zeros((system.n_dof, 0)), np.zeros((0, t.size)), 0.0
    return np.column_stack(shapes), np.vstack(hist), end


def _to_reduced(system: AssembledSystem, u_full: npt.ArrayLike, name: str) -> FloatArray:
    u = finite_array(u_full, name, "m / rad (full DOF vector)", (system.n_full_dof,))
    T = system.transform
    q: FloatArray = spla.lsqr(T, u, atol=1e-15, btol=1e-15)[0]
    res = float(np.linalg.norm(sparse_dot(T, q) - u))
    if res > 1e-9 * max(float(np.linalg.norm(u)), 1e-300):
        raise FEMInputError(
            f"{name} is not compatible with the supports/hinges (residual {res:g}); give zero at fixed DOFs "
            "and equal values at hinge nodes."
        )
    return q


def _newmark_parameters(gamma: float, beta: float) -> tuple[float, float]:
    g = finite(gamma, "Newmark gamma", "dimensionless")
    b = finite(beta, "Newmark beta", "dimensionless")
    if not 0.5 <= g <= 1.0:
        raise FEMInputError(
            f"Newmark gamma must be in [0.5, 1] (gamma < 1/2 makes the scheme unstable, gamma > 1/2 adds "
            f"numerical damping), got {gamma!r}; 1/2 is recommended."
        )
    if not 0.0 < b <= 1.0:
        raise FEMInputError(f"Newmark beta must be in (0, 1], got {beta!r}; 1/4 (average acceleration) is recommended.")
    return g, b


def _check_stability(omega_max: float, dt: float, gamma: float, beta: float) -> None:
    """Newmark with 2β < γ is stable only for ω dt below Ω = 1/√(γ/2 − β) (undamped limit,
    which damping raises for γ >= 1/2, so the check is on the safe side)."""
    if 2.0 * beta >= gamma:
        return
    limit = 1.0 / math.sqrt(0.5 * gamma - beta)
    if omega_max * dt > limit:
        raise FEMInputError(
            f"Newmark gamma = {gamma:g}, beta = {beta:g} is only conditionally stable (2 beta < gamma): it needs "
            f"omega_max dt <= {limit:.4g}, but the highest mode has omega = {omega_max:.4g} rad/s, so dt_s = {dt:g} s "
            f"diverges. Use dt_s <= {limit / omega_max:.3g} s, fewer modes (n_modes), or 2 beta >= gamma "
            "(beta = 1/4, gamma = 1/2 is unconditionally stable)."
        )


def _omega_max_full(system: AssembledSystem) -> float:
    """Highest circular frequency (rad/s) of the full reduced system."""
    if system.n_dof <= DENSE_CHECK_LIMIT:
        n = system.n_dof
        lam = sla.eigh(system.stiffness_dense, system.mass_dense, eigvals_only=True, subset_by_index=[n - 1, n - 1])
        return math.sqrt(max(float(lam[-1]), 0.0))
    lam_max = spla.eigsh(system.stiffness.tocsc(), k=1, M=system.mass.tocsc(), which="LA", return_eigenvectors=False)
    return math.sqrt(max(float(lam_max[0]), 0.0))


def _estimate_cost(
    n_t: float, n_out: int, n_loads: int, *, method: str, n_modes: int, n_dof: int, record_energy: bool
) -> tuple[float, float]:
    """Indicative (bytes, seconds) of a run of ``n_t`` samples.

    Memory: float64 arrays of n_t samples — the time axis, the load samples (and their
    three-level combination for Newmark), the output history (twice: the modal methods
    assemble it transposed), the energy and, for the modal methods, the modal loads and
    histories of one chunk of up to 64 modes plus the filter's work arrays.  Time: the
    per-step costs measured on a 2-core machine (modal: ~20 ns per mode and step plus
    ~1 µs; full Newmark: ~75 ns per DOF and step plus ~5 µs); a loaded machine is slower.
    """
    per_sample = 1 + 2 * n_loads + 2 * n_out + (2 if record_energy else 0)
    if method == "newmark":
        seconds = n_t * (75e-9 * n_dof + 5e-6)
    else:
        per_sample += 2 * min(n_modes, 64) + 4
        seconds = n_t * (20e-9 * n_modes + 1e-6)
    return 8.0 * n_t * per_sample, seconds


def simulate(
    system: AssembledSystem,
    *,
    duration_s: float,
    dt_s: float,
    outputs: Sequence[tuple[int, str | int]],
    loads: Sequence[NodalLoad | VectorLoad] = (),
    release: StaticRelease | None = None,
    initial_displacement: npt.ArrayLike | None = None,
    initial_velocity: npt.ArrayLike | None = None,
    damping: RayleighDamping | None = None,
    method: str = "modal-exact",
    gamma: float = 0.5,
    beta: float = 0.25,
    modal: ModalResult | None = None,
    n_modes: int | None = None,
    record_energy: bool = False,
    newmark_solver: str = "auto",
) -> TransientResult:
    """Time history of selected DOFs under loads and/or initial conditions.

    Args:
        system: Assembled system.
        duration_s: Simulated time (s); ``floor(duration/dt)`` steps are taken.
        dt_s: Time step (s), > 0.
        outputs: ``(node, dof)`` pairs to record, e.g. ``[(tip, "uy"), (tip, "uz")]``.
        loads: :class:`~fem.loads.NodalLoad` / :class:`~fem.loads.VectorLoad` items.
        release: Start from the static deflection under this force (u0 = K⁻¹F, v0 = 0).
        initial_displacement: Full-DOF initial displacement (m, rad), optional.
        initial_velocity: Full-DOF initial velocity (m/s, rad/s), optional.
        damping: Rayleigh damping (default none).
        method: ``"modal-exact"`` | ``"modal-newmark"`` | ``"newmark"``.
        gamma: Newmark γ in [1/2, 1] (default 1/2).
        beta: Newmark β in (0, 1] (default 1/4); with 2β < γ the scheme is only
            conditionally stable and dt must satisfy ω_max dt ≤ 1/√(γ/2 − β).
        modal: Precomputed :class:`~fem.modal.ModalResult` of ``system`` to reuse.
        n_modes: Superpose only the lowest ``n_modes`` modes (default: all).
        record_energy: Also return the mechanical energy history (J).
        newmark_solver: ``"auto"`` | ``"dense"`` | ``"banded"`` | ``"sparse"`` for ``method="newmark"``.

    Returns:
        :class:`TransientResult`.

    Raises:
        FEMInputError: On dt <= 0, duration shorter than one step, more than
            :data:`MAX_STEPS` steps or an estimated memory above
            :data:`MAX_MEMORY_BYTES` (the message gives the estimated memory and time),
            NaN loads, unknown method/outputs, conflicting initial conditions,
            damping that overflows, or a conditionally stable Newmark scheme with too
            large a step.
        FEMError: If the response overflows float64 (inf/NaN), which the checks above
            leave only for extreme loads or initial conditions.
    """
    if not isinstance(system, AssembledSystem):
        raise FEMInputError(f"system must be a fem.AssembledSystem (Frame.assemble()), got {system!r}.")
    with blas_threads(1 if system.n_dof <= 3000 else 1 << 16):
        return _simulate(
            system, duration_s=duration_s, dt_s=dt_s, outputs=outputs, loads=loads, release=release,
            initial_displacement=initial_displacement, initial_velocity=initial_velocity, damping=damping,
            method=method, gamma=gamma, beta=beta, modal=modal, n_modes=n_modes, record_energy=record_energy,
            newmark_solver=newmark_solver,
        )


def _simulate(
    system: AssembledSystem,
    *,
    duration_s: float,
    dt_s: float,
    outputs: Sequence[tuple[int, str | int]],
    loads: Sequence[NodalLoad | VectorLoad],
    release: StaticRelease | None,
    initial_displacement: npt.ArrayLike | None,
    initial_velocity: npt.ArrayLike | None,
    damping: RayleighDamping | None,
    method: str,
    gamma: float,
    beta: float,
    modal: ModalResult | None,
    n_modes: int | None,
    record_energy: bool,
    newmark_solver: str,
) -> TransientResult:
    """Implementation of :func:`simulate` (arguments as documented there)."""
    system.require_finite()
    dt, dur = _time_step(duration_s, dt_s)
    method, g_, b_, energy, solver, damping = _options(method, gamma, beta, record_energy, newmark_solver, damping)
    out_keys = node_dof_pairs(outputs, "outputs")
    S = system.output_matrix(out_keys)
    if isinstance(loads, (str, bytes)) or not isinstance(loads, Sequence):
        raise FEMInputError(f"loads must be a list of NodalLoad/VectorLoad items, got {loads!r}.")
    n_modes = _modal_count(system, modal, n_modes)
    m_est = n_modes if n_modes is not None else (modal.n_modes if modal is not None else system.n_dof)
    n_steps = _step_count(
        duration_s, dt_s, dur, dt, n_out=len(out_keys), n_loads=len(loads), method=method, m_est=m_est,
        n_dof=system.n_dof, energy=energy,
    )
    t: FloatArray = np.arange(n_steps + 1, dtype=np.float64) * dt
    F, G, load_end = _build_loads(system, loads, t, dt)
    q0, v0 = _initial_state(system, release, initial_displacement, initial_velocity)
    Y, En, m = _integrate(system, method, modal, n_modes, damping, F, G, q0, v0, dt, g_, b_, S, energy, solver)
    if not (np.all(np.isfinite(Y)) and (En is None or np.all(np.isfinite(En)))):
        raise FEMError(
            "the response overflowed float64 (inf/NaN): the loads or initial conditions are too large for this "
            "model; scale them down."
        )
    return TransientResult(
        t_s=t, displacement=Y, outputs=out_keys, method=method, dt_s=dt, gamma=g_, beta=b_, damping=damping,
        load_end_s=load_end, n_modes=m, energy_j=En,
    )


def _time_step(duration_s: float, dt_s: float) -> tuple[float, float]:
    """Checked time step and duration (s, s): both > 0 and the duration at least one step."""
    dt = positive(dt_s, "dt_s", "s", "The time step must be > 0.")
    dur = positive(duration_s, "duration_s", "s")
    if dur < dt * (1.0 - 1e-12):
        raise FEMInputError(
            f"duration_s = {duration_s!r} s is shorter than one time step dt_s = {dt_s!r} s; "
            "increase the duration or reduce dt."
        )
    return dt, dur


def _options(
    method: str, gamma: float, beta: float, record_energy: bool, newmark_solver: str, damping: RayleighDamping | None
) -> tuple[str, float, float, bool, str, RayleighDamping]:
    """Checked method, Newmark γ and β (dimensionless), energy flag, Newmark solver and damping (default none)."""
    method = choice(method, "method", METHODS)
    g_, b_ = _newmark_parameters(gamma, beta)
    energy = boolean(record_energy, "record_energy")
    solver = choice(newmark_solver, "newmark_solver", ("auto", "dense", "banded", "sparse"))
    if damping is None:
        damping = RayleighDamping()
    elif not isinstance(damping, RayleighDamping):
        raise FEMInputError(f"damping must be a RayleighDamping, got {damping!r}.")
    return method, g_, b_, energy, solver, damping


def _modal_count(system: AssembledSystem, modal: ModalResult | None, n_modes: int | None) -> int | None:
    """Checked ``n_modes`` (1..the modes available, or ``None``) after checking that ``modal`` is of ``system``."""
    if modal is not None:
        if not isinstance(modal, ModalResult):
            raise FEMInputError(f"modal must be a ModalResult of this system, got {modal!r}.")
        if modal.system is not system:
            raise FEMInputError("modal was computed for a different AssembledSystem.")
    if n_modes is not None:
        n_modes = integer(n_modes, "n_modes", minimum=1, maximum=system.n_dof if modal is None else modal.n_modes)
    return n_modes


def _step_count(
    duration_s: float, dt_s: float, dur: float, dt: float, *, n_out: int, n_loads: int, method: str, m_est: int,
    n_dof: int, energy: bool,
) -> int:
    """Number of time steps of ``dur`` s at ``dt`` s, after the MAX_STEPS and MAX_MEMORY_BYTES checks."""
    memory, seconds = _estimate_cost(
        dur / dt + 1.0, n_out, n_loads, method=method, n_modes=m_est, n_dof=n_dof, record_energy=energy,
    )
    if dur / dt > MAX_STEPS:
        raise FEMInputError(
            f"duration_s / dt_s = {duration_s!r} s / {dt_s!r} s asks for {dur / dt:.3g} time steps; at most "
            f"{MAX_STEPS:,} are allowed. With {n_out} output(s), {n_loads} load(s) and {m_est} "
            f"mode(s)/DOF(s) the run would need about {memory / 2**30:.3g} GiB of memory and {seconds:.3g} s. "
            "Increase dt_s or shorten duration_s."
        )
    n_steps = int(math.floor(dur / dt + 1e-9))
    if memory > MAX_MEMORY_BYTES:
        raise FEMInputError(
            f"this run of {n_steps:,} steps (duration_s {duration_s!r} s / dt_s {dt_s!r} s) with {n_out} "
            f"output(s), {n_loads} load(s) and {m_est} mode(s)/DOF(s) would need about {memory / 2**30:.3g} GiB "
            f"of memory (allowed {MAX_MEMORY_BYTES / 2**30:.3g} GiB) and take about {seconds:.3g} s. Increase dt_s, "
            "shorten duration_s, request fewer outputs or superpose fewer modes (n_modes)."
        )
    return n_steps


def _initial_state(
    system: AssembledSystem,
    release: StaticRelease | None,
    initial_displacement: npt.ArrayLike | None,
    initial_velocity: npt.ArrayLike | None,
) -> tuple[FloatArray, FloatArray]:
    """Reduced initial displacement (m, rad) and velocity (m/s, rad/s): a static release, given vectors or zero."""
    if release is not None:
        if initial_displacement is not None:
            raise FEMInputError("give either release or initial_displacement, not both.")
        q0 = _release_deflection(system, release)
    elif initial_displacement is not None:
        q0 = _to_reduced(system, initial_displacement, "initial_displacement")
    else:
        q0 = np.zeros(system.n_dof)
    v0 = (
        np.zeros(system.n_dof)
        if initial_velocity is None
        else _to_reduced(system, initial_velocity, "initial_velocity")
    )
    return q0, v0


def _release_deflection(system: AssembledSystem, release: StaticRelease) -> FloatArray:
    """Reduced static deflection K⁻¹F (m, rad) under the force (N, N·m) of ``release``."""
    if not isinstance(release, StaticRelease):
        raise FEMInputError(f"release must be a StaticRelease, got {release!r}.")
    if release.vector_n is None:
        assert release.node is not None and release.dof is not None and release.force_n is not None
        try:
            f = system.force_vector(release.node, release.dof, release.force_n)
        except FEMInputError as exc:
            raise FEMInputError(f"release: {exc}") from None
    else:
        f = release.vector_n
    if np.shape(f) != (system.n_full_dof,):
        raise FEMInputError(
            f"StaticRelease vector_n has length {np.size(f)}, expected {system.n_full_dof} (6 per node)."
        )
    try:
        q0: FloatArray = spla.splu(system.stiffness.tocsc()).solve(system.reduce(f))
    except RuntimeError as exc:
        raise FEMError(f"cannot compute the static deflection: K is singular ({exc}).") from None
    return q0


def _integrate(
    system: AssembledSystem,
    method: str,
    modal: ModalResult | None,
    n_modes: int | None,
    damping: RayleighDamping,
    F: FloatArray,
    G: FloatArray,
    q0: FloatArray,
    v0: FloatArray,
    dt: float,
    g_: float,
    b_: float,
    S: FloatArray,
    energy: bool,
    solver: str,
) -> tuple[FloatArray, FloatArray | None, int | None]:
    """Output history (m, rad), energy (J) or ``None``, and modes superposed (``None`` for ``"newmark"``)."""
    if method == "newmark":
        _check_stability(_omega_max_full(system) if 2.0 * b_ < g_ else 0.0, dt, g_, b_)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported by the caller
            Y, En = newmark_full(system, damping, F, G, q0, v0, dt, g_, b_, S, energy, solver)
        return Y, En, None
    if modal is None:
        modal = modal_analysis(system, n_modes)
    m = modal.n_modes if n_modes is None else n_modes
    omega_max = float(modal.omega_rad_s[:m].max())
    _check_damping(damping, omega_max)
    if method == "modal-newmark":
        _check_stability(omega_max, dt, g_, b_)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported by the caller
        Y, En = modal_response(system, modal, m, damping, F, G, q0, v0, dt, method, g_, b_, S, energy)
    return Y, En, m


def _check_damping(damping: RayleighDamping, omega_max: float) -> None:
    """Raise FEMInputError if α + β ω_max² (1/s) overflows for the highest mode's ω_max (rad/s)."""
    if not math.isfinite(damping.alpha_per_s + damping.beta_s * omega_max * omega_max):
        raise FEMInputError(
            f"damping overflows: alpha + beta omega_max^2 with alpha = {damping.alpha_per_s:g} 1/s, "
            f"beta = {damping.beta_s:g} s and omega_max = {omega_max:g} rad/s is not finite; use damping "
            "coefficients of a physical size."
        )
