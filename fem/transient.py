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
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse.linalg as spla

from ._threads import blas_threads
from ._validate import finite_array, positive
from .damping import RayleighDamping
from .entities import DOF_NAMES, dof_code
from .errors import FEMError, FEMInputError
from .loads import NodalLoad, StaticRelease, VectorLoad
from .modal import ModalResult, modal_analysis
from .modal_integration import modal_response, modal_step_matrices
from .newmark import newmark_full
from .system import AssembledSystem

__all__ = ["METHODS", "TransientResult", "modal_step_matrices", "simulate"]

#: Accepted values of ``method``.
METHODS = ("modal-exact", "modal-newmark", "newmark")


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

    t_s: np.ndarray
    displacement: np.ndarray
    outputs: tuple[tuple[int, str], ...]
    method: str
    dt_s: float
    gamma: float
    beta: float
    damping: RayleighDamping
    load_end_s: float
    n_modes: int | None
    energy_j: np.ndarray | None = None

    def series(self, node: int, dof: str | int) -> np.ndarray:
        """History (m or rad) of one output DOF.

        Raises:
            FEMInputError: If that DOF was not requested.
        """
        key = (int(node), DOF_NAMES[dof_code(dof)])
        try:
            return self.displacement[:, self.outputs.index(key)]
        except ValueError:
            raise FEMInputError(f"output {key} was not requested; available: {list(self.outputs)}.") from None


def _build_loads(system: AssembledSystem, loads, t: np.ndarray, dt: float):
    n_full = system.n_full_dof
    shapes, hist, end = [], [], 0.0
    for i, ld in enumerate(loads):
        if isinstance(ld, NodalLoad):
            f = np.zeros(n_full)
            f[system.dof_index(ld.node, ld.dof)] = 1.0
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


def _to_reduced(system: AssembledSystem, u_full, name: str) -> np.ndarray:
    u = finite_array(u_full, name, "m / rad (full DOF vector)", (system.n_full_dof,))
    T = system.transform
    q = spla.lsqr(T, u, atol=1e-15, btol=1e-15)[0]
    res = float(np.linalg.norm(T @ q - u))
    if res > 1e-9 * max(float(np.linalg.norm(u)), 1e-300):
        raise FEMInputError(
            f"{name} is not compatible with the supports/hinges (residual {res:g}); give zero at fixed DOFs "
            "and equal values at hinge nodes."
        )
    return q


def simulate(
    system: AssembledSystem,
    *,
    duration_s: float,
    dt_s: float,
    outputs: Sequence[tuple[int, str | int]],
    loads: Sequence[NodalLoad | VectorLoad] = (),
    release: StaticRelease | None = None,
    initial_displacement=None,
    initial_velocity=None,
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
        gamma: Newmark γ (default 1/2).
        beta: Newmark β (default 1/4).
        modal: Precomputed :class:`~fem.modal.ModalResult` of ``system`` to reuse.
        n_modes: Superpose only the lowest ``n_modes`` modes (default: all).
        record_energy: Also return the mechanical energy history (J).
        newmark_solver: ``"auto"`` | ``"dense"`` | ``"banded"`` | ``"sparse"`` for ``method="newmark"``.

    Returns:
        :class:`TransientResult`.

    Raises:
        FEMInputError: On dt <= 0, duration shorter than one step, NaN loads,
            unknown method/outputs, or conflicting initial conditions.
    """
    with blas_threads(1 if system.n_dof <= 3000 else 1 << 16):
        return _simulate(
            system, duration_s=duration_s, dt_s=dt_s, outputs=outputs, loads=loads, release=release,
            initial_displacement=initial_displacement, initial_velocity=initial_velocity, damping=damping,
            method=method, gamma=gamma, beta=beta, modal=modal, n_modes=n_modes, record_energy=record_energy,
            newmark_solver=newmark_solver,
        )


def _simulate(
    system, *, duration_s, dt_s, outputs, loads, release, initial_displacement, initial_velocity, damping,
    method, gamma, beta, modal, n_modes, record_energy, newmark_solver,
):
    """Implementation of :func:`simulate` (arguments as documented there)."""
    dt = positive(dt_s, "dt_s", "s", "The time step must be > 0.")
    dur = positive(duration_s, "duration_s", "s")
    if dur < dt * (1.0 - 1e-12):
        raise FEMInputError(
            f"duration_s = {duration_s!r} s is shorter than one time step dt_s = {dt_s!r} s; "
            "increase the duration or reduce dt."
        )
    if method not in METHODS:
        raise FEMInputError(f"method must be one of {METHODS}, got {method!r}.")
    g_ = float(gamma)
    b_ = float(beta)
    if not (math.isfinite(g_) and g_ >= 0.0):
        raise FEMInputError(f"Newmark gamma must be finite and >= 0, got {gamma!r} (1/2 recommended).")
    if not (math.isfinite(b_) and b_ > 0.0):
        raise FEMInputError(f"Newmark beta must be finite and > 0, got {beta!r} (1/4 recommended).")
    damping = damping or RayleighDamping()
    if not isinstance(damping, RayleighDamping):
        raise FEMInputError(f"damping must be a RayleighDamping, got {damping!r}.")
    if not outputs:
        raise FEMInputError("outputs is empty; request at least one (node, dof) pair.")
    out_keys = tuple((int(n), DOF_NAMES[dof_code(d)]) for n, d in outputs)
    S = system.output_matrix(out_keys)
    n_steps = int(math.floor(dur / dt + 1e-9))
    t = dt * np.arange(n_steps + 1)
    F, G, load_end = _build_loads(system, loads, t, dt)
    if release is not None:
        if initial_displacement is not None:
            raise FEMInputError("give either release or initial_displacement, not both.")
        if not isinstance(release, StaticRelease):
            raise FEMInputError(f"release must be a StaticRelease, got {release!r}.")
        f = (
            system.force_vector(release.node, release.dof, release.force_n)
            if release.vector_n is None
            else release.vector_n
        )
        if np.shape(f) != (system.n_full_dof,):
            raise FEMInputError(
                f"StaticRelease vector_n has length {np.size(f)}, expected {system.n_full_dof} (6 per node)."
            )
        try:
            q0 = spla.splu(system.stiffness.tocsc()).solve(system.reduce(f))
        except RuntimeError as exc:
            raise FEMError(f"cannot compute the static deflection: K is singular ({exc}).") from None
    elif initial_displacement is not None:
        q0 = _to_reduced(system, initial_displacement, "initial_displacement")
    else:
        q0 = np.zeros(system.n_dof)
    v0 = (
        np.zeros(system.n_dof)
        if initial_velocity is None
        else _to_reduced(system, initial_velocity, "initial_velocity")
    )
    common = dict(
        outputs=out_keys, method=method, dt_s=dt, gamma=g_, beta=b_, damping=damping, load_end_s=load_end
    )
    if method == "newmark":
        Y, En = newmark_full(system, damping, F, G, q0, v0, dt, g_, b_, S, record_energy, newmark_solver)
        return TransientResult(t_s=t, displacement=Y, n_modes=None, energy_j=En, **common)
    if modal is None:
        modal = modal_analysis(system, n_modes)
    elif modal.system is not system:
        raise FEMInputError("modal was computed for a different AssembledSystem.")
    m = modal.n_modes if n_modes is None else int(n_modes)
    if not 1 <= m <= modal.n_modes:
        raise FEMInputError(f"n_modes must be in 1..{modal.n_modes}, got {n_modes!r}.")
    Y, En = modal_response(system, modal, m, damping, F, G, q0, v0, dt, method, g_, b_, S, record_energy)
    return TransientResult(t_s=t, displacement=Y, n_modes=m, energy_j=En, **common)


