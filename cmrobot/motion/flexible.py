"""The flexible response of the arm to a move (kineto-elastodynamics, frozen structure).

The rigid motion (closed loops, :class:`~cmrobot.motion.batch_dynamics.BatchLoopDynamics`)
gives every body's acceleration field. Each beam node rides on a rigid body: its rigid
translational acceleration is ``a_b + alpha_b x r + omega_b x (omega_b x r)`` and its
angular acceleration ``alpha_b``. The elastic deflection ``u`` is that of the beam model
at the end pose of the move (the structure the gripper releases on; the frequencies change
by about 2 % over the workspace), loaded by gravity and the d'Alembert forces of the rigid
motion, both turned into the structure's frame body by body (``R_b(end) R_b(t)^T``):

    M u_ddot + C u_dot + K u = M (g_field(t) - a_field(t))

(the members' consistent mass matrix applied to the nodal fields; each lumped body -- motor,
gripper, payload -- with its exact force and moment about its node, from its own body's
motion, so a gripper turning on the end member and the centripetal part of an offset are in). The structure starts in static equilibrium under the
first sample's gravity; the reported deflection is ``u`` minus the static gravity sag of
the same instant (so it is zero at rest before the move and decays to zero after it).

Modal superposition on the lowest ``n_modes`` mass-normalised modes, each step integrated
exactly for a piecewise-linear load (:func:`cmrobot.fem.modal_integration.modal_step_matrices`);
after the move the modal state decays freely in closed form. The settling time is when an
upper envelope of the residual, ``sum_k |S phi_k| A_k exp(-zeta_k omega_k t)`` with ``A_k``
the amplitude of mode k at the end of the move, falls below the tolerance (an envelope,
not the last sample). :func:`newmark_reference` integrates the full beam model with Newmark
on the same loads (the check of the tests).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cmrobot import fem
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, _beam_engine, beam_model_at
from cmrobot.errors import InputError, translate_fem_errors
from cmrobot.fem.modal_integration import _modal_histories, modal_step_matrices
from cmrobot.fem.newmark import newmark_full
from cmrobot.motion.inverse_dynamics import _engine
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Robot

__all__ = ["DEFAULT_TOLERANCE_M", "BodyLoads", "FlexibleResponse", "MoveLoads", "flexible_response", "move_loads", "newmark_reference"]

#: Default settling tolerance of A13 [m] (+-0.1 mm).
DEFAULT_TOLERANCE_M = 1e-4
#: Longest residual record [s].
MAX_RESIDUAL_S = 30.0


@dataclass(frozen=True)
class FlexibleResponse:
    """A13's elastic deflection during and after a move.

    Attributes:
        config: Configuration name.
        t_s: Times [s] from the start of the move, (n,) (the move's samples, then the residual).
        deflection_m: A13's deflection from its static gravity sag, structure axes at the end
            pose (world axes there) [m], (n, 3).
        move_end_s: Time the move ends [s].
        peak_during_m: Largest |deflection| during the move [m].
        peak_residual_m: Largest |deflection| from the move's last sample on [m] (sampled).
        settle_s: Time after the move's end until the envelope stays within the tolerance [s].
        tolerance_m: The settling tolerance [m].
        frequencies_hz: Natural frequencies of the modes used [Hz].
        settings: n_modes, damping, locked, rates.
        loads: The (structure, full load fields) for checks (not for users).
    """

    config: str
    t_s: np.ndarray
    deflection_m: np.ndarray
    move_end_s: float
    peak_during_m: float
    peak_residual_m: float
    settle_s: float
    tolerance_m: float
    frequencies_hz: np.ndarray
    settings: dict = field(default_factory=dict)
    loads: object = field(default=None, repr=False)

    def residual_dict(self) -> dict:
        """JSON-ready residual summary (SI units)."""
        return {"peak_m": self.peak_residual_m, "settle_s": self.settle_s, "tolerance_m": self.tolerance_m,
                "peak_during_move_m": self.peak_during_m, "envelope": "sum of modal amplitude bounds",
                "modes": int(self.frequencies_hz.size), "first_frequency_hz": float(self.frequencies_hz[0])}


@dataclass(frozen=True)
class BodyLoads:
    """The rigid motion of one body carrying beam nodes, in its own frame at each sample.

    Attributes:
        nodes: Beam nodes on the body, (k,).
        local_m: Their positions in the body's frame [m], (k, 3).
        turn_end: The body's rotation at the end pose (body -> structure axes), (3, 3).
        accel: Origin acceleration in body axes [m/s^2], (n, 3).
        field: ``[alpha]x + [omega]x [omega]x`` in body axes [1/s^2], (n, 3, 3): a node at
            ``l`` accelerates by ``accel + field l``.
        alpha: Angular acceleration in body axes [rad/s^2], (n, 3).
        gravity: Gravity in body axes [m/s^2], (n, 3).
    """

    nodes: np.ndarray
    local_m: np.ndarray
    turn_end: np.ndarray
    accel: np.ndarray
    field: np.ndarray
    alpha: np.ndarray
    gravity: np.ndarray


@dataclass(frozen=True)
class MoveLoads:
    """The structure at the end pose and the rigid motion of the bodies carrying it.

    Attributes:
        system: Assembled beam model at the end pose.
        end_node: A13's node.
        bodies: One :class:`BodyLoads` per body carrying nodes.
        t_s: Sample times [s].
        mass_elements: The full mass matrix without the lumped bodies (the members' own).
        lumped: ``(node, load, gravity)`` of every lumped body: its exact d'Alembert +
            gravity force and moment about its node, and gravity alone, structure axes,
            each (n, 6).
    """

    system: object
    end_node: int
    bodies: tuple
    t_s: np.ndarray
    mass_elements: object = None
    lumped: tuple = ()

    def fields(self) -> tuple[np.ndarray, np.ndarray]:
        """Full-DOF acceleration and gravity fields in structure axes, each (n_full, n)."""
        n_t, n_full = self.t_s.size, self.system.n_full_dof
        accel = np.zeros((n_t, n_full // 6, 6))
        grav = np.zeros_like(accel)
        for b in self.bodies:
            local = b.accel[:, None, :] + np.einsum("nij,kj->nki", b.field, b.local_m)
            accel[:, b.nodes, :3] = local @ b.turn_end.T
            accel[:, b.nodes, 3:] = (b.alpha @ b.turn_end.T)[:, None, :]
            grav[:, b.nodes, :3] = (b.gravity @ b.turn_end.T)[:, None, :]
        return accel.reshape(n_t, -1).T, grav.reshape(n_t, -1).T

    def loads_full(self) -> tuple[np.ndarray, np.ndarray]:
        """Gravity + d'Alembert loads and gravity alone on every full DOF [N, N m], each
        (n_full, n): the members' consistent mass on the nodal fields, the lumped bodies exact."""
        accel, grav = self.fields()
        mass = self.mass_elements
        gravity = np.asarray(mass @ grav)
        load = gravity - np.asarray(mass @ accel)
        for node, body_load, body_gravity in self.lumped:
            load[6 * node : 6 * node + 6] += body_load.T
            gravity[6 * node : 6 * node + 6] += body_gravity.T
        return load, gravity

    def modal_loads(self, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``W`` applied to :meth:`loads_full`, each (m, n), for ``W`` (m, n_full) -- without
        forming the full fields: each body's nodal field is linear in its accel, field and alpha."""
        WM = np.asarray((self.mass_elements.T @ W.T).T)  # (m, n_full)
        m = W.shape[0]
        load = np.zeros((m, self.t_s.size))
        gravity = np.zeros_like(load)
        for node, body_load, body_gravity in self.lumped:
            load += W[:, 6 * node : 6 * node + 6] @ body_load.T
            gravity += W[:, 6 * node : 6 * node + 6] @ body_gravity.T
        for b in self.bodies:
            trans = np.stack([WM[:, 6 * k : 6 * k + 3] for k in b.nodes])  # (k, m, 3)
            rot = np.stack([WM[:, 6 * k + 3 : 6 * k + 6] for k in b.nodes])
            u_a = np.einsum("kmi,ij->mj", trans, b.turn_end)
            q = np.einsum("kmi,ij,kl->mjl", trans, b.turn_end, b.local_m).reshape(m, 9)
            u_alpha = np.einsum("kmi,ij->mj", rot, b.turn_end)
            g = u_a @ b.gravity.T
            gravity += g
            load += g - (u_a @ b.accel.T + q @ b.field.reshape(-1, 9).T + u_alpha @ b.alpha.T)
        return load, gravity


def _skew(v: np.ndarray) -> np.ndarray:
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


@translate_fem_errors
def move_loads(robot: Robot, trajectory: Trajectory, *, locked: bool = False) -> MoveLoads:
    """The beam model at the move's end pose and the rigid motion loading it (module docstring)."""
    twin, batch, start = _engine(robot, trajectory.theta_rad[0])
    qs, _ = close_sequence(twin.solver, trajectory.theta_rad, start=start)
    rot, pos, omega, alpha, acc = batch.body_motion(qs, trajectory.theta_dot_rad_s, trajectory.theta_ddot_rad_s2)
    # the beam model built and checked once per robot (shared with natural_frequencies),
    # turned to the end pose with the bodies that carry it
    key = (locked, (), (), "timoshenko")
    beam, assembler = _beam_engine(robot, key, lambda r, p: beam_model_at(r, p, locked=locked))
    system = assembler.assemble(beam.geometry_at(qs[-1], twin.model.createData()))
    n_t = trajectory.n_samples
    bodies = []
    for body in np.unique(beam.node_bodies):
        nodes = np.flatnonzero(beam.node_bodies == body)
        if body == 0:
            zero = np.zeros((n_t, 3))
            bodies.append(BodyLoads(nodes, beam.node_local_m[nodes], np.eye(3), zero, np.zeros((n_t, 3, 3)), zero,
                                    np.broadcast_to(batch.gravity, (n_t, 3))))
            continue
        r_t = rot[body]

        def to_body(v, r_t=r_t):
            return np.einsum("nji,nj->ni", r_t, v)  # R^T v

        w, al = to_body(omega[body]), to_body(alpha[body])
        sw = _skew(w)
        bodies.append(BodyLoads(nodes, beam.node_local_m[nodes], r_t[-1].copy(), to_body(acc[body]), _skew(al) + sw @ sw, al,
                                to_body(np.broadcast_to(batch.gravity, (n_t, 3)))))
    mass_elements, lumped = _lumped_loads(beam, system, rot, pos, omega, alpha, acc, batch.gravity)
    return MoveLoads(system, beam.end_node, tuple(bodies), trajectory.t_s, mass_elements, lumped)


def _lumped_loads(beam, system, rot, pos, omega, alpha, acc, g):
    """The members' mass matrix (the full one less the lumped bodies' 6 x 6 blocks at the end
    pose) and every lumped body's exact load on its node, in the node body's structure axes:
    force ``m (g - a_com)`` with ``a_com`` from the lumped body's own motion (a gripper turning
    on the end member included) and moment ``d x F - (I alpha + omega x I omega)`` about the node."""
    import scipy.sparse as sp

    rows, cols, vals, lumped = [], [], [], []
    for i, item in enumerate(beam.frame.masses):
        node, body, m = item.node, int(beam.mass_bodies[i]), float(item.mass_kg)
        carrier = int(beam.node_bodies[node])
        r_b, r_n = rot[body], rot[carrier]
        com = pos[body] + np.einsum("nij,j->ni", r_b, beam.mass_local_com_m[i])
        where = pos[carrier] + np.einsum("nij,j->ni", r_n, beam.node_local_m[node])
        lever = com - pos[body]
        w, al = omega[body], alpha[body]
        a_com = acc[body] + np.cross(al, lever) + np.cross(w, np.cross(w, lever))
        inertia = np.einsum("nij,jk,nlk->nil", r_b, beam.mass_local_inertia_kgm2[i], r_b)
        d = com - where
        force_g = np.broadcast_to(m * g, d.shape)
        force = force_g - m * a_com
        euler = np.einsum("nij,nj->ni", inertia, al) + np.cross(w, np.einsum("nij,nj->ni", inertia, w))
        turn = np.einsum("ij,nkj->nik", r_n[-1], r_n)  # the node body's R(end) R(t)^T
        load = np.concatenate([np.einsum("nij,nj->ni", turn, force), np.einsum("nij,nj->ni", turn, np.cross(d, force) - euler)], axis=1)
        gravity = np.concatenate([np.einsum("nij,nj->ni", turn, force_g), np.einsum("nij,nj->ni", turn, np.cross(d, force_g))], axis=1)
        lumped.append((node, load, gravity))
        # its 6 x 6 block at the end pose (fem.NodalMass.block), taken out of the full mass matrix
        dx = np.array([[0, -d[-1, 2], d[-1, 1]], [d[-1, 2], 0, -d[-1, 0]], [-d[-1, 1], d[-1, 0], 0]])
        block = np.block([[m * np.eye(3), -m * dx], [m * dx, inertia[-1] - m * dx @ dx]])
        idx = 6 * node + np.arange(6)
        rows.append(np.repeat(idx, 6))
        cols.append(np.tile(idx, 6))
        vals.append(block.ravel())
    n = system.n_full_dof
    if not rows:
        return system.mass_full, tuple(lumped)
    blocks = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return (system.mass_full - blocks).tocsr(), tuple(lumped)


def _output(system, node: int) -> np.ndarray:
    return system.output_matrix([(node, "ux"), (node, "uy"), (node, "uz")])


@translate_fem_errors
def flexible_response(robot: Robot, trajectory: Trajectory, *, n_modes: int = 30, damping: fem.RayleighDamping = DEFAULT_DAMPING,
                      tolerance_m: float = DEFAULT_TOLERANCE_M, residual_s: float | None = None, locked: bool = False) -> FlexibleResponse:
    """A13's elastic response to ``trajectory`` (see the module docstring).

    Args:
        robot: The robot (with its payload: it is in the beam model too).
        trajectory: The move, uniformly sampled (its last step may be shorter).
        n_modes: Modes kept (1-200).
        damping: Rayleigh damping (default 2 % at 5 and 60 Hz).
        tolerance_m: Settling tolerance of A13 [m] (> 0; default 0.1 mm).
        residual_s: Residual record after the move [s] (default: until settled + 0.5 s, at
            most 30 s), sampled at the move's rate.
        locked: Actuated joints rigid (default: the reducers' torsional stiffness).

    Raises:
        InputError: a bad number of modes, tolerance or residual length, or a trajectory
            that is not uniformly sampled.
    """
    if not (isinstance(n_modes, (int, np.integer)) and 1 <= n_modes <= 200):
        raise InputError(f"n_modes = {n_modes!r} must be an integer in [1, 200]")
    if not (np.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(f"tolerance_m = {tolerance_m!r} m must be finite and > 0 (default 1e-4 m = 0.1 mm)")
    t = trajectory.t_s
    if t.size < 3:
        raise InputError(f"the move has {t.size} samples; the flexible response needs at least 3")
    dt = float(t[1] - t[0])
    steps = np.diff(t)
    if not np.allclose(steps[:-1], dt, rtol=1e-9, atol=0):
        raise InputError("the flexible response needs a uniformly sampled move (its last step may be shorter)")
    loads = move_loads(robot, trajectory, locked=locked)
    system = loads.system
    modal = fem.modal_analysis(system, int(n_modes))
    phi = np.asarray(modal.modes_reduced)
    k = np.clip(np.asarray(modal.eigenvalues_rad2_s2), 0.0, None)
    c = damping.alpha_per_s + damping.beta_s * k
    W = np.asarray((system.transform @ phi).T)  # (m, n_full): the modal projection of a full load
    p, pg = loads.modal_loads(W)
    out = _output(system, loads.end_node) @ phi  # (3, m)
    x = np.stack([pg[:, 0] / k, np.zeros(k.size)], axis=1)  # static under the first gravity
    eta, eta_dot = _integrate(k, c, t, p, x)
    d = eta - (pg / k[:, None]).T  # dynamic part: minus the static gravity sag of each instant
    during = d @ out.T
    # free decay after the move, in closed form
    sigma = 0.5 * c
    wd = np.sqrt(np.maximum(k - sigma**2, 1e-300))
    d0, v0 = d[-1], eta_dot[-1]
    amplitude = np.sqrt(d0**2 + ((v0 + sigma * d0) / wd) ** 2)
    weight = np.linalg.norm(out, axis=0) * amplitude

    def envelope(tau):
        return np.exp(-np.outer(np.atleast_1d(tau), sigma)) @ weight

    settle = _settle_time(envelope, float(tolerance_m), float(sigma.min()))
    if residual_s is None:
        residual_s = min(MAX_RESIDUAL_S, settle + 0.5)
    if not (np.isfinite(residual_s) and 0 <= residual_s <= MAX_RESIDUAL_S):
        raise InputError(f"residual_s = {residual_s!r} s must be in [0, {MAX_RESIDUAL_S:g}] s")
    tau = np.arange(1, int(np.floor(residual_s / dt)) + 1) * dt
    decay = np.exp(-np.outer(tau, sigma))
    modal_after = decay * (d0 * np.cos(np.outer(tau, wd)) + (v0 + sigma * d0) / wd * np.sin(np.outer(tau, wd)))
    after = modal_after @ out.T
    times = np.concatenate([t, t[-1] + tau])
    deflection = np.concatenate([during, after])
    norm_during = np.linalg.norm(during, axis=1)
    norm_after = np.linalg.norm(after, axis=1) if after.size else np.zeros(1)
    return FlexibleResponse(
        robot.config, times, deflection, float(t[-1]), float(norm_during.max()), float(max(norm_after.max(), np.linalg.norm(during[-1]))),
        settle, float(tolerance_m), np.sqrt(k) / (2 * np.pi),
        {"n_modes": int(n_modes), "damping": {"alpha_per_s": damping.alpha_per_s, "beta_s": damping.beta_s}, "locked": locked,
         "structure": "beam model at the end pose of the move", "dt_s": dt},
        loads,
    )


def _integrate(k: np.ndarray, c: np.ndarray, t: np.ndarray, p: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Modal displacements and velocities (n, m) for the loads ``p`` (m, n), piecewise linear
    between the samples, integrated exactly: the uniform steps as one IIR filter per mode
    (:mod:`cmrobot.fem.modal_integration`), a shorter last step by its own step matrices."""
    steps = np.diff(t)
    dt = float(steps[0])
    uniform = t.size if np.isclose(steps[-1], dt, rtol=1e-9, atol=0) else t.size - 1
    E, G0, G1 = modal_step_matrices(k, c, dt, "exact")
    eta = np.empty((t.size, k.size))
    eta_dot = np.empty_like(eta)
    for i in range(k.size):
        eta[:uniform, i] = _modal_histories(E, G0, G1, x0, p[i, :uniform], 0, i)
        eta_dot[:uniform, i] = _modal_histories(E, G0, G1, x0, p[i, :uniform], 1, i)
    if uniform < t.size:
        E, G0, G1 = modal_step_matrices(k, c, float(steps[-1]), "exact")
        x = np.stack([eta[-2], eta_dot[-2]], axis=1)
        x = np.einsum("mij,mj->mi", E, x) + G0 * p[:, -2, None] + G1 * p[:, -1, None]
        eta[-1], eta_dot[-1] = x[:, 0], x[:, 1]
    return eta, eta_dot


def _settle_time(envelope, tolerance_m: float, slowest_decay_per_s: float) -> float:
    """Smallest tau >= 0 with envelope(tau) <= tolerance (the envelope decreases)."""
    if envelope(0.0)[0] <= tolerance_m:
        return 0.0
    hi = 1.0
    while envelope(hi)[0] > tolerance_m:
        hi *= 2.0
        if hi > 1e4:
            raise InputError(f"the residual does not settle to {tolerance_m:g} m (slowest decay {slowest_decay_per_s:g} 1/s)")
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if envelope(mid)[0] > tolerance_m else (lo, mid)
    return hi


def newmark_reference(response: FlexibleResponse, damping: fem.RayleighDamping = DEFAULT_DAMPING, substeps: int = 8) -> np.ndarray:
    """A13's deflection (n, 3) [m] at ``response.t_s`` by Newmark (average acceleration) on
    the full beam model with the same loads (linearly interpolated on a uniform grid of
    ``substeps`` steps per sample; constant after the move), minus the exact static
    gravity sag."""
    loads = response.loads
    system = loads.system
    t = response.t_s
    load_full, gravity_full = loads.loads_full()
    load = np.empty((load_full.shape[0], t.size))
    n_move = loads.t_s.size
    load[:, :n_move] = load_full
    load[:, n_move:] = load_full[:, -1:]
    h = float(t[1] - t[0]) / substeps
    fine_t = np.arange(int(np.ceil((t[-1] - t[0]) / h - 1e-9)) + 1) * h + t[0]
    fine = _interp_rows(t, load, fine_t)
    F = system.transform.T.toarray()  # reduced load = T^T f_full
    S = _output(system, loads.end_node)
    factor = system.stiffness_factor
    q0 = factor.solve(F @ gravity_full[:, 0])
    y, _ = newmark_full(system, damping, F, fine, q0, np.zeros_like(q0), h, 0.5, 0.25, S, False, "auto")
    y = np.stack([np.interp(t, fine_t, y[:, i]) for i in range(3)], axis=1)
    gravity = np.empty_like(load)
    gravity[:, :n_move] = gravity_full
    gravity[:, n_move:] = gravity_full[:, -1:]
    sag = (S @ factor.solve(F @ gravity)).T
    return y - sag


def _interp_rows(t: np.ndarray, values: np.ndarray, fine_t: np.ndarray) -> np.ndarray:
    """Linear interpolation of every row of ``values`` (k, n) from ``t`` to ``fine_t``."""
    idx = np.clip(np.searchsorted(t, fine_t, side="right") - 1, 0, t.size - 2)
    w = (fine_t - t[idx]) / (t[idx + 1] - t[idx])
    return values[:, idx] * (1 - w) + values[:, idx + 1] * w
