"""The flexible response of a configuration to a move (kineto-elastodynamics).

A rigid move theta(t) (sampled on a uniform time grid) drives every node of the beam model
through its rigid motion; the d'Alembert loads of that motion, ``f(t) = -M a_rigid(t)``,
excite the beam model's modes. This module integrates that response through the move and
continues it analytically after the move ends, and reports what a palletizing engineer
waits for: A13's elastic deflection during and after the move, the peak residual amplitude
and the settling time to a tolerance (default +/- 0.1 mm).

How it is computed (see :func:`move_response`):

* **Rigid accelerations.** The loops are closed at every sample (vectorised continuation,
  :func:`cmrobot.rigid.closure.close_sequence`); the world placement of every rigid body
  of the beam model follows from one vectorised forward-kinematics pass
  (:meth:`cmrobot.rigid.batch.BatchFramePositions.placements`). A node's rigid
  translational acceleration is the second time derivative of its world position, its
  rotational acceleration the angular acceleration of the body carrying it
  (``alpha = vee(skew(R'' R^T))``); both by a fourth-order finite difference along the
  sampled path (central inside, one-sided fourth order at the two ends). The path must
  be smooth at the sampling rate (a jerk-limited move's kinks in acceleration cost
  O(dt x jerk jump) near the kink).
* **Gravity.** The static sag under gravity is not vibration. The deflection reported is
  measured from the quasi-static equilibrium under gravity at the instantaneous pose:
  writing ``u = u_static(pose) + w``, gravity is balanced by ``K u_static`` and ``w`` obeys
  ``M w'' + C w' + K w = -M a_rigid - M u_static''``. The last term (the inertia of the
  slowly changing sag, of order (move frequency)^2 x sag, ~0.04 m/s^2 for 1 mm of sag
  changing over 1 s, against rigid accelerations of m/s^2) is neglected. So a pose held
  still gives exactly zero, with or without gravity.
* **Modes along the path.** The beam model is re-assembled (:class:`fem.FrameAssembler`)
  and its lowest ``n_modes`` modes recomputed every ``modes_every`` samples and at the last
  sample (the free decay is on the final pose's modes): shift-invert Lanczos at the first
  pose, then two steps of subspace iteration with Rayleigh-Ritz from the previous pose's
  ``n_modes + 8`` vectors. Within a stretch the modes ride rigidly with the bodies that
  carry them (co-rotational: loads turned back to the stretch's first pose, outputs turned
  forward, so a pure base yaw needs no update at all). At a change of basis the modal
  state is carried over by projection, ``eta' = Phi'^T M' (Delta R Phi eta)``, for its
  dynamic part; the quasi-static part (``p / omega^2`` and its rate) is re-based on the
  new modes. (Projecting the whole state steps the quasi-static equilibrium at every
  change of basis; changing every 100 ms, that rang A's 10.4 Hz mode to 14 x the
  converged residual.)
* **Exact per step.** The load is linear between samples; each mode's step is the damped
  oscillator's exact discrete propagator (:func:`fem.modal_integration.modal_step_matrices`),
  run as a second-order IIR filter per mode.
* **After the move.** The free decay from the modal state at the end is analytic
  (``exp((-sigma + i omega_d) t)`` per mode): sampled for the record, and its analytic
  envelope (the modulus of the complex modal sum, an upper bound of |u| at every instant)
  is what the settling time is measured on (:func:`cmrobot.fem.settling_time`, the one rule).

Linear KED: small elastic deflections superposed on the rigid motion; centrifugal
stiffening, Coriolis coupling of the elastic velocities and the centripetal part of the
lumped bodies' offsets are not modelled.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from cmrobot import fem
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, _beam_engine, beam_model_at
from cmrobot.errors import InputError, translate_fem_errors
from cmrobot.fem._threads import blas_threads
from cmrobot.fem.modal_integration import modal_step_matrices
from cmrobot.rigid.batch import BatchFramePositions
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Robot

__all__ = [
    "DEFAULT_MODES_EVERY",
    "DEFAULT_N_MODES",
    "DEFAULT_TOLERANCE_M",
    "MOVE_METHODS",
    "FrameMoveResponse",
    "MoveResponse",
    "frame_move_response",
    "move_accelerations",
    "move_response",
    "node_rigid_accelerations",
    "second_derivative",
]

#: Settling tolerance on A13's elastic deflection [m] (+/- 0.1 mm).
DEFAULT_TOLERANCE_M = 1e-4
#: Modes superposed (the lowest).
DEFAULT_N_MODES = 16
#: Samples between two recomputations of the modes along the path (100 ms at 1 kHz; the
#: frequencies change by ~2 % over the whole workspace; on a 1 s move of A and D the residual
#: is within 2 % of the one with modes every 5 samples, see the tests).
DEFAULT_MODES_EVERY = 100
#: Time integration of each mode: exact propagator (default) or Newmark's average acceleration.
MOVE_METHODS = ("modal", "modal-newmark")
#: Longest automatic record after the move [s].
MAX_RECORD_S = 30.0
#: A settled response must be followed by at least this many dominant periods of record.
SETTLE_PERIODS = 2.0
#: Uniform sampling: largest relative deviation of a time step from the mean step.
UNIFORM_RTOL = 1e-6


# -- kinematics -----------------------------------------------------------------------------
def second_derivative(values: np.ndarray, dt_s: float) -> np.ndarray:
    """Fourth-order finite-difference second derivative along axis 0 of samples ``values``
    spaced ``dt_s`` [s] apart: central (5 points) inside, one-sided (6 points) at the two
    first and last samples. Needs at least 6 samples."""
    f = np.asarray(values, float)
    if f.shape[0] < 6:
        raise InputError(f"a move needs at least 6 samples for its accelerations, got {f.shape[0]}")
    out = np.empty_like(f)
    out[2:-2] = -f[:-4] + 16.0 * f[1:-3] - 30.0 * f[2:-2] + 16.0 * f[3:-1] - f[4:]
    end0 = np.array([45.0, -154.0, 214.0, -156.0, 61.0, -10.0])
    end1 = np.array([10.0, -15.0, -4.0, 14.0, -6.0, 1.0])
    out[0] = np.tensordot(end0, f[:6], axes=1)
    out[1] = np.tensordot(end1, f[:6], axes=1)
    out[-1] = np.tensordot(end0, f[-6:][::-1], axes=1)
    out[-2] = np.tensordot(end1, f[-6:][::-1], axes=1)
    return out / (12.0 * dt_s * dt_s)


def node_rigid_accelerations(body_rotations: np.ndarray, body_origins_m: np.ndarray, node_bodies: np.ndarray,
                             node_local_m: np.ndarray, dt_s: float) -> np.ndarray:
    """Rigid acceleration of every node DOF along a sampled path, full-DOF layout.

    A node fixed at ``node_local_m`` in the frame of body ``node_bodies`` is at
    ``x = R r + o``, so ``x'' = R'' r + o''``; its rotational acceleration is the body's
    ``alpha = vee(skew(R'' R^T))``. ``R''`` and ``o''`` by :func:`second_derivative`.

    Args:
        body_rotations: World rotation of each body at each sample, (n_t, n_bodies, 3, 3).
        body_origins_m: World origin of each body [m], (n_t, n_bodies, 3).
        node_bodies: Body carrying each node, (n_nodes,).
        node_local_m: Node positions in their body's frame [m], (n_nodes, 3).
        dt_s: Sample spacing [s].

    Returns:
        (n_t, 6 n_nodes): translational [m/s^2] and angular [rad/s^2] accelerations.
    """
    used, inverse = np.unique(node_bodies, return_inverse=True)
    rot = body_rotations[:, used]
    rdd = second_derivative(rot, dt_s)
    odd = second_derivative(body_origins_m[:, used], dt_s)
    w = np.matmul(rdd, np.swapaxes(rot, -1, -2))  # R'' R^T; its skew part is [alpha]x
    alpha = 0.5 * np.stack([w[..., 2, 1] - w[..., 1, 2], w[..., 0, 2] - w[..., 2, 0], w[..., 1, 0] - w[..., 0, 1]], axis=-1)
    lin = np.matmul(rdd[:, inverse], node_local_m[:, :, None])[..., 0] + odd[:, inverse]
    return np.concatenate([lin, alpha[:, inverse]], axis=-1).reshape(rot.shape[0], 6 * len(node_bodies))


# -- the modal integration ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Stage:
    """The modes used from sample ``start`` on (mass-normalised, full-DOF layout)."""

    start: int
    omega2: np.ndarray  # (m,)
    modes_full: np.ndarray  # (6N, m)
    mass_full: object  # sparse (6N, 6N)
    modes_reduced: np.ndarray  # (n_red, m + guard): the Ritz vectors handed to the next pose


#: Extra Ritz vectors carried from pose to pose beyond the modes used (they keep the highest
#: used modes accurate: 5e-6 on omega^2 of the 16th mode over 6 deg of every joint, see the tests).
GUARD_MODES = 8
#: Subspace-iteration steps of the Ritz update.
RITZ_STEPS = 2


def _stage(start: int, system: fem.AssembledSystem, n_modes: int, previous: _Stage | None = None) -> _Stage:
    """The lowest ``n_modes`` modes of ``system``: by shift-invert Lanczos (the first pose) or,
    given the Ritz vectors of a nearby pose, by :data:`RITZ_STEPS` steps of subspace
    iteration with Rayleigh-Ritz on ``[Y, (K^-1 M) Y, (K^-1 M)^2 Y]`` (``Y``: the previous
    pose's ``n_modes + GUARD_MODES`` vectors)."""
    n = min(n_modes + GUARD_MODES, system.n_dof - 2)
    if previous is None or previous.modes_reduced.shape[0] != system.n_dof:
        modal = fem.modal_analysis(system, n, method="sparse", sigma_rad2_s2=0.0)
        lam, P = np.asarray(modal.eigenvalues_rad2_s2), np.asarray(modal.modes_reduced)
    else:
        blocks = [previous.modes_reduced]
        for _ in range(RITZ_STEPS):
            blocks.append(system.stiffness_factor.solve(np.ascontiguousarray(system.mass @ blocks[-1])))
        basis, _ = np.linalg.qr(np.hstack(blocks))
        k_r = basis.T @ (system.stiffness @ basis)
        m_r = basis.T @ (system.mass @ basis)
        lam, vec = sla.eigh(0.5 * (k_r + k_r.T), 0.5 * (m_r + m_r.T), subset_by_index=[0, n - 1])
        P = basis @ vec
    used = min(n_modes, n)
    return _Stage(start, np.clip(lam[:used], 0.0, None), np.asarray(system.expand(P[:, :used])), system.mass_full, P)


def _turn(vectors: np.ndarray, rotations: np.ndarray, inverse: bool = False) -> np.ndarray:
    """Turn full-DOF vectors (..., 6N) node by node with rotations (..., N, 3, 3) (or their transposes)."""
    shape = vectors.shape
    v = vectors.reshape(shape[:-1] + (-1, 2, 3))
    # v_k -> R v_k (or R^T v_k) for the two 3-vectors of each node, as v @ R^T (v @ R): matmul, not einsum (10 x faster here)
    return np.matmul(v, rotations if inverse else np.swapaxes(rotations, -1, -2)).reshape(shape)


def _integrate(stages: Sequence[_Stage], accel_full: np.ndarray, out_rows: np.ndarray, dt_s: float,
               damping: fem.RayleighDamping, kind: str,
               node_rotations: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, _Stage]:
    """Elastic response at ``out_rows`` (full DOFs) to ``-M a_rigid`` from rest, stage by
    stage; returns the output history (n_t, n_out), the final modal state (q, q') and the
    last stage (the caller puts one at the last sample, so that the free decay after the
    move is on the modes of the final pose).

    Co-rotational: with ``node_rotations`` (world rotation of each node's body at each
    sample, (n_t, N, 3, 3)), a stage's modes ride rigidly with the bodies from the stage's
    pose on. Loads are turned back to the stage's pose before projection, outputs turned
    forward to the sample's, and at a change of basis the elastic field is turned to the new
    pose and projected there, ``eta' = Phi'^T M' (Delta R Phi eta)``. (Projecting world-axis
    fields on modes of a pose the bodies have turned away from would inject spurious
    vibration of the order of the turn angle times the deflection.)
    """
    n_t = accel_full.shape[0]
    out = np.empty((n_t, out_rows.size))
    q = v = None
    turn = prev_turn = None
    prev_loads = None
    for k, st in enumerate(stages):
        stop = stages[k + 1].start if k + 1 < len(stages) else n_t - 1
        first = max(st.start - 1, 0)  # one sample before the stage: the load's rate at the change of basis
        accel = accel_full[first : stop + 1]
        if node_rotations is not None:  # Delta R(t) = R(t) R(start)^T, node by node
            turn = np.matmul(node_rotations[first : stop + 1], np.swapaxes(node_rotations[st.start], -1, -2))
            accel = _turn(accel, turn, inverse=True)
            turn = turn[st.start - first :]
        loads = -accel @ (st.mass_full @ st.modes_full)  # modal loads (M symmetric)
        if q is None:
            q, v = np.zeros(st.omega2.size), np.zeros(st.omega2.size)
        else:
            # carry the state over, eta' = Phi'^T M' (Delta R Phi eta), for its dynamic part only: the
            # quasi-static part (p / omega^2, rate p' / omega^2) belongs to the basis and is re-based on
            # the new one, so that the change of basis does not step the equilibrium (a spurious excitation)
            prev = stages[k - 1]
            shapes = prev.modes_full if prev_turn is None else _turn(prev.modes_full.T, prev_turn[-1]).T
            proj = st.modes_full.T @ (st.mass_full @ shapes)
            q_qs, v_qs = _quasi_static(prev_loads[-2:], prev.omega2, dt_s)
            q_new, v_new = _quasi_static(loads[:2], st.omega2, dt_s)
            q, v = proj @ (q - q_qs) + q_new, proj @ (v - v_qs) + v_new
        loads = loads[st.start - first :]
        E, G0, G1 = modal_step_matrices(st.omega2, damping.alpha_per_s + damping.beta_s * st.omega2, dt_s,
                                        "exact" if kind == "modal" else "newmark")
        hist, q, v = _propagate(E, G0, G1, q, v, loads)
        local = hist @ st.modes_full[out_rows].T
        if turn is not None:  # out_rows: the three translations of one node
            node = int(out_rows[0]) // 6
            local = np.einsum("tij,tj->ti", turn[:, node], local)
        out[st.start : stop + 1] = local
        prev_turn, prev_loads = turn, loads
    return out, q, v, stages[-1]


def _quasi_static(loads: np.ndarray, omega2: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Quasi-static modal displacement ``p / omega^2`` and its rate at the last of two load
    samples (a mode without stiffness has none)."""
    inv = np.divide(1.0, omega2, out=np.zeros_like(omega2), where=omega2 > 0)
    return loads[-1] * inv, (loads[-1] - loads[0]) / dt_s * inv


def _propagate(E: np.ndarray, G0: np.ndarray, G1: np.ndarray, q: np.ndarray, v: np.ndarray, loads: np.ndarray):
    """Run ``x_{n+1} = E x_n + G0 p_n + G1 p_{n+1}`` (x = (q, q'), per mode) over the modal
    loads ``loads`` (n, m) from ``(q, v)``: as a second-order IIR filter per mode (compiled
    loop). Returns the history of q (n, m) and the final (q, q')."""
    import scipy.signal as ss  # here, not at import: scipy.signal costs ~0.7 s to import

    n, m = loads.shape
    hist = np.empty((n, m))
    q_end, v_end = np.empty(m), np.empty(m)
    for i in range(m):
        Ei, g0, g1, p = E[i], G0[i], G1[i], loads[:, i]
        h = Ei @ g1 + g0  # w = x - G1 p obeys w_{n+1} = E w_n + h p_n
        w0 = np.array([q[i], v[i]]) - g1 * p[0]
        tau, delta = Ei[0, 0] + Ei[1, 1], Ei[0, 0] * Ei[1, 1] - Ei[0, 1] * Ei[1, 0]
        a = np.array([1.0, -tau, delta])
        for comp in (0, 1):
            if comp == 0:
                n1, n0 = h[0], Ei[0, 1] * h[1] - Ei[1, 1] * h[0]
            else:
                n1, n0 = h[1], Ei[1, 0] * h[0] - Ei[0, 0] * h[1]
            d = g1[comp]
            b = np.array([d, n1 - d * tau, n0 + d * delta])
            y0 = w0[comp]
            zi = np.array([y0, (Ei @ w0)[comp] - tau * y0])
            y = ss.lfilter(b, a, p, zi=zi)[0]
            if comp == 0:
                hist[:, i] = y
                q_end[i] = y[-1]
            else:
                v_end[i] = y[-1]
    return hist, q_end, v_end


def _free_decay(stage: _Stage, q0: np.ndarray, v0: np.ndarray, out_rows: np.ndarray, damping: fem.RayleighDamping):
    """Complex output amplitudes ``Z`` (n_out, m) and exponents ``s`` (m,) with the free decay
    ``u(t) = Re(Z @ exp(s t))`` (underdamped modes; an overdamped mode is split into its two
    real exponentials, appended as extra columns)."""
    lam = stage.omega2
    sigma = 0.5 * (damping.alpha_per_s + damping.beta_s * lam)
    shapes = stage.modes_full[out_rows]  # (n_out, m)
    under = lam > sigma**2 * (1.0 + 1e-9)
    wd = np.sqrt(np.where(under, lam - sigma**2, 1.0))
    c = q0 - 1j * (v0 + sigma * q0) / wd
    Z = [shapes[:, under] * c[under]]
    s = [-sigma[under] + 1j * wd[under]]
    over = ~under
    if over.any():
        root = np.sqrt(np.maximum(sigma[over] ** 2 - lam[over], 0.0)) + 1e-12 * np.abs(sigma[over])
        s1, s2 = -sigma[over] + root, -sigma[over] - root
        b = (v0[over] - s1 * q0[over]) / (s2 - s1)
        a = q0[over] - b
        Z += [shapes[:, over] * a, shapes[:, over] * b]
        s += [s1.astype(complex), s2.astype(complex)]
    return np.concatenate(Z, axis=1), np.concatenate(s)


def _record_length(Z: np.ndarray, s: np.ndarray, tolerance_m: float, period_s: float) -> float:
    """Automatic record after the move [s]: until a bound of the envelope (the sum of the
    modal amplitudes' moduli) is within the tolerance, plus the settling rule's periods and
    10 %, at least four periods; at most :data:`MAX_RECORD_S`."""
    decay = -s.real
    amp = np.abs(Z)
    grid = np.linspace(0.0, MAX_RECORD_S, 3001)
    bound = np.sqrt(((amp[:, :, None] * np.exp(-decay[None, :, None] * grid)).sum(axis=1) ** 2).sum(axis=0))
    below = np.flatnonzero(bound <= tolerance_m)
    t_in = float(grid[below[0]]) if below.size else MAX_RECORD_S
    period = period_s if np.isfinite(period_s) else 0.0
    return float(min(MAX_RECORD_S, max(1.1 * (t_in + fem.MIN_PERIODS_AFTER * period), 4.0 * period, 0.05)))


@dataclass(frozen=True)
class FrameMoveResponse:
    """Elastic response of chosen DOFs of a frame to a rigid motion (see :func:`frame_move_response`).

    Attributes:
        t_s: Record times [s]: the move's samples, then the free decay after it.
        displacement_m: Elastic displacement of the output DOFs [m or rad], (n_record, n_out).
        move_end_s: End of the move [s].
        residual_envelope_m: Envelope of the output vector's magnitude after the move, on
            ``t_s[t_s >= move_end_s]`` [m].
        peak_residual_m: Largest residual amplitude after the move (the envelope's maximum) [m].
        peak_residual_axes_m: Largest residual amplitude of each output DOF [m].
        peak_move_m: Largest |u| during the move [m].
        settling: :class:`cmrobot.fem.Settling` of the residual (the one settling rule, on the envelope), on the time after the move's end.
        dominant_frequency_hz: Damped frequency of the mode with the largest residual [Hz].
        frequencies_hz: Natural frequencies at the final pose [Hz].
        n_modes: Modes superposed; n_mode_updates: times the modes were computed.
        damping, tolerance_m, modes_every, method, record_after_s: The settings.
    """

    t_s: np.ndarray
    displacement_m: np.ndarray
    move_end_s: float
    residual_envelope_m: np.ndarray
    peak_residual_m: float
    peak_residual_axes_m: np.ndarray
    peak_move_m: float
    settling: fem.Settling
    dominant_frequency_hz: float
    frequencies_hz: np.ndarray
    n_modes: int
    n_mode_updates: int
    damping: fem.RayleighDamping
    tolerance_m: float
    modes_every: int
    method: str
    record_after_s: float


def _check_time(t_s, n_rows: int | None = None) -> tuple[np.ndarray, float]:
    t = np.asarray(t_s, float).reshape(-1)
    if t.size < 6 or not np.all(np.isfinite(t)):
        raise InputError(f"t_s must be at least 6 finite sample times [s], got {t.size}")
    d = np.diff(t)
    dt = float(d.mean())
    if not dt > 0 or np.abs(d - dt).max() > UNIFORM_RTOL * dt:
        raise InputError(f"t_s must be increasing with a uniform step (within {UNIFORM_RTOL:g} relative); its steps span "
                         f"{d.min():.6g}..{d.max():.6g} s. Resample the move on a uniform grid")
    if n_rows is not None and n_rows != t.size:
        raise InputError(f"the move has {n_rows} samples but t_s has {t.size}")
    return t, dt


def _check_options(damping, tolerance_m, n_modes, modes_every, method, record_after_s) -> fem.RayleighDamping:
    if not isinstance(damping, fem.RayleighDamping):
        raise InputError(f"damping = {damping!r} must be a fem.RayleighDamping")
    if not (np.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(f"tolerance_m = {tolerance_m!r} m must be finite and > 0 (default {DEFAULT_TOLERANCE_M} m)")
    for name, value, low in (("n_modes", n_modes, 1), ("modes_every", modes_every, 1)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < low:
            raise InputError(f"{name} = {value!r} must be an integer >= {low}")
    if method not in MOVE_METHODS:
        raise InputError(f"method {method!r} must be one of {', '.join(MOVE_METHODS)}")
    if record_after_s is not None and not (np.isfinite(record_after_s) and 0 < record_after_s <= MAX_RECORD_S):
        raise InputError(f"record_after_s = {record_after_s!r} s must be in (0, {MAX_RECORD_S:g}] s (None: automatic)")
    return damping


def _respond(stages: list[_Stage], t: np.ndarray, dt: float, accel: np.ndarray, out_rows: np.ndarray, *, damping, tolerance_m,
             modes_every, method, record_after_s, node_rotations: np.ndarray | None = None) -> FrameMoveResponse:
    move, q, v, last = _integrate(stages, accel, out_rows, dt, damping, method, node_rotations)
    Z, s = _free_decay(last, q, v, out_rows, damping)
    contrib = np.linalg.norm(Z, axis=0)
    k = int(np.argmax(contrib)) if contrib.size else 0
    f_dom = float(abs(s[k].imag) / (2 * np.pi)) if contrib.size else float("nan")
    period = 1.0 / f_dom if f_dom > 0 else float("nan")
    after = _record_length(Z, s, tolerance_m, period) if record_after_s is None else float(record_after_s)
    n_after = int(np.ceil(after / dt - 1e-9))
    tau = dt * np.arange(n_after + 1)
    phasor = Z @ np.exp(np.outer(s, tau))  # (n_out, n_after + 1)
    free = phasor.real.T
    envelope = np.sqrt((np.abs(phasor) ** 2).sum(axis=0))
    settling = fem.settling_time(tau, envelope, tolerance_m=tolerance_m, period_s=period)  # the one rule
    t_rec = np.concatenate([t, t[-1] + tau[1:]])
    disp = np.concatenate([move, free[1:]])
    freqs = np.sqrt(last.omega2) / (2 * np.pi)
    return FrameMoveResponse(t_rec, disp, float(t[-1]), envelope, float(envelope.max()), np.abs(phasor).max(axis=1),
                             float(np.linalg.norm(move, axis=1).max()), settling, f_dom, freqs, int(last.omega2.size),
                             len(stages), damping, float(tolerance_m), int(modes_every), method, float(after))


@translate_fem_errors
def frame_move_response(system: fem.AssembledSystem, t_s, rigid_accel_full, *, outputs: Sequence[tuple[int, str]],
                        damping: fem.RayleighDamping = DEFAULT_DAMPING, tolerance_m: float = DEFAULT_TOLERANCE_M,
                        n_modes: int = DEFAULT_N_MODES, method: str = "modal", record_after_s: float | None = None) -> FrameMoveResponse:
    """KED of any fem model whose matrices do not change along the motion (e.g. a link in
    the frame of its hub): the elastic response of ``outputs`` to ``f = -M a_rigid(t)``,
    from rest, and its free decay after the motion (as :func:`move_response`).

    Args:
        system: The assembled model (its axes: those ``rigid_accel_full`` is expressed in).
        t_s: Uniform sample times [s].
        rigid_accel_full: Rigid acceleration of every full DOF at each sample, (n_t, 6 n_nodes)
            [m/s^2, rad/s^2] (e.g. :func:`node_rigid_accelerations`).
        outputs: ``(node, dof)`` pairs, e.g. ``[(tip, "uy")]``.
    """
    accel = np.asarray(rigid_accel_full, float)
    t, dt = _check_time(t_s, accel.shape[0])
    damping = _check_options(damping, tolerance_m, n_modes, 1, method, record_after_s)
    if accel.ndim != 2 or accel.shape[1] != system.n_full_dof or not np.all(np.isfinite(accel)):
        raise InputError(f"rigid_accel_full must be finite, shape (n_t, {system.n_full_dof}); got {accel.shape}")
    rows = np.array([system.dof_index(n, d) for n, d in outputs], dtype=int)
    with blas_threads(1):
        stages = [_stage(0, system, n_modes)]
        return _respond(stages, t, dt, accel, rows, damping=damping, tolerance_m=tolerance_m, modes_every=t.size,
                        method=method, record_after_s=record_after_s)


# -- the robot ------------------------------------------------------------------------------
@dataclass(frozen=True)
class MoveResponse:
    """A13's flexible response to a move of a configuration.

    Attributes:
        config: Configuration name.
        host_theta_start_deg, host_theta_end_deg: First and last pose, host angles [deg].
        t_s: Record times [s]: the move's samples, then the free decay after it.
        x_m, y_m, z_m: A13's elastic deflection along world x, y, z [m], measured from the
            quasi-static equilibrium under gravity at the instantaneous pose.
        move_end_s: End of the move [s].
        residual_envelope_m: Envelope of |u| after the move, at ``t_s >= move_end_s`` [m].
        peak_residual_m: Peak residual amplitude after the move [m] (the envelope's maximum).
        peak_residual_xyz_m: Peak residual amplitude along x, y, z [m].
        peak_move_m: Largest |u| during the move [m].
        settling: :class:`cmrobot.fem.Settling` after the move (its time counted from the move's end).
        dominant_frequency_hz: Damped frequency of the mode carrying most of the residual [Hz].
        frequencies_hz: Natural frequencies at the final pose [Hz].
        n_modes, modes_every, n_mode_updates: Modes superposed, samples between mode
            recomputations, and how many times they were computed.
        damping, tolerance_m, method, record_after_s, host: The settings.
        params: The robot's parameters the beam model was built from.
    """

    config: str
    host_theta_start_deg: list
    host_theta_end_deg: list
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    move_end_s: float
    residual_envelope_m: np.ndarray
    peak_residual_m: float
    peak_residual_xyz_m: np.ndarray
    peak_move_m: float
    settling: fem.Settling
    dominant_frequency_hz: float
    frequencies_hz: np.ndarray
    n_modes: int
    modes_every: int
    n_mode_updates: int
    damping: fem.RayleighDamping
    tolerance_m: float
    method: str
    record_after_s: float
    host: bool
    params: dict = field(default_factory=dict, repr=False)

    @property
    def settle_s(self) -> float:
        """Wait after the move's end until A13 stays within the tolerance [s] (NaN: not settled within the record)."""
        return self.settling.settling_time_s

    def residual_dict(self) -> dict:
        """JSON-ready residual summary (SI): ``peak_m``, ``settle_s`` (None if not settled), ``tolerance_m``, ..."""
        s = self.settling
        return {"peak_m": self.peak_residual_m, "settle_s": s.settling_time_s if s.settled else None, "tolerance_m": self.tolerance_m,
                "settled": s.settled, "record_s": s.record_end_s - s.record_start_s, "residual_end_m": s.residual_amplitude_m,
                "dominant_frequency_hz": self.dominant_frequency_hz, "peak_xyz_m": self.peak_residual_xyz_m.tolist()}


def _body_rotations_and_positions(robot: Robot, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    batch = BatchFramePositions(robot.model, [])
    if not batch.supported:
        raise InputError(f"configuration {robot.config}: move_response needs an all-revolute model")
    return batch.placements(qs)


#: Per robot, a closure solver (and its lock) for moves, continuing from the last move.
_SOLVERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_SOLVERS_LOCK = threading.Lock()


def move_accelerations(robot: Robot, t_s, theta_rad, *, host: bool = True, factors: Mapping[str, float] | None = None,
                       elements: Mapping[str, int] | None = None, locked: bool = False):
    """The beam model of ``robot``, the closed configurations along the move and every
    node's rigid acceleration (see the module docstring).

    Returns:
        ``(beam, assembler, qs, accel)``: the robot's cached beam model and its
        :class:`fem.FrameAssembler`, closed configurations (n_t, nq) and rigid accelerations
        (n_t, 6 n_nodes) [m/s^2, rad/s^2] in the beam model's full-DOF layout, world axes.
    """
    return _move_kinematics(robot, t_s, theta_rad, host=host, factors=factors, elements=elements, locked=locked)[:4]


def _move_kinematics(robot: Robot, t_s, theta_rad, *, host: bool, factors, elements, locked: bool):
    """:func:`move_accelerations` and the bodies' world rotations (n_t, njoints, 3, 3)."""
    theta = np.asarray(theta_rad, float)
    t, dt = _check_time(t_s, theta.shape[0] if theta.ndim == 2 else None)
    if theta.ndim != 2 or theta.shape[1] != robot.workspace.size:
        raise InputError(f"theta_rad must be (n_t, {robot.workspace.size}) angles [rad], got shape {theta.shape}")
    inside = robot.workspace.contains(theta, host=host)
    if not np.all(inside):
        k = int(np.argmin(inside))
        robot.workspace.check(theta[k], host=host)  # raises, naming the angle and its range
    motor = robot.workspace.from_host(theta) if host else theta
    key = (locked, tuple(sorted((factors or {}).items())), tuple(sorted((elements or {}).items())), "timoshenko")
    base, assembler = _beam_engine(robot, key, lambda r, p: beam_model_at(r, p, factors=factors, elements=elements, locked=locked))
    with _SOLVERS_LOCK:  # a closure solver of its own: the caller's robot.solver is left alone
        entry = _SOLVERS.get(robot)
        if entry is None:
            entry = _SOLVERS[robot] = (robot.copy().solver, threading.Lock())
    solver, lock = entry
    with lock:
        qs, _ = close_sequence(solver, motor)
    rotation, origin = _body_rotations_and_positions(robot, qs)  # (n_t, nj, 3, 3), (n_t, nj, 3)
    return base, assembler, qs, node_rigid_accelerations(rotation, origin, base.node_bodies, base.node_local_m, dt), rotation


@translate_fem_errors
def move_response(
    robot: Robot,
    t_s,
    theta_rad,
    *,
    host: bool = True,
    damping: fem.RayleighDamping = DEFAULT_DAMPING,
    tolerance_m: float = DEFAULT_TOLERANCE_M,
    n_modes: int = DEFAULT_N_MODES,
    modes_every: int = DEFAULT_MODES_EVERY,
    method: str = "modal",
    record_after_s: float | None = None,
    factors: Mapping[str, float] | None = None,
    elements: Mapping[str, int] | None = None,
    locked: bool = False,
) -> MoveResponse:
    """A13's flexible response to the rigid move ``theta_rad(t_s)`` (see the module docstring).

    Args:
        robot: A CM configuration (``cmrobot.load``).
        t_s: Sample times, uniform [s] (e.g. 1 kHz).
        theta_rad: Angles at each sample, (n_t, 4) [rad]: host angles with ``host=True``
            (default), else the configuration's motor angles. The move starts and ends at rest
            for the residual to mean what it says (the free decay starts at the last sample).
        damping: Rayleigh damping (default :data:`cmrobot.dynamics.vibration.DEFAULT_DAMPING`).
        tolerance_m: Settling tolerance on |u| of A13 [m] (default 0.1 mm).
        n_modes: Lowest modes superposed (>= 1; 16 by default).
        modes_every: Samples between two recomputations of the modes (1: at every sample).
        method: ``"modal"`` (exact propagator for a piecewise-linear load) or ``"modal-newmark"``.
        record_after_s: Record after the move [s]; None: long enough for the settling rule
            (at most :data:`MAX_RECORD_S`).
        factors, elements, locked: Beam model options as in
            :func:`cmrobot.dynamics.vibration.natural_frequencies`.

    Raises:
        InputError: bad samples or options; WorkspaceError: a sample outside the workspace;
        ClosureError: the loops do not close along the move.
    """
    theta = np.asarray(theta_rad, float)
    if theta.ndim != 2 or theta.shape[1] != robot.workspace.size:
        raise InputError(f"theta_rad must be (n_t, {robot.workspace.size}) angles [rad], got shape {theta.shape}")
    t, dt = _check_time(t_s, theta.shape[0])
    damping = _check_options(damping, tolerance_m, n_modes, modes_every, method, record_after_s)
    base, assembler, qs, accel, rotation = _move_kinematics(robot, t, theta, host=host, factors=factors, elements=elements,
                                                            locked=locked)
    motor = robot.workspace.from_host(theta) if host else theta
    data = robot.model.createData()
    stages: list[_Stage] = []
    rows = 6 * base.end_node + np.arange(3)
    with blas_threads(1):  # small dense products: threads only contend
        for i in [*range(0, t.size - 1, modes_every), t.size - 1]:  # the last: the final pose, for the free decay
            stages.append(_stage(i, assembler.assemble(base.geometry_at(qs[i], data)), n_modes, stages[-1] if stages else None))
        r = _respond(stages, t, dt, accel, rows, damping=damping, tolerance_m=tolerance_m, modes_every=modes_every,
                     method=method, record_after_s=record_after_s, node_rotations=rotation[:, base.node_bodies])
    host_deg = np.degrees(robot.workspace.to_host(motor[[0, -1]]))
    d = r.displacement_m
    return MoveResponse(robot.config, host_deg[0].tolist(), host_deg[1].tolist(), r.t_s, d[:, 0].copy(), d[:, 1].copy(), d[:, 2].copy(),
                        r.move_end_s, r.residual_envelope_m, r.peak_residual_m, r.peak_residual_axes_m, r.peak_move_m, r.settling,
                        r.dominant_frequency_hz, r.frequencies_hz, r.n_modes, int(modes_every), r.n_mode_updates, damping,
                        float(tolerance_m), method, r.record_after_s, bool(host), dict(robot.params))
