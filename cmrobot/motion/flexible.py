"""The flexible response of the arm to a move (kineto-elastodynamics on the modes along the path).

The rigid motion (closed loops, :class:`~cmrobot.motion.batch_dynamics.BatchLoopDynamics`)
gives every body's acceleration field. Each beam node rides on a rigid body: its rigid
translational acceleration is ``a_b + alpha_b x r + omega_b x (omega_b x r)`` and its
angular acceleration ``alpha_b``. The elastic deflection ``u`` of the beam model obeys

    M u_ddot + C u_dot + K u = f_gravity(t) + f_dAlembert(t)

with the members' consistent mass matrix applied to the nodal fields and each lumped body
(motor, gripper, payload) loaded exactly: its force ``m (g - a_com)`` and moment
``d x F - (I alpha + omega x I omega)`` about its node from its own body's motion (the
centripetal part of an offset COM and a gripper turning on the end member included).

The one engine, :func:`cmrobot.dynamics.move_response.respond`, integrates it on the modes of
the instantaneous structure: the beam model is assembled at a few poses along the path
(:func:`stage_poses`: wherever A13's static flexibility on the modes has changed by more
than :data:`STRUCTURE_TOLERANCE` since the last set of modes, or the phase the significant
modes' ringing would gather on the frequencies' curvature exceeds :data:`PHASE_TOLERANCE_RAD`,
found by bisection, and at the end pose, whose modes carry the free decay), the modes ride
rigidly with their bodies in between (co-rotational: the loads of every body turned back to
the stage's pose, ``R_b(pose) R_b(t)^T``) and drift linearly toward the paired modes of the
neighbouring sets (frequencies, modal loads, A13's participation), and each step is
integrated exactly for a piecewise-linear load.
The structure starts in static equilibrium under the first sample's gravity, plus the
vibration an earlier move left at the same pose if one is given (``initial``: the previous
move's :attr:`FlexibleResponse.final_state`; a pallet cycle's lower leg starts with the
traverse's ringing); the reported
deflection is ``u`` minus the quasi-static gravity sag of the same instant (zero at rest
before the move, decaying to zero after it), in world axes (turned with A13's body).

The settling time is :func:`cmrobot.fem.settling_time` (the one rule) on the analytic
envelope of the free decay after the move (the modulus of the complex modal sum, an upper
bound of |u| at every instant), on a record that runs on past the settling instant
(``fem.MIN_PERIODS_AFTER`` dominant periods). :func:`newmark_reference` integrates the full
beam model, frozen at the end pose, with Newmark on the same loads (the check of the tests).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from cmrobot import fem
from cmrobot.dynamics import move_response as engine
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, _beam_engine, beam_model_at
from cmrobot.errors import InputError, translate_fem_errors
from cmrobot.fem._threads import blas_threads
from cmrobot.fem.newmark import newmark_full
from cmrobot.motion.inverse_dynamics import _engine
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Robot

__all__ = ["DEFAULT_N_MODES", "DEFAULT_TOLERANCE_M", "PHASE_TOLERANCE_RAD", "STRUCTURE_TOLERANCE", "BodyMotion", "FlexibleResponse", "LumpedLoad",
           "MoveLoads", "flexible_response", "move_loads", "newmark_along_path", "newmark_reference", "stage_poses"]

#: Default settling tolerance of A13 [m] (+-0.1 mm).
DEFAULT_TOLERANCE_M = engine.DEFAULT_TOLERANCE_M
#: Longest residual record [s].
MAX_RESIDUAL_S = engine.MAX_RECORD_S
#: Modes superposed by default (the lowest; see the convergence test in tests/motion/test_flexible.py).
DEFAULT_N_MODES = 16
#: New modes along the path once A13's static flexibility on the modes (the 3 x 3 modal sum
#: ``sum_k phi_k(A13) phi_k(A13)^T / omega_k^2``: the frequencies and the shapes where A13
#: sees them) has changed by more than this fraction (Frobenius norm) since the current
#: ones (see :func:`stage_poses`). The budget, measured against a direct Newmark integration
#: with K(t), M(t) re-assembled every sample (tests/motion/test_flexible.py, bar 1 % of the
#: peak, 0.3 s move): 0.17 % A, 0.42 % D at 0.02 with the modes drifting between the sets
#: (piecewise constant: 0.58 / 0.45 %; modes every 3 samples 0.27 / 0.07 %; the former rule,
#: on the frequencies alone at 2 % with the whole quasi-static part re-based at each change of
#: modes, 5.3 % for D; on a 0.6 s move, piecewise constant, 0.63 % / 0.42 % for A / D).
STRUCTURE_TOLERANCE = 0.02
#: New modes along the path also once the phase the significant modes' ringing would gather
#: on the engine's frequencies (linear between the sets: the phase left is the frequencies'
#: curvature, second order in the sets' spacing) exceeds this [rad] (see :func:`stage_poses`):
#: a phase error delta_phi of a ringing of amplitude A is an error of ~ delta_phi A, at most
#: delta_phi of the record's peak; 0.005 rad is half the 1 % budget against the direct Newmark
#: integration, the other half left to the structure's change (0.17-0.42 % of the peak at
#: STRUCTURE_TOLERANCE). Measured on D's loaded lift -> 1 s travel -> lower
#: (tests/design/test_reducer_stiffness.py): 0.18 % of the peak on 17 sets of modes (0.34 % drifting in time
#: instead of along the path; the
#: first-order rule on piecewise-constant modes, |delta omega| dt / 4: 0.21 % on 58; the
#: structure's rule alone 2.57 % on 4).
PHASE_TOLERANCE_RAD = 0.005
#: A mode is significant for the phase rule if it carries at least this fraction of A13's
#: static flexibility on the modes (trace of ``phi_k phi_k^T / omega_k^2`` over the sum's).
SIGNIFICANT_FLEXIBILITY = 0.01


@dataclass(frozen=True)
class FlexibleResponse:
    """A13's elastic deflection during and after a move.

    Attributes:
        config: Configuration name.
        t_s: Times [s] from the start of the move, (n,) (the move's samples, then the residual).
        deflection_m: A13's deflection from its quasi-static gravity sag, world axes (turned
            with A13's body; after the move: the end pose's) [m], (n, 3).
        move_end_s: Time the move ends [s].
        peak_during_m: Largest |deflection| during the move [m].
        peak_residual_m: Largest |deflection| from the move's last sample on [m] (the envelope's maximum).
        settle_s: Time after the move's end until the envelope stays within the tolerance [s]
            (``fem.settling_time`` on the envelope; NaN: not settled within 30 s).
        tolerance_m: The settling tolerance [m].
        frequencies_hz: Natural frequencies of the modes used at the end pose [Hz].
        settings: n_modes, damping, locked, structure_tolerance, stage poses, dt_s.
        loads: The :class:`MoveLoads` (structure along the path, load fields) for checks (not for users).
        settling: The settling rule's record of the residual (``fem.Settling``).
        final_state: The vibration at the move's last sample (``move_response.ModalState``):
            the ``initial`` of a move that follows at once from the end pose.
        stages: The sets of modes along the path (``move_response.Stage``), for ``reuse``.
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
    settling: fem.Settling | None = field(default=None, repr=False)
    final_state: engine.ModalState | None = field(default=None, repr=False)
    stages: tuple = field(default=(), repr=False)

    def residual_dict(self) -> dict:
        """JSON-ready residual summary (SI units; ``settle_s`` None if not settled within the record)."""
        settled = bool(np.isfinite(self.settle_s))
        return {"peak_m": self.peak_residual_m, "settle_s": self.settle_s if settled else None, "tolerance_m": self.tolerance_m,
                "peak_during_move_m": self.peak_during_m, "envelope": "modulus of the complex modal sum (fem.settling_time on it)",
                "modes": int(self.frequencies_hz.size), "first_frequency_hz": float(self.frequencies_hz[0]),
                "mode_sets": len(self.settings.get("stage_poses", ()))}


@dataclass(frozen=True)
class BodyMotion:
    """The rigid motion of one body carrying beam nodes, in its own frame at each sample.

    Attributes:
        body: The body (joint index; 0: the ground).
        nodes: Beam nodes on the body, (k,).
        local_m: Their positions in the body's frame [m], (k, 3).
        accel: Origin acceleration in body axes [m/s^2], (n, 3).
        field: ``[alpha]x + [omega]x [omega]x`` in body axes [1/s^2], (n, 3, 3): a node at
            ``l`` accelerates by ``accel + field l``.
        alpha: Angular acceleration in body axes [rad/s^2], (n, 3).
        gravity: Gravity in body axes [m/s^2], (n, 3).
    """

    body: int
    nodes: np.ndarray
    local_m: np.ndarray
    accel: np.ndarray
    field: np.ndarray
    alpha: np.ndarray
    gravity: np.ndarray


@dataclass(frozen=True)
class LumpedLoad:
    """A lumped body's exact load on its node, in the axes of the node's body (its carrier).

    Attributes:
        node: Its beam node; carrier: the body carrying the node.
        load: d'Alembert + gravity force [N] and moment about the node [N m], (n, 6).
        gravity: Gravity alone, (n, 6).
        mass_kg: Its mass; lever_m: COM - node, world axes [m], (n, 3); inertia_kgm2: about
            its COM, world axes, (n, 3, 3) (its 6 x 6 block of the mass matrix at a pose).
    """

    node: int
    carrier: int
    load: np.ndarray
    gravity: np.ndarray
    mass_kg: float
    lever_m: np.ndarray
    inertia_kgm2: np.ndarray

    def block(self, i: int) -> np.ndarray:
        """Its 6 x 6 block of the full mass matrix at sample ``i`` (``fem.NodalMass.block``)."""
        d, m = self.lever_m[i], self.mass_kg
        dx = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        out = np.empty((6, 6))
        out[:3, :3], out[:3, 3:], out[3:, :3] = m * np.eye(3), -m * dx, m * dx
        out[3:, 3:] = self.inertia_kgm2[i] - m * dx @ dx
        return out


@dataclass(frozen=True, eq=False)
class MoveLoads:
    """The structure along the move and the rigid motion loading it.

    Attributes:
        beam, assembler: The robot's beam model and its assembler (built once per robot);
            data: Pinocchio data for placing the beam model at a pose.
        qs: Closed configurations (n, nq); t_s: sample times [s].
        rotations: World rotation of every body at every sample, (n, n_bodies, 3, 3).
        bodies: One :class:`BodyMotion` per body carrying nodes; lumped: one :class:`LumpedLoad`
            per lumped body; end_node: A13's node. The structures assembled at sample poses
            are kept for the call (:meth:`system_at`).
        trajectory: The move (uniformly sampled) these loads are of.
    """

    beam: object
    assembler: object
    data: object
    qs: np.ndarray
    t_s: np.ndarray
    rotations: np.ndarray
    bodies: tuple
    lumped: tuple
    end_node: int
    trajectory: Trajectory | None = field(default=None, repr=False)
    _systems: dict = field(default_factory=dict, repr=False)
    _modal: dict = field(default_factory=dict, repr=False)
    _stacked: dict = field(default_factory=dict, repr=False)

    @property
    def end_rotations(self) -> np.ndarray:
        """World rotation of A13's body at each sample, (n, 3, 3)."""
        return self.rotations[:, self.beam.node_bodies[self.end_node]]

    def system_at(self, i: int):
        """The assembled beam model at sample ``i`` (kept for the call; the first pose's geometry
        checked, the others placed by the same kinematics: ``assemble(checked=False)``)."""
        i = int(i) % self.t_s.size
        if i not in self._systems:
            self._systems[i] = self.assembler.assemble(self.beam.geometry_at(self.qs[i], self.data), checked=not self._systems)
        return self._systems[i]

    def members_mass(self, system, pose: int):
        """The members' mass matrix at sample ``pose``: the full one less the lumped bodies' blocks."""
        if not self.lumped:
            return system.mass_full
        idx = [6 * b.node + np.arange(6) for b in self.lumped]
        rows = np.concatenate([np.repeat(i, 6) for i in idx])
        cols = np.concatenate([np.tile(i, 6) for i in idx])
        vals = np.concatenate([b.block(pose).ravel() for b in self.lumped])
        n = system.n_full_dof
        return (system.mass_full - sp.csr_matrix((vals, (rows, cols)), shape=(n, n))).tocsr()

    def modal(self, stage: engine.Stage, first: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """Modal loads (total, gravity), each (stop - first + 1, m), on samples first..stop,
        on ``stage``'s modes, every body's load turned to the stage's pose -- without forming
        the full fields: each body's nodal field is linear in its accel, field, alpha and
        gravity, each lumped body's load is given, so the modal loads are one product of the
        stacked series (:meth:`_series`) with their coefficients on the stage's modes. Kept
        per stage and samples (read-only) for a response that reuses these loads and stages."""
        key = (stage, first, stop)  # a Stage hashes by identity
        if key in self._modal:
            return self._modal[key]
        series = self._series()
        m = stage.modes_full.shape[1]
        if ("coefficients", stage) not in self._stacked:  # a stage's are asked for again by its neighbours' stretches
            self._stacked["coefficients", stage] = self._coefficients(stage)
        out = series[first : stop + 1] @ self._stacked["coefficients", stage]  # (n, 2m): total | gravity
        total, gravity = out[:, :m], out[:, m:]
        for a in (total, gravity):
            a.flags.writeable = False
        self._modal[key] = (total, gravity)
        return self._modal[key]

    def _series(self) -> np.ndarray:
        """Every load's history side by side, (n_t, D): per body its accel (3), field (9),
        alpha (3) and gravity (3) in body axes, per lumped body its load (6) and gravity (6)."""
        if "series" not in self._stacked:
            n_t = self.t_s.size
            cols = [c for b in self.bodies for c in (b.accel, b.field.reshape(n_t, 9), b.alpha, b.gravity)]
            cols += [c for b in self.lumped for c in (b.load, b.gravity)]
            self._stacked["series"] = np.ascontiguousarray(np.concatenate(cols, axis=1))
        return self._stacked["series"]

    def _coefficients(self, stage: engine.Stage) -> np.ndarray:
        """The coefficients (D, 2m) of :meth:`_series` in the modal loads on ``stage``'s modes
        (columns: total | gravity), every body turned to the stage's pose. A body's nodes at
        ``l_k`` load with the members' mass ``-M (a + F l_k, alpha) + M (g, 0)``; on a mode
        (rows ``w_k`` of ``M W^T`` at node k, translations and rotations ``w'_k``): ``a`` and
        ``g`` by ``R^T sum_k w_k``, ``F`` by ``R^T sum_k w_k l_k^T``, ``alpha`` by ``R^T sum_k w'_k``,
        every body at once (sums over each body's nodes as one product with :meth:`_sums`)."""
        modes = stage.modes_full
        m = modes.shape[1]
        MW = np.asarray(stage.mass_full @ modes)  # the full mass on the modes, less the lumped blocks: the members'
        for b in self.lumped:  # (M symmetric: W M = (M W^T)^T)
            idx = slice(6 * b.node, 6 * b.node + 6)
            MW[idx] -= b.block(stage.pose) @ modes[idx]
        sums, ids = self._sums()
        n_b = ids.size
        nodal = MW.reshape(-1, 2, 3 * m)  # (N, translation | rotation, 3 m)
        moments = (sums @ nodal[:, 0]).reshape(n_b, 4, 3, m)  # sum_k (1, l_k) w_k per body
        turn_t = np.swapaxes(self.rotations[stage.pose, ids], -1, -2)[:, None]  # (B, 1, 3, 3): R^T
        turned = np.matmul(turn_t, moments)  # (B, 4, 3 j, m)
        spin = np.matmul(turn_t[:, 0], (sums[::4] @ nodal[:, 1]).reshape(n_b, 3, m))  # R^T sum_k w'_k
        body = np.zeros((n_b, 18, 2 * m))
        body[:, 0:3, :m] = -turned[:, 0]
        body[:, 3:12, :m] = -turned[:, 1:].transpose(0, 2, 1, 3).reshape(n_b, 9, m)  # rows j*3 + l
        body[:, 12:15, :m] = -spin
        body[:, 15:18, :m] = turned[:, 0]
        body[:, 15:18, m:] = turned[:, 0]
        lumped = np.zeros((len(self.lumped), 12, 2 * m))
        for i, b in enumerate(self.lumped):
            r_t = self.rotations[stage.pose, b.carrier].T
            w = modes[6 * b.node : 6 * b.node + 6]
            wt = np.concatenate([r_t @ w[:3], r_t @ w[3:]])  # (W R(pose))^T on force and moment
            lumped[i, :6, :m] = wt
            lumped[i, 6:, m:] = wt
        return np.concatenate([body.reshape(-1, 2 * m), lumped.reshape(-1, 2 * m)])

    def _sums(self) -> tuple[np.ndarray, np.ndarray]:
        """The sums over each body's nodes, (4 B, N) (per body: its nodes' 1 and ``l_k`` [m]),
        and the bodies, (B,)."""
        if "sums" not in self._stacked:
            n_nodes = self.beam.node_bodies.size
            sums = np.zeros((4 * len(self.bodies), n_nodes))
            for i, b in enumerate(self.bodies):
                sums[4 * i, b.nodes] = 1.0
                sums[4 * i + 1 : 4 * i + 4, b.nodes] = b.local_m.T
            self._stacked["sums"] = (sums, np.array([b.body for b in self.bodies], dtype=int))
        return self._stacked["sums"]

    def loads_full(self, pose: int = -1) -> tuple[np.ndarray, np.ndarray]:
        """Gravity + d'Alembert loads and gravity alone on every full DOF [N, N m], each
        (n_full, n), turned to the structure's axes at sample ``pose``: the members'
        consistent mass (at that pose) on the full nodal fields, the lumped bodies exact."""
        n_t = self.t_s.size
        system = self.system_at(pose)
        accel = np.zeros((n_t, system.n_full_dof // 6, 6))
        grav = np.zeros_like(accel)
        for b in self.bodies:
            turn = self.rotations[pose, b.body]
            local = b.accel[:, None, :] + np.einsum("nij,kj->nki", b.field, b.local_m)
            accel[:, b.nodes, :3] = local @ turn.T
            accel[:, b.nodes, 3:] = (b.alpha @ turn.T)[:, None, :]
            grav[:, b.nodes, :3] = (b.gravity @ turn.T)[:, None, :]
        mass = self.members_mass(system, pose % n_t)
        gravity = np.asarray(mass @ grav.reshape(n_t, -1).T)
        load = gravity - np.asarray(mass @ accel.reshape(n_t, -1).T)
        for b in self.lumped:
            turn = np.kron(np.eye(2), self.rotations[pose, b.carrier])
            load[6 * b.node : 6 * b.node + 6] += turn @ b.load.T
            gravity[6 * b.node : 6 * b.node + 6] += turn @ b.gravity.T
        return load, gravity


def _skew(v: np.ndarray) -> np.ndarray:
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


def _to_body(r_t: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.matmul(v[:, None, :], r_t)[:, 0]  # R^T v, as v^T R


@translate_fem_errors
def move_loads(robot: Robot, trajectory: Trajectory, *, locked: bool = False) -> MoveLoads:
    """The beam model along the move and the rigid motion loading it (module docstring)."""
    twin, batch, start = _engine(robot, trajectory.theta_rad[0])
    qs, _ = close_sequence(twin.solver, trajectory.theta_rad, start=start)
    rot, pos, omega, alpha, acc = batch.body_motion(qs, trajectory.theta_dot_rad_s, trajectory.theta_ddot_rad_s2)
    beam, assembler = _beam(robot, locked)
    n_t = trajectory.n_samples
    n_bodies = int(max(max(rot), beam.node_bodies.max(), beam.mass_bodies.max())) + 1
    rotations = np.broadcast_to(np.eye(3), (n_t, n_bodies, 3, 3)).copy()
    for body, r in rot.items():
        rotations[:, body] = r
    g = np.broadcast_to(batch.gravity, (n_t, 3))
    bodies = []
    for body in np.unique(beam.node_bodies):
        nodes = np.flatnonzero(beam.node_bodies == body)
        if body == 0:
            zero = np.zeros((n_t, 3))
            bodies.append(BodyMotion(0, nodes, beam.node_local_m[nodes], zero, np.zeros((n_t, 3, 3)), zero, g))
            continue
        r_t = rotations[:, body]
        w, al = _to_body(r_t, omega[body]), _to_body(r_t, alpha[body])
        sw = _skew(w)
        bodies.append(BodyMotion(int(body), nodes, beam.node_local_m[nodes], _to_body(r_t, acc[body]), _skew(al) + sw @ sw, al,
                                 _to_body(r_t, g)))
    lumped = tuple(_lumped_load(beam, i, rotations, pos, omega, alpha, acc, batch.gravity) for i in range(len(beam.frame.masses)))
    return MoveLoads(beam, assembler, twin.model.createData(), qs, trajectory.t_s, rotations, tuple(bodies), lumped, beam.end_node,
                     trajectory)


def _beam(robot: Robot, locked: bool):
    """The robot's beam model and its assembler, built and checked once per robot (shared with natural_frequencies)."""
    return _beam_engine(robot, (locked, (), (), "timoshenko"), lambda r, p: beam_model_at(r, p, locked=locked))


def _lumped_load(beam, i: int, rotations, pos, omega, alpha, acc, g) -> LumpedLoad:
    """Lumped body ``i``'s exact load on its node, in its carrier's axes: force ``m (g - a_com)``
    with ``a_com`` from the lumped body's own motion (a gripper turning on the end member
    included) and moment ``d x F - (I alpha + omega x I omega)`` about the node."""
    item = beam.frame.masses[i]
    node, body, m = item.node, int(beam.mass_bodies[i]), float(item.mass_kg)
    carrier = int(beam.node_bodies[node])
    r_b, r_n = rotations[:, body], rotations[:, carrier]
    zero = np.zeros((r_b.shape[0], 3))
    p_b, p_n = pos.get(body, zero), pos.get(carrier, zero)
    com = p_b + np.einsum("nij,j->ni", r_b, beam.mass_local_com_m[i])
    where = p_n + np.einsum("nij,j->ni", r_n, beam.node_local_m[node])
    lever = com - p_b
    w, al = omega.get(body, zero), alpha.get(body, zero)
    a_com = acc.get(body, zero) + np.cross(al, lever) + np.cross(w, np.cross(w, lever))
    inertia = np.einsum("nij,jk,nlk->nil", r_b, beam.mass_local_inertia_kgm2[i], r_b)
    d = com - where
    force_g = np.broadcast_to(m * g, d.shape)
    force = force_g - m * a_com
    euler = np.einsum("nij,nj->ni", inertia, al) + np.cross(w, np.einsum("nij,nj->ni", inertia, w))
    load = np.concatenate([_to_body(r_n, force), _to_body(r_n, np.cross(d, force) - euler)], axis=1)
    gravity = np.concatenate([_to_body(r_n, force_g), _to_body(r_n, np.cross(d, force_g))], axis=1)
    return LumpedLoad(node, carrier, load, gravity, m, d, inertia)


def stage_poses(loads: MoveLoads, n_modes: int, structure_tolerance: float, *, start: engine.Stage | None = None) -> list[engine.Stage]:
    """The sets of modes along the path: at the first and the last sample, and wherever A13's
    static flexibility on the modes (:data:`STRUCTURE_TOLERANCE`) has changed by more than
    ``structure_tolerance`` from the set before, or the frequencies of the significant modes
    curve so much that their ringing would gather more than :data:`PHASE_TOLERANCE_RAD` of
    phase on the engine's frequencies, linear between the sets, over a stretch (a long leg
    changes its structure little and its frequencies enough; estimated from the midpoint's set
    of the interval bisected, or bounded by the drift itself), by bisection of the samples
    (each new set by a Ritz update from its neighbour). Each set is
    used on the samples nearer its pose than its neighbours' (the last, the end pose's, also
    for the free decay). ``start``: the modes of the first pose if known (the previous move's
    end pose, the same structure: no eigen-solution; ignored if of another pose or size)."""
    last = loads.t_s.size - 1
    first = _reused(start, loads.system_at(0), n_modes)
    if first is None:
        first = engine.stage(0, 0, loads.system_at(0), n_modes)
    end = engine.stage(last, last, loads.system_at(last), n_modes, first)
    found = {0: first}
    rows = 6 * loads.end_node + np.arange(3)
    a13_body = loads.beam.node_bodies[loads.end_node]

    def flexibility(st: engine.Stage) -> np.ndarray:  # A13's static flexibility on the modes [m/N], (3, 3)
        phi = st.modes_full[rows]
        return (phi / np.maximum(st.omega2, 1e-300)) @ phi.T

    def change(si: engine.Stage, sj: engine.Stage) -> float:
        """The relative change of A13's flexibility from ``si`` to ``sj``, si's ridden to sj's pose."""
        turn = loads.rotations[sj.pose, a13_body] @ loads.rotations[si.pose, a13_body].T
        fi = turn @ flexibility(si) @ turn.T
        return float(np.linalg.norm(flexibility(sj) - fi) / np.linalg.norm(fi))

    def significant(st: engine.Stage) -> np.ndarray:  # the frequencies [rad/s] of st's significant modes
        phi = st.modes_full[rows]
        share = np.einsum("ik,ik->k", phi, phi) / np.maximum(st.omega2, 1e-300)
        return np.sqrt(st.omega2[share >= SIGNIFICANT_FLEXIBILITY * share.sum()])

    def nearest(w: np.ndarray, st: engine.Stage) -> np.ndarray:  # the frequencies of st nearest to w [rad/s]
        w_b = np.sqrt(st.omega2)
        return w_b[np.abs(w[:, None] - w_b[None, :]).argmin(axis=1)]

    def drift(si: engine.Stage, sj: engine.Stage) -> float:
        """The phase [rad] the significant modes' ringing would gather between ``si`` and ``sj`` on
        frequencies held constant (each set used up to half-way, the frequency drifting linearly in
        between: ``integral |delta omega| dt = |omega_j - omega_i| (t_j - t_i) / 4``), each
        significant mode of either set paired with the nearest frequency of the other (modes that
        cross in order are not taken for a drift). The engine lets the frequencies drift linearly
        between the sets: below this bound there is nothing left to bound."""
        worst = 0.0
        for a, b in ((si, sj), (sj, si)):
            w_a = significant(a)
            if w_a.size:
                worst = max(worst, float(np.abs(w_a - nearest(w_a, b)).max()))
        return worst * float(loads.t_s[sj.pose] - loads.t_s[si.pose]) / 4.0

    def bend(si: engine.Stage, sk: engine.Stage, sj: engine.Stage) -> float:
        """The phase [rad] the significant modes' ringing gathers on each half of ``si``..``sj``
        on the engine's frequencies, linear between the sets: a frequency curving by ``delta``
        from the chord at the midpoint ``sk`` (``delta = omega_k - (omega_i + omega_j) / 2``, a
        parabola) leaves ``delta (t_j - t_i) / 12`` on each half against its piecewise-linear
        interpolant through the three."""
        w_k = significant(sk)
        if not w_k.size:
            return 0.0
        delta = float(np.abs(w_k - 0.5 * (nearest(w_k, si) + nearest(w_k, sj))).max())
        return delta * float(loads.t_s[sj.pose] - loads.t_s[si.pose]) / 12.0

    def refine(i: int, j: int, si: engine.Stage, sj: engine.Stage, curved: float = np.inf) -> None:
        """Bisect i..j until the structure's change and the phase (``curved``: the bend's estimate
        from the parent interval, or the drift bound) are within their tolerances."""
        if j - i < 2 or (change(si, sj) <= structure_tolerance and min(curved, drift(si, sj)) <= PHASE_TOLERANCE_RAD):
            return
        k = (i + j) // 2
        sk = engine.stage(k, k, loads.system_at(k), n_modes, si)
        found[k] = sk
        half = bend(si, sk, sj)
        refine(i, k, si, sk, half)
        refine(k, j, sk, sj, half)

    refine(0, last, first, end)
    found[last] = end
    poses = sorted(found)
    # each set of modes used on the samples nearest its pose (half-way to its neighbours): the
    # structure's change is then second order in the stretch, not first
    starts = [0] + [(a + b + 1) // 2 for a, b in zip(poses[:-1], poses[1:])]
    return [dataclasses.replace(found[p], start=s) for p, s in zip(poses, starts)]


def _reused(previous: engine.Stage | None, system, n_modes: int) -> engine.Stage | None:
    """``previous`` as the first stage of a move whose first structure is ``system``: the same
    pose (nodes within ``engine.POSE_TOLERANCE_M``), size and number of modes, else None."""
    if previous is None or previous.system is None or previous.omega2.size != min(n_modes, system.n_dof - 2):
        return None
    other = previous.system
    if other.n_nodes != system.n_nodes or other.n_dof != system.n_dof:
        return None
    if np.abs(np.asarray(other.node_xyz_m) - np.asarray(system.node_xyz_m)).max() > engine.POSE_TOLERANCE_M:
        return None
    if abs(other.mass_full.sum() - system.mass_full.sum()) > 1e-12 * abs(system.mass_full.sum()):  # another payload
        return None
    return dataclasses.replace(previous, start=0, pose=0)


@translate_fem_errors
def flexible_response(robot: Robot, trajectory: Trajectory, *, n_modes: int = DEFAULT_N_MODES,
                      damping: fem.RayleighDamping = DEFAULT_DAMPING, tolerance_m: float = DEFAULT_TOLERANCE_M,
                      residual_s: float | None = None, locked: bool = False,
                      structure_tolerance: float = STRUCTURE_TOLERANCE, initial: engine.ModalState | None = None,
                      reuse: FlexibleResponse | None = None) -> FlexibleResponse:
    """A13's elastic response to ``trajectory`` (see the module docstring).

    Args:
        robot: The robot (with its payload: it is in the beam model too).
        trajectory: The move, uniformly sampled (its last step may be shorter), from rest to rest.
        n_modes: Modes kept (1-200; default 16).
        damping: Rayleigh damping (default 2 % at 5 and 60 Hz).
        tolerance_m: Settling tolerance of A13 [m] (> 0; default 0.1 mm).
        residual_s: Residual record after the move [s] (default: long enough for the settling
            rule, at most 30 s), sampled at the move's rate. The settling time is measured on
            the automatic record whatever its length.
        locked: Actuated joints rigid (default: the reducers' torsional stiffness).
        structure_tolerance: New modes along the path once A13's static flexibility on the
            modes has changed by more than this fraction (default 2 %; 0: at every bisection
            point down to every sample); also wherever the accumulated phase calls for it
            (:data:`PHASE_TOLERANCE_RAD`, whatever this fraction).
        initial: The vibration the previous move left at this move's start pose (its
            :attr:`FlexibleResponse.final_state`, ``.decayed(dwell_s)`` through a dwell in
            between); None (default): the move starts at rest.
        reuse: A response of this robot to the same move with the same ``n_modes``,
            ``locked`` and ``structure_tolerance`` (e.g. the first of a leg that recurs from
            other vibrations: a pallet cycle's lift and approach, every box): its loads and
            sets of modes are taken as they are, only the integration from ``initial`` runs.
            The same equations; the sets of modes are those found the first time (the same
            subspaces, their Ritz bases from another start: ~1e-9 of the peak, see the tests).

    Raises:
        InputError: a bad number of modes, tolerance or residual length, a trajectory
            that is not uniformly sampled or not from rest to rest, ``initial`` of another
            pose, or ``reuse`` of another robot, move or settings.
    """
    trajectory = _uniform(trajectory)
    if not (isinstance(n_modes, (int, np.integer)) and 1 <= n_modes <= 200):
        raise InputError(f"n_modes = {n_modes!r} must be an integer in [1, 200]")
    if not (np.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(f"tolerance_m = {tolerance_m!r} m must be finite and > 0 (default 1e-4 m = 0.1 mm)")
    if residual_s is not None and not (np.isfinite(residual_s) and 0 <= residual_s <= MAX_RESIDUAL_S):
        raise InputError(f"residual_s = {residual_s!r} s must be in [0, {MAX_RESIDUAL_S:g}] s")
    if not (np.isfinite(structure_tolerance) and 0 <= structure_tolerance < 1):
        raise InputError(f"structure_tolerance = {structure_tolerance!r} must be a fraction in [0, 1) (default {STRUCTURE_TOLERANCE})")
    if initial is not None and not isinstance(initial, engine.ModalState):
        raise InputError(f"initial = {initial!r} must be a previous response's final_state (or None: from rest)")
    settings = {"n_modes": int(n_modes), "locked": locked, "structure_tolerance": float(structure_tolerance)}
    if reuse is not None:
        _check_reuse(reuse, robot, trajectory, settings)
        loads, stages = reuse.loads, list(reuse.stages)
    else:
        loads = move_loads(robot, trajectory, locked=locked)
        with blas_threads(1):  # small dense products: threads only contend
            stages = stage_poses(loads, int(n_modes), float(structure_tolerance), start=None if initial is None else initial.stage)
    with blas_threads(1):
        return _response(robot.config, loads, stages, damping=damping, tolerance_m=float(tolerance_m), residual_s=residual_s,
                         settings={**settings, "from_rest": initial is None}, initial=initial)


def _check_reuse(reuse, robot: Robot, trajectory: Trajectory, settings: dict) -> None:
    """InputError unless ``reuse`` is a response of ``robot`` (its beam model) to ``trajectory``
    (the same samples exactly) with these ``settings``."""
    if not isinstance(reuse, FlexibleResponse) or reuse.loads is None or not reuse.stages:
        raise InputError(f"reuse = {reuse!r} must be a FlexibleResponse of flexible_response (or None: computed afresh)")
    loads = reuse.loads
    why = None
    if loads.beam is not _beam(robot, settings["locked"])[0]:
        why = "another robot (or payload)"
    elif loads.trajectory is None or not all(np.array_equal(getattr(loads.trajectory, a), getattr(trajectory, a))
                                             for a in ("t_s", "theta_rad", "theta_dot_rad_s", "theta_ddot_rad_s2")):
        why = "another move"
    else:
        other = {k: reuse.settings.get(k) for k in settings}
        if other != settings:
            why = f"other settings ({other} against {settings})"
    if why is not None:
        raise InputError(f"reuse: the response given is of {why}; pass reuse=None to compute this move afresh")


def _uniform(trajectory: Trajectory) -> Trajectory:
    """The move on a uniform grid: a shorter last step (at rest) taken as a full one."""
    t = trajectory.t_s
    if t.size < 3:
        raise InputError(f"the move has {t.size} samples; the flexible response needs at least 3")
    steps = np.diff(t)
    dt = float(steps[0])
    if not np.allclose(steps[:-1], dt, rtol=1e-9, atol=0):
        raise InputError("the flexible response needs a uniformly sampled move (its last step may be shorter)")
    why = trajectory.not_at_rest()
    if why is not None:  # the free decay after the move and the static start assume rest
        raise InputError(f"the flexible response is of a rest-to-rest move: {why}; plan it with "
                         "cmrobot.motion.point_to_point or cartesian_segment")
    if np.isclose(steps[-1], dt, rtol=1e-9, atol=0):
        return trajectory
    return Trajectory(trajectory.config, t[0] + dt * np.arange(t.size), trajectory.theta_rad, trajectory.theta_dot_rad_s,
                      trajectory.theta_ddot_rad_s2)


def _response(config: str, loads: MoveLoads, stages: list, *, damping, tolerance_m: float, residual_s, settings: dict,
              initial: engine.ModalState | None = None) -> FlexibleResponse:
    """:func:`cmrobot.dynamics.move_response.respond` on ``stages`` and the record cut to ``residual_s``."""
    t = loads.t_s
    dt = float(t[1] - t[0])
    rows = 6 * loads.end_node + np.arange(3)
    r = engine.respond(stages, loads.modal, t, dt, rows, damping=damping, tolerance_m=tolerance_m, record_after_s=None,
                       min_record_after_s=0.0 if residual_s is None else float(residual_s),
                       rotations=(loads.rotations, loads.beam.node_bodies), initial=initial, path=loads.qs)
    keep = r.t_s <= t[-1] + (r.record_after_s if residual_s is None else residual_s) + 1e-9
    times, deflection = r.t_s[keep], r.displacement_m[keep]
    settle = r.settling.settling_time_s if r.settling.settled else float("nan")
    return FlexibleResponse(
        config, times, deflection, float(t[-1]), r.peak_move_m, r.peak_residual_m, settle, tolerance_m, r.frequencies_hz,
        {**settings, "damping": {"alpha_per_s": damping.alpha_per_s, "beta_s": damping.beta_s}, "dt_s": dt,
         "structure": "modes along the path", "stage_poses": r.stage_poses},
        loads, r.settling, r.final_state, tuple(stages))


def newmark_reference(response: FlexibleResponse, damping: fem.RayleighDamping = DEFAULT_DAMPING, substeps: int = 8) -> np.ndarray:
    """A13's deflection (n, 3) [m] at ``response.t_s`` by Newmark (average acceleration) on
    the full beam model frozen at the end pose with the same loads (turned to that pose,
    linearly interpolated on a uniform grid of ``substeps`` steps per sample, constant after
    the move), minus the exact static gravity sag, turned forward with A13's body as the
    engine's output is."""
    loads = response.loads
    system = loads.system_at(-1)
    t = response.t_s
    load_full, gravity_full = loads.loads_full(-1)
    n_move = loads.t_s.size
    load = np.concatenate([load_full, np.repeat(load_full[:, -1:], t.size - n_move, axis=1)], axis=1)
    h = float(t[1] - t[0]) / substeps
    fine_t = np.arange(int(np.ceil((t[-1] - t[0]) / h - 1e-9)) + 1) * h + t[0]
    fine = _interp_rows(t, load, fine_t)
    F = system.transform.T.toarray()  # reduced load = T^T f_full
    S = system.output_matrix([(loads.end_node, "ux"), (loads.end_node, "uy"), (loads.end_node, "uz")])
    factor = system.stiffness_factor
    q0 = factor.solve(F @ gravity_full[:, 0])
    y, _ = newmark_full(system, damping, F, fine, q0, np.zeros_like(q0), h, 0.5, 0.25, S, False, "auto")
    y = np.stack([np.interp(t, fine_t, y[:, i]) for i in range(3)], axis=1)
    gravity = np.concatenate([gravity_full, np.repeat(gravity_full[:, -1:], t.size - n_move, axis=1)], axis=1)
    u = y - (S @ factor.solve(F @ gravity)).T
    node_rot = loads.end_rotations
    turn = np.matmul(node_rot, node_rot[-1].T)  # R(t) R(end)^T, held after the move
    turn = np.concatenate([turn, np.repeat(turn[-1:], t.size - n_move, axis=0)])
    return np.einsum("tij,tj->ti", turn, u)


def _interp_rows(t: np.ndarray, values: np.ndarray, fine_t: np.ndarray) -> np.ndarray:
    """Linear interpolation of every row of ``values`` (k, n) from ``t`` to ``fine_t``."""
    idx = np.clip(np.searchsorted(t, fine_t, side="right") - 1, 0, t.size - 2)
    w = (fine_t - t[idx]) / (t[idx + 1] - t[idx])
    return values[:, idx] * (1 - w) + values[:, idx + 1] * w


def newmark_along_path(response: FlexibleResponse, damping: fem.RayleighDamping = DEFAULT_DAMPING, substeps: int = 4) -> np.ndarray:
    """A13's deflection (n, 3) [m] at ``response.t_s`` by a direct time integration of the full
    beam model whose stiffness and mass change along the move (the check of the engine's
    modes along the path): Newmark (average acceleration, ``substeps`` steps per sample) on
    every DOF, the structure re-assembled at every sample (K(t), M(t) and the lumped bodies'
    blocks of that pose; held over the step that ends at it), the loads of each body linear
    between samples in the body's own axes, the elastic state riding with the bodies from
    sample to sample (the engine's co-rotation: linear KED, no Coriolis coupling of the
    elastic velocities), frozen at the end pose after the move; minus the exact static
    gravity sag of each instant, in world axes. Costs one sparse factorisation per sample."""
    loads = response.loads
    t = response.t_s
    n_move = loads.t_s.size
    h = float(t[1] - t[0]) / substeps
    b1, g1 = 0.25, 0.5  # average acceleration
    c0, c1, c2 = 1.0 / (b1 * h * h), g1 / (b1 * h), 1.0 / (b1 * h)
    out = np.empty((t.size, 3))

    def at(i: int):
        """Structure, reduction in body axes, and the loads (total, gravity) in body axes at sample i."""
        system = loads.system_at(i)
        node_rot = loads.rotations[i][loads.beam.node_bodies]  # (N, 3, 3)
        turn = sp.block_diag([r for r in node_rot for _ in range(2)], format="csr")  # world -> node's body: turn.T
        total, gravity = _world_loads(loads, system, i)
        return system, (turn.T @ system.transform).tocsr(), turn.T @ total, turn.T @ gravity, turn

    def outputs(system, q, f_gravity_world):
        rows = 6 * loads.end_node + np.arange(3)
        sag = system.expand(system.stiffness_factor.solve(system.transform.T @ f_gravity_world))
        return system.expand(q)[rows] - sag[rows]

    system, t_loc, f_loc, g_loc, turn = at(0)
    q = system.stiffness_factor.solve(t_loc.T @ g_loc)
    v = np.zeros_like(q)
    mass_lu = spla.splu(system.mass.tocsc())
    damping_matrix = damping.alpha_per_s * system.mass + damping.beta_s * system.stiffness
    a = mass_lu.solve(t_loc.T @ f_loc - damping_matrix @ v - system.stiffness @ q)
    out[0] = outputs(system, q, turn @ g_loc)
    for i in range(1, t.size):
        j = min(i, n_move - 1)
        if i < n_move:  # the next pose: the state carried in the bodies' axes, u_local = T_local q
            new, t_new, f_new, g_new, turn_new = at(j)
            if (t_new != t_loc).nnz:
                ls = spla.splu((t_new.T @ t_new).tocsc())
                q, v, a = (ls.solve(t_new.T @ (t_loc @ x)) for x in (q, v, a))
            system, damping_matrix = new, damping.alpha_per_s * new.mass + damping.beta_s * new.stiffness
            k_eff = spla.splu((system.stiffness + c1 * damping_matrix + c0 * system.mass).tocsc())
        else:
            f_new, g_new, t_new, turn_new = f_loc, g_loc, t_loc, turn
            if i == n_move:
                k_eff = spla.splu((system.stiffness + c1 * damping_matrix + c0 * system.mass).tocsc())
        for s in range(1, substeps + 1):
            w = s / substeps
            f = t_new.T @ ((1 - w) * f_loc + w * f_new)
            rhs = f + system.mass @ (c0 * q + c2 * v + a) + damping_matrix @ (c1 * q + v)
            q_next = k_eff.solve(rhs)
            a_next = c0 * (q_next - q) - c2 * v - a
            v = v + h * 0.5 * (a + a_next)
            q, a = q_next, a_next
        t_loc, f_loc, g_loc, turn = t_new, f_new, g_new, turn_new
        out[i] = outputs(system, q, turn @ g_loc)
    return out


def _world_loads(loads: MoveLoads, system, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Gravity + d'Alembert loads and gravity alone on every full DOF at sample ``i`` [N, N m],
    world axes of that instant (:meth:`MoveLoads.loads_full` at one sample, not turned)."""
    n_nodes = system.n_full_dof // 6
    accel = np.zeros((n_nodes, 6))
    grav = np.zeros_like(accel)
    for b in loads.bodies:
        r = loads.rotations[i, b.body]
        accel[b.nodes, :3] = (b.accel[i] + b.local_m @ b.field[i].T) @ r.T
        accel[b.nodes, 3:] = r @ b.alpha[i]
        grav[b.nodes, :3] = r @ b.gravity[i]
    mass = loads.members_mass(system, i)
    gravity = np.asarray(mass @ grav.ravel())
    total = gravity - np.asarray(mass @ accel.ravel())
    for b in loads.lumped:
        turn = np.kron(np.eye(2), loads.rotations[i, b.carrier])
        total[6 * b.node : 6 * b.node + 6] += turn @ b.load[i]
        gravity[6 * b.node : 6 * b.node + 6] += turn @ b.gravity[i]
    return total, gravity
