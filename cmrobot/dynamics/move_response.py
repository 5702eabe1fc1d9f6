"""The flexible response of a structure to a rigid motion (kineto-elastodynamics): the one engine.

A rigid motion sampled on a uniform time grid loads a beam model with gravity and the
d'Alembert forces of the motion. This module integrates the elastic response through the
motion on the modes of the instantaneous structure and continues it analytically after the
motion ends. What loads the structure is the caller's (:func:`cmrobot.motion.flexible_response`
computes the exact loads of a robot's bodies; :func:`frame_move_response` those of a fixed
model under a given acceleration field): the engine asks, stage by stage, for the modal
loads on the modes of that stage.

* **Stages.** The modes of the structure are computed at a few poses along the path
  (:class:`Stage`: from sample ``start`` on, the modes of the structure at sample
  ``pose``): shift-invert Lanczos at the first, then :data:`RITZ_STEPS` steps of subspace
  iteration with Rayleigh-Ritz from the previous pose's ``n_modes + GUARD_MODES`` vectors.
  The last stage is the final pose (the free decay after the motion is on its modes).
* **Co-rotation.** Within a stage the modes ride rigidly with the bodies that carry them:
  the caller turns the loads back to the stage's pose (``R(pose) R(t)^T``, body by body) and
  the output is turned forward (``R(t) R(pose)^T`` of the output node's body), so a pure
  base yaw needs no new modes at all.
* **Drift.** Between two stages' poses each mode paired with one of the neighbour's (each
  the other's largest overlap ``|Phi'^T M' Delta R Phi|``, its square >= :data:`PAIR_OVERLAP`)
  drifts linearly toward it along the path (the chord of the structure's coordinates between
  the two poses, :func:`_progress`; in time, a move and the same move shaped would see other
  structures at the same pose): its frequency (each step exact at its mid-step
  frequency), its modal loads and its output participation; unpaired modes stay as they are.
  A smoothly changing structure is then followed with an error of second order in the
  stages' spacing, not first (the frequencies' phase, the loads' and the output's share).
* **Change of basis.** A paired mode is the same vector on either side of a change of
  stages (half-way to its partner from both): its coordinate is carried as it is; the
  others' by projection,
  ``eta' = Phi'^T M' (Delta R Phi eta)``, all of it but the static part's quasi-static
  response (the gravity sag ``p_static / omega^2``), which is re-based on the new modes: the
  response to the motion's loads keeps its inertia through the change of the structure, as
  a direct integration with K(t), M(t) has it (:func:`cmrobot.motion.flexible.newmark_along_path`),
  and the sag is not stepped (a spurious excitation).
* **Exact per step.** The load is linear between samples; each mode's step is the damped
  oscillator's exact discrete propagator (:func:`cmrobot.fem.modal_integration.modal_step_matrices`),
  run as a second-order IIR filter per mode (stepped sample by sample where the frequencies drift).
* **Carried vibration.** A motion may start from the vibration an earlier one left at the
  same pose (:class:`ModalState`, e.g. the traverse's ringing at the start of the lower leg
  of a pallet cycle): its dynamic modal state is projected on the first stage's modes
  (``eta' = Phi'^T M' Phi eta``; the same structure, so the same modes up to their basis) and
  added to the equilibrium start; :meth:`ModalState.decayed` carries it analytically
  through a dwell in between. Every response hands on its own :class:`ModalState`.
* **Static part.** The caller may name a static part of the load (gravity): the structure
  starts in equilibrium under it and the output is measured from the quasi-static response
  to it at each instant (``eta - p_static / omega^2``), so a pose held still gives zero.
* **After the motion.** The free decay from the modal state at the end (the motion ends at
  rest) is analytic (``exp((-sigma + i omega_d) t)`` per mode): sampled for the record, and
  its analytic envelope (the modulus of the complex modal sum, an upper bound of |u| at
  every instant) is what the settling time is measured on: :func:`cmrobot.fem.settling_time`,
  the one rule, on an envelope record that runs at least ``fem.MIN_PERIODS_AFTER`` dominant
  periods past the settling instant.

Linear KED: small elastic deflections superposed on the rigid motion; centrifugal
stiffening and the Coriolis coupling of the elastic velocities are not modelled.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from cmrobot import fem
from cmrobot.errors import InputError, translate_fem_errors
from cmrobot.fem._threads import blas_threads
from cmrobot.fem.modal_integration import modal_step_matrices

__all__ = [
    "DEFAULT_TOLERANCE_M",
    "GUARD_MODES",
    "MAX_RECORD_S",
    "FrameMoveResponse",
    "ModalState",
    "Stage",
    "frame_move_response",
    "respond",
    "stage",
]

#: Settling tolerance on the output's elastic deflection [m] (+/- 0.1 mm).
DEFAULT_TOLERANCE_M = 1e-4
#: Longest automatic record after the motion [s].
MAX_RECORD_S = 30.0
#: Uniform sampling: largest relative deviation of a time step from the mean step.
UNIFORM_RTOL = 1e-6
#: Extra Ritz vectors carried from pose to pose beyond the modes used (they keep the highest
#: used modes accurate: 5e-6 on omega^2 of the 16th mode over 6 deg of every joint, see the tests).
GUARD_MODES = 8
#: Subspace-iteration steps of the Ritz update.
RITZ_STEPS = 2


@dataclass(frozen=True, eq=False)
class Stage:
    """The modes used from sample ``start`` on: those of the structure at sample ``pose``
    (mass-normalised, full-DOF layout, the structure's axes at that pose)."""

    start: int
    pose: int
    omega2: np.ndarray  # (m,) [rad^2/s^2]
    modes_full: np.ndarray  # (6N, m)
    mass_full: object  # sparse (6N, 6N) [kg, kg m, kg m^2]
    modes_reduced: np.ndarray  # (n_red, m + guard): the Ritz vectors handed to the next pose
    system: object = None  # the assembled structure at ``pose``


def stage(start: int, pose: int, system: fem.AssembledSystem, n_modes: int, previous: Stage | None = None) -> Stage:
    """The lowest ``n_modes`` modes of ``system`` (the structure at sample ``pose``), used from
    sample ``start`` on: by shift-invert Lanczos or, given the stage of a nearby pose, by
    :data:`RITZ_STEPS` steps of subspace iteration with Rayleigh-Ritz on
    ``[Y, (K^-1 M) Y, (K^-1 M)^2 Y]`` (``Y``: the previous pose's ``n_modes + GUARD_MODES`` vectors)."""
    n = min(n_modes + GUARD_MODES, system.n_dof - 2)
    if previous is None or previous.modes_reduced.shape[0] != system.n_dof:
        modal = fem.modal_analysis(system, n, method="sparse", sigma_rad2_s2=0.0)
        lam, P = np.asarray(modal.eigenvalues_rad2_s2), np.asarray(modal.modes_reduced)
    else:
        blocks = [previous.modes_reduced]
        for _ in range(RITZ_STEPS):
            blocks.append(system.stiffness_factor.solve(np.ascontiguousarray(system.mass @ blocks[-1])))
        # Householder QR (the blocks are nearly dependent, cond ~1e21: no Cholesky-QR) by scipy's economic
        # driver without the finiteness check: 0.51-0.56 against numpy's 0.74 ms on D's 333 x 72 (one thread)
        basis = sla.qr(np.hstack(blocks), mode="economic", check_finite=False)[0]
        k_r = basis.T @ (system.stiffness @ basis)
        m_r = basis.T @ (system.mass @ basis)
        # all the Ritz pairs by the divide-and-conquer driver, the lowest n kept: on these small
        # (3 (n_modes + GUARD_MODES))^2 problems 1.5 x faster than the subset driver, the same pairs to round-off
        lam, vec = sla.eigh(0.5 * (k_r + k_r.T), 0.5 * (m_r + m_r.T), driver="gvd", check_finite=False)
        lam, P = lam[:n], basis @ vec[:, :n]
    used = min(n_modes, n)
    return Stage(int(start), int(pose), np.clip(lam[:used], 0.0, None), np.asarray(system.expand(P[:, :used])), system.mass_full, P,
                 system)


@dataclass(frozen=True, eq=False)
class ModalState:
    """The vibration a motion leaves at its last sample: the dynamic modal state on
    ``stage``'s modes (the final pose's), what the next motion from that pose starts from.

    Attributes:
        stage: The modes (the structure at the motion's final pose).
        displacement: ``eta - p_static / omega^2`` per mode [m sqrt(kg)] (mass-normalised modes), (m,).
        velocity: ``eta'`` per mode [m sqrt(kg) / s], (m,).
        damping: The Rayleigh damping it decays with.
    """

    stage: Stage
    displacement: np.ndarray
    velocity: np.ndarray
    damping: fem.RayleighDamping

    def decayed(self, dwell_s: float) -> ModalState:
        """The state after ``dwell_s`` [s] of free decay at the pose (exact per mode)."""
        if not (np.isfinite(dwell_s) and dwell_s >= 0):
            raise InputError(f"dwell_s = {dwell_s!r} s must be finite and >= 0")
        if dwell_s == 0:
            return self
        lam = self.stage.omega2
        E, _, _ = modal_step_matrices(lam, self.damping.alpha_per_s + self.damping.beta_s * lam, float(dwell_s), "exact")
        x = np.einsum("mij,mj->mi", E, np.stack([self.displacement, self.velocity], axis=1))
        return ModalState(self.stage, x[:, 0], x[:, 1], self.damping)

    def on(self, stage: Stage) -> tuple[np.ndarray, np.ndarray]:
        """The state projected on ``stage``'s modes, ``Phi'^T M' Phi eta`` (displacement, velocity);
        InputError if ``stage`` is not at the same pose (its nodes elsewhere)."""
        a, b = self.stage.system, stage.system
        if a is not None and b is not None:
            gap = float(np.abs(np.asarray(a.node_xyz_m) - np.asarray(b.node_xyz_m)).max()) if a.n_nodes == b.n_nodes else np.inf
            if not gap <= POSE_TOLERANCE_M:
                raise InputError(f"the carried vibration is of another pose (nodes up to {gap:.3g} m apart, allowed "
                                 f"{POSE_TOLERANCE_M:g} m): start the motion where the previous one ended")
        proj = stage.modes_full.T @ (stage.mass_full @ self.stage.modes_full)
        return proj @ self.displacement, proj @ self.velocity


#: A carried state's pose and the next motion's first pose: nodes at most this far apart [m]
#: (the same pose closed twice: round-off of the closure, ~1e-12 m).
POSE_TOLERANCE_M = 1e-7


def _turn(vectors: np.ndarray, rotations: np.ndarray, inverse: bool = False) -> np.ndarray:
    """Turn full-DOF vectors (..., 6N) node by node with rotations (..., N, 3, 3) (or their transposes)."""
    shape = vectors.shape
    v = vectors.reshape(shape[:-1] + (-1, 2, 3))
    # v_k -> R v_k (or R^T v_k) for the two 3-vectors of each node, as v @ R^T (v @ R): matmul, not einsum (10 x faster here)
    return np.matmul(v, rotations if inverse else np.swapaxes(rotations, -1, -2)).reshape(shape)


#: ``loads(stage, first, stop) -> (total, static)``: the modal loads (n, m) on samples
#: ``first..stop`` (inclusive) projected on ``stage``'s modes, turned to its pose; ``static``
#: the part whose quasi-static response is not vibration (gravity; zeros if none).
ModalLoads = Callable[[Stage, int, int], tuple[np.ndarray, np.ndarray]]


def _integrate(stages: Sequence[Stage], loads: ModalLoads, n_t: int, out_rows: np.ndarray, dt_s: float,
               damping: fem.RayleighDamping, rotations: tuple[np.ndarray, np.ndarray] | None, initial: ModalState | None = None,
               path: np.ndarray | None = None):
    """Output history (n_t, n_out) and the final dynamic modal state (q - p_static / omega^2, q')
    on the last stage's modes (module docstring), from equilibrium plus ``initial``'s vibration. ``rotations``: the world rotation of every
    body at each sample (n_t, n_bodies, 3, 3) and the body carrying each node (N,), or None
    for a structure that does not turn; ``out_rows``: the three translations of one node
    (with rotations) or any DOFs."""
    out = np.empty((n_t, out_rows.size))
    q = v = q_end_static = None
    node = int(out_rows[0]) // 6
    overlaps = [_overlap(stages[k - 1], st, rotations) for k, st in enumerate(stages) if k]
    pairs = [_pairs(p) for p in overlaps]
    for k, st in enumerate(stages):
        stop = stages[k + 1].start if k + 1 < len(stages) else n_t - 1
        first = max(st.start - 1, 0)  # one sample before the stage: the load's rate at the change of basis
        omega, total, static, shapes = _drifting(stages, k, pairs, overlaps, loads, first, stop, out_rows, rotations, path)
        omega, shapes = omega[st.start - first :], shapes[st.start - first :]
        lam = omega**2
        inv = np.divide(1.0, lam, out=np.zeros_like(lam), where=lam > 0)
        if q is None:  # in equilibrium under the first sample's static load, plus the vibration carried in
            q, v = static[st.start - first] * inv[0], np.zeros(st.omega2.size)
            if initial is not None:
                dq, dv = initial.on(st)
                q, v = q + dq, v + dv
        else:
            # carry the state over, all of it but the static (gravity) sag, which is re-based on the new modes:
            # the response to the motion's loads, its quasi-static part included, keeps its inertia through the
            # change of the structure (a direct Newmark integration with K(t), M(t) says so: re-basing that part
            # too dropped 1.9 % of the peak for A on a 0.3 s move), while the sag, large beside a small move's
            # response, is not stepped at each change (projecting it too excites the modes spuriously: a
            # single-mode shaped move's residual 1.4 % off its closed form). A paired mode has drifted half-way
            # to its partner on either side of the change, the same vector: its coordinate is carried as it is
            # (projected, eta' = Phi'^T M' (Delta R Phi eta), as between fixed sets: 0.82 % of the peak off
            # against Newmark on D's long loaded leg, carried: 0.18 %); the others are projected
            proj = _carried(overlaps[k - 1], pairs[k - 1])
            q, v = proj @ (q - q_end_static) + static[st.start - first] * inv[0], proj @ v
        total, static = total[st.start - first :], static[st.start - first :]
        hist, q, v = _propagate_along(omega, damping, dt_s, q, v, total)
        local = np.einsum("nm,nom->no", hist - static * inv, shapes)
        if rotations is not None:  # turned forward, R(t) R(pose)^T of the output node's body
            body_rot, node_bodies = rotations
            r = body_rot[:, node_bodies[node]]
            local = np.matmul(r[st.start : stop + 1], r[st.pose].T @ local[:, :, None])[:, :, 0]
        out[st.start : stop + 1] = local
        q_end_static = static[-1] * inv[-1]
    return out, q - q_end_static, v


#: Two modes of neighbouring sets are the same mode (drifting from the one to the other
#: between their poses, :func:`_drifting`) if each is the other's largest overlap
#: ``|Phi'^T M' Phi|`` and its square is at least this (more than half of the one in the other).
PAIR_OVERLAP = 0.5


def _overlap(prev: Stage, st: Stage, rotations) -> np.ndarray:
    """``Phi'^T M' (Delta R Phi)`` (m', m): ``prev``'s modes ridden to ``st``'s pose, on ``st``'s."""
    shapes = prev.modes_full
    if rotations is not None:  # the previous modes, ridden from their pose to this stage's pose
        body_rot, node_bodies = rotations
        turn = np.matmul(body_rot[st.pose], np.swapaxes(body_rot[prev.pose], -1, -2))[node_bodies]
        shapes = _turn(shapes.T, turn).T
    return np.asarray(st.modes_full.T @ (st.mass_full @ shapes))


def _pairs(overlap: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paired modes of two neighbouring sets from their overlap (new x old): the old ones,
    the new ones and the sign of each pair's overlap."""
    a = np.abs(overlap)
    new = np.argmax(a, axis=0)  # for each old mode
    old = np.arange(a.shape[1])
    keep = (np.argmax(a, axis=1)[new] == old) & (a[new, old] ** 2 >= PAIR_OVERLAP)
    return old[keep], new[keep], np.sign(overlap[new[keep], old[keep]])


def _carried(overlap: np.ndarray, pairs: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """The map of the modal state across a change of sets (new x old): each paired mode's
    coordinate as it is (with its pair's sign), the unpaired by projection (``overlap``)."""
    old, new, sign = pairs
    out = overlap.copy()
    out[new, :] = 0.0
    out[:, old] = 0.0
    out[new, old] = sign
    return out


def _drifting(stages: Sequence[Stage], k: int, pairs: list, overlaps: list, loads: ModalLoads, first: int, stop: int,
              out_rows: np.ndarray, rotations, path: np.ndarray | None = None):
    """Stage k's modes on samples first..stop as they drift toward the paired modes of the
    neighbouring set on either side: linearly along the path from the stage's pose to the neighbour's,
    their frequencies [rad/s] (n, m), modal loads (total, static) (n, m) and output rows
    (n, n_out, m) (the neighbour's ridden to this pose); unpaired modes as they are. A structure
    changing along the path is then followed to second order in the sets' spacing, not first
    (the modes' phase, their loads' and the output's participation)."""
    st = stages[k]
    w = np.sqrt(st.omega2)
    total, static = loads(st, first, stop)
    samples = np.arange(first, stop + 1)
    base = st.modes_full[out_rows]
    omega = np.broadcast_to(w, (samples.size, w.size)).copy()
    shapes = np.broadcast_to(base, (samples.size,) + base.shape).copy()
    node = int(out_rows[0]) // 6
    copied = False
    for side in (-1, 1):
        j = k + side
        if not 0 <= j < len(stages) or stages[j].pose == st.pose:
            continue
        other = stages[j]
        old, new, sign = pairs[k] if side == 1 else pairs[k - 1]
        mine, theirs = (old, new) if side == 1 else (new, old)
        on = np.flatnonzero((samples - st.pose) / (other.pose - st.pose) > 0)
        if not (on.size and mine.size):
            continue
        frac = _progress(samples[on], st.pose, other.pose, path)[:, None]
        if not copied:
            total, static, copied = total.copy(), static.copy(), True
        their_total, their_static = loads(other, first, stop)
        cells = np.ix_(on, mine)
        total[cells] += frac * (sign * their_total[np.ix_(on, theirs)] - total[cells])
        static[cells] += frac * (sign * their_static[np.ix_(on, theirs)] - static[cells])
        omega[cells] += frac * (np.sqrt(other.omega2[theirs]) - w[mine])
        rows = other.modes_full[out_rows][:, theirs] * sign
        if rotations is not None:  # ridden from the neighbour's pose to this one with the output node's body
            body_rot, node_bodies = rotations
            r = body_rot[:, node_bodies[node]]
            rows = r[st.pose] @ r[other.pose].T @ rows
        shapes[on[:, None], :, mine[None, :]] += frac[:, :, None] * (rows - base[:, mine]).T[None]
    return omega, total, static, shapes


def _progress(samples: np.ndarray, here: int, there: int, path: np.ndarray | None) -> np.ndarray:
    """How far each sample is from pose ``here`` toward pose ``there`` (0..1): along the chord of
    the structure's coordinates ``path`` (n_t, d) between the two poses (the modes are a
    function of the pose, not of time: drifting in time instead, a move and the same move
    shaped or slowed would see other structures at the same pose), or in time without
    ``path`` or where the two poses' coordinates coincide."""
    if path is not None:
        chord = path[there] - path[here]
        norm2 = float(chord @ chord)
        if norm2 > 0.0:
            return np.clip((path[samples] - path[here]) @ chord / norm2, 0.0, 1.0)
    return (samples - here) / (there - here)


def _propagate_along(omega: np.ndarray, damping: fem.RayleighDamping, dt_s: float, q: np.ndarray, v: np.ndarray,
                     loads: np.ndarray):
    """:func:`_propagate` with the frequencies ``omega`` (n, m) [rad/s] of each sample: each step by
    the exact map of its mid-step frequency (its Rayleigh damping with it); constant ones by
    :func:`_propagate` itself."""
    n, m = loads.shape
    if n < 2 or np.all(omega == omega[0]):
        lam = omega[0] ** 2
        E, G0, G1 = modal_step_matrices(lam, damping.alpha_per_s + damping.beta_s * lam, dt_s, "exact")
        return _propagate(E, G0, G1, q, v, loads)
    lam = (0.5 * (omega[1:] + omega[:-1])).ravel() ** 2
    E, G0, G1 = modal_step_matrices(lam, damping.alpha_per_s + damping.beta_s * lam, dt_s, "exact")
    E, G0, G1 = E.reshape(n - 1, m, 2, 2), G0.reshape(n - 1, m, 2), G1.reshape(n - 1, m, 2)
    hist = np.empty((n, m))
    qk, vk = np.array(q, float), np.array(v, float)
    hist[0] = qk
    for k in range(n - 1):
        e, g0, g1, p0, p1 = E[k], G0[k], G1[k], loads[k], loads[k + 1]
        qk, vk = (e[:, 0, 0] * qk + e[:, 0, 1] * vk + g0[:, 0] * p0 + g1[:, 0] * p1,
                  e[:, 1, 0] * qk + e[:, 1, 1] * vk + g0[:, 1] * p0 + g1[:, 1] * p1)
        hist[k + 1] = qk
    return hist, qk, vk


#: Stretches shorter than this many samples are stepped with all modes at once (numpy per
#: step); longer ones run one compiled IIR filter per mode (its call overhead pays off).
SHORT_STRETCH = 64


def _propagate(E: np.ndarray, G0: np.ndarray, G1: np.ndarray, q: np.ndarray, v: np.ndarray, loads: np.ndarray):
    """Run ``x_{n+1} = E x_n + G0 p_n + G1 p_{n+1}`` (x = (q, q'), per mode) over the modal
    loads ``loads`` (n, m) from ``(q, v)``: a short stretch step by step for all modes at
    once, a long one as a second-order IIR filter per mode (compiled loop); the same
    recurrence either way. Returns the history of q (n, m) and the final (q, q')."""
    n, m = loads.shape
    if n < SHORT_STRETCH:
        hist = np.empty((n, m))
        qk, vk = np.array(q, float), np.array(v, float)
        hist[0] = qk
        a, b, c, d = E[:, 0, 0], E[:, 0, 1], E[:, 1, 0], E[:, 1, 1]
        for k in range(n - 1):
            p0, p1 = loads[k], loads[k + 1]
            qk, vk = (a * qk + b * vk + G0[:, 0] * p0 + G1[:, 0] * p1, c * qk + d * vk + G0[:, 1] * p0 + G1[:, 1] * p1)
            hist[k + 1] = qk
        return hist, qk, vk
    import scipy.signal as ss  # here, not at import: scipy.signal costs ~0.7 s to import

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


def _free_decay(stage: Stage, q0: np.ndarray, v0: np.ndarray, out_rows: np.ndarray, damping: fem.RayleighDamping):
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
    """Elastic response of chosen DOFs of a structure to a rigid motion (see :func:`respond`).

    Attributes:
        t_s: Record times [s]: the motion's samples, then the free decay after it.
        displacement_m: Elastic displacement of the output DOFs [m or rad], (n_record, n_out)
            (with node rotations: world axes, turned with the output node's body).
        move_end_s: End of the motion [s].
        residual_envelope_m: Envelope of the output vector's magnitude after the motion, on
            ``t_s[t_s >= move_end_s]`` [m].
        peak_residual_m: Largest residual amplitude after the motion (the envelope's maximum) [m].
        peak_residual_axes_m: Largest residual amplitude of each output DOF [m].
        peak_move_m: Largest |u| during the motion [m].
        settling: :class:`cmrobot.fem.Settling` of the residual (the one settling rule, on the
            envelope), on the time after the motion's end.
        dominant_frequency_hz: Damped frequency of the mode with the largest residual [Hz].
        frequencies_hz: Natural frequencies at the final pose [Hz].
        n_modes: Modes superposed; stage_poses: the samples whose modes were used.
        damping, tolerance_m, record_after_s: The settings.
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
    stage_poses: tuple
    damping: fem.RayleighDamping
    tolerance_m: float
    record_after_s: float
    final_state: ModalState | None = None


def check_time(t_s, n_rows: int | None = None) -> tuple[np.ndarray, float]:
    """The sample times as an array and their uniform step [s] (InputError otherwise)."""
    t = np.asarray(t_s, float).reshape(-1)
    if t.size < 3 or not np.all(np.isfinite(t)):
        raise InputError(f"t_s must be at least 3 finite sample times [s], got {t.size}")
    d = np.diff(t)
    dt = float(d.mean())
    if not dt > 0 or np.abs(d - dt).max() > UNIFORM_RTOL * dt:
        raise InputError(f"t_s must be increasing with a uniform step (within {UNIFORM_RTOL:g} relative); its steps span "
                         f"{d.min():.6g}..{d.max():.6g} s. Resample the move on a uniform grid")
    if n_rows is not None and n_rows != t.size:
        raise InputError(f"the move has {n_rows} samples but t_s has {t.size}")
    return t, dt


def check_options(damping, tolerance_m, n_modes, record_after_s) -> fem.RayleighDamping:
    """InputError for a bad damping, tolerance, number of modes or record length."""
    if not isinstance(damping, fem.RayleighDamping):
        raise InputError(f"damping = {damping!r} must be a fem.RayleighDamping")
    if not (np.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(f"tolerance_m = {tolerance_m!r} m must be finite and > 0 (default {DEFAULT_TOLERANCE_M} m = 0.1 mm)")
    if not isinstance(n_modes, (int, np.integer)) or isinstance(n_modes, bool) or not 1 <= n_modes <= 200:
        raise InputError(f"n_modes = {n_modes!r} must be an integer in [1, 200]")
    if record_after_s is not None and not (np.isfinite(record_after_s) and 0 < record_after_s <= MAX_RECORD_S):
        raise InputError(f"record_after_s = {record_after_s!r} s must be in (0, {MAX_RECORD_S:g}] s (None: automatic)")
    return damping


def respond(stages: Sequence[Stage], loads: ModalLoads, t: np.ndarray, dt: float, out_rows: np.ndarray, *,
            damping: fem.RayleighDamping, tolerance_m: float, record_after_s: float | None,
            min_record_after_s: float = 0.0, rotations: tuple[np.ndarray, np.ndarray] | None = None,
            initial: ModalState | None = None, path: np.ndarray | None = None) -> FrameMoveResponse:
    """The response through the motion and after it (module docstring); the last stage must
    be the final pose's (``stages[-1].pose == t.size - 1``) for the free decay. The record
    after the motion: ``record_after_s``, or (None) long enough for the settling rule and at
    least ``min_record_after_s`` [s]. ``rotations``: (world rotation of every body at each
    sample (n_t, n_bodies, 3, 3), body of each node (N,)) for a structure whose parts turn;
    ``initial``: the vibration of an earlier motion that ended at the first pose (None: at rest)."""
    move, q, v = _integrate(stages, loads, t.size, out_rows, dt, damping, rotations, initial, path)
    last = stages[-1]
    Z, s = _free_decay(last, q, v, out_rows, damping)
    contrib = np.linalg.norm(Z, axis=0)
    k = int(np.argmax(contrib)) if contrib.size else 0
    f_dom = float(abs(s[k].imag) / (2 * np.pi)) if contrib.size else float("nan")
    period = 1.0 / f_dom if f_dom > 0 else float("nan")
    after = max(_record_length(Z, s, tolerance_m, period), min_record_after_s) if record_after_s is None else float(record_after_s)
    n_after = int(np.ceil(after / dt - 1e-9))
    tau = dt * np.arange(n_after + 1)
    phasor = Z @ np.exp(np.outer(s, tau))  # (n_out, n_after + 1)
    free = phasor.real.T
    envelope = np.sqrt((np.abs(phasor) ** 2).sum(axis=0))
    if not np.isfinite(period) and envelope.max() > tolerance_m:
        period = 1.0 / max(float((-s.real).min()), 1e-9)  # overdamped only: its slowest decay time [s]
    settling = fem.settling_time(tau, envelope, tolerance_m=tolerance_m, period_s=period)  # the one rule
    t_rec = np.concatenate([t, t[-1] + tau[1:]])
    disp = np.concatenate([move, free[1:]])
    freqs = np.sqrt(last.omega2) / (2 * np.pi)
    return FrameMoveResponse(t_rec, disp, float(t[-1]), envelope, float(envelope.max()), np.abs(phasor).max(axis=1),
                             float(np.linalg.norm(move, axis=1).max()), settling, f_dom, freqs, int(last.omega2.size),
                             tuple(int(st.pose) for st in stages), damping, float(tolerance_m), float(after),
                             ModalState(last, q, v, damping))


@translate_fem_errors
def frame_move_response(system: fem.AssembledSystem, t_s, rigid_accel_full, *, outputs: Sequence[tuple[int, str]],
                        damping: fem.RayleighDamping, tolerance_m: float = DEFAULT_TOLERANCE_M,
                        n_modes: int = 16, record_after_s: float | None = None) -> FrameMoveResponse:
    """KED of a fem model whose matrices do not change along the motion (e.g. a link in the
    frame of its hub): the elastic response of ``outputs`` to ``f = -M a_rigid(t)``, from
    rest, and its free decay after the motion, by :func:`respond` on one stage.

    Args:
        system: The assembled model (its axes: those ``rigid_accel_full`` is expressed in).
        t_s: Uniform sample times [s].
        rigid_accel_full: Rigid acceleration of every full DOF at each sample, (n_t, 6 n_nodes)
            [m/s^2, rad/s^2].
        outputs: ``(node, dof)`` pairs, e.g. ``[(tip, "uy")]``.
        damping: Rayleigh damping; tolerance_m: settling tolerance [m]; n_modes: modes kept;
            record_after_s: record after the motion [s] (None: automatic).
    """
    accel = np.asarray(rigid_accel_full, float)
    t, dt = check_time(t_s, accel.shape[0])
    damping = check_options(damping, tolerance_m, n_modes, record_after_s)
    if accel.ndim != 2 or accel.shape[1] != system.n_full_dof or not np.all(np.isfinite(accel)):
        raise InputError(f"rigid_accel_full must be finite, shape (n_t, {system.n_full_dof}); got {accel.shape}")
    rows = np.array([system.dof_index(n, d) for n, d in outputs], dtype=int)
    with blas_threads(1):
        only = stage(0, t.size - 1, system, n_modes)
        modal = -(accel @ (only.mass_full @ only.modes_full))  # (n_t, m)

        def loads(st, first, stop):
            return modal[first : stop + 1], np.zeros_like(modal[first : stop + 1])

        return respond([only], loads, t, dt, rows, damping=damping, tolerance_m=tolerance_m, record_after_s=record_after_s)
