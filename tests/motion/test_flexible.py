"""A13's flexible response to a move, on the one KED engine (modes along the path, exact
lumped loads): modes frozen at the end pose against an independent end-pose computation
(round-off) and against Newmark on the full beam model (1 % of the peak); a base yaw along
the path against the end pose (the structure only turns: round-off of the Ritz updates);
the refresh of the modes against a fine refresh; the Ritz update against Lanczos; the
number of modes; rest stays rest; the settling rule; the loads' resultant; bad input."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import cmrobot
from cmrobot import fem
from cmrobot.dynamics import move_response as engine
from cmrobot.dynamics.vibration import DEFAULT_DAMPING
from cmrobot.errors import InputError
from cmrobot.fem._threads import blas_threads
from cmrobot.motion import Trajectory, point_to_point
from cmrobot.motion import flexible as flex
from cmrobot.motion.flexible import flexible_response, newmark_along_path, newmark_reference
from cmrobot.rigid.payload import Payload

from .conftest import response_on_poses

START, END = np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30])
#: 20 kg off the gripper's axis: its centripetal part and the gripper's turn load A13.
OFFSET_BOX = Payload(20.0, box_m=(0.4, 0.3, 0.25), offset_m=(0.05, 0.02, -0.2))


@functools.cache
def _robot(config: str, mass_kg: float | None = 20.0):
    return cmrobot.load(config, payload=None if mass_kg is None else Payload(mass_kg, box_m=(0.4, 0.3, 0.25)))


@functools.cache
def _offset_robot(config: str):
    return cmrobot.load(config, payload=OFFSET_BOX)


@functools.cache
def _move(config: str):
    return point_to_point(_robot(config), START, END, host=True)


def _quintic(robot, start_host_rad, end_host_rad, duration_s: float = 0.6, rate_hz: float = 1000.0) -> Trajectory:
    """A rest-to-rest quintic in motor angles on a uniform grid (its last step a full one)."""
    a, b = robot.workspace.from_host(start_host_rad), robot.workspace.from_host(end_host_rad)
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    s = t / duration_s
    p, dp, ddp = 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s, \
        (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2
    return Trajectory(robot.config, t, a + np.outer(p, b - a), np.outer(dp, b - a), np.outer(ddp, b - a))


def _frozen(robot, trajectory, n_modes: int = 30, residual_s: float = 1.0):
    """The engine on one set of modes: the end pose's, from the first sample on."""
    loads = flex.move_loads(robot, trajectory)
    last = loads.t_s.size - 1
    with blas_threads(1):
        only = engine.stage(0, last, loads.system_at(last), n_modes)
        return flex._response(robot.config, loads, [only], damping=DEFAULT_DAMPING, tolerance_m=1e-4, residual_s=residual_s,
                              settings={"n_modes": n_modes})


def _end_pose_by_hand(response, n_modes: int = 30) -> np.ndarray:
    """The end-pose method written out independently: the full load fields (every node's
    field through the members' consistent mass, lumped bodies exact) projected on the end
    pose's modes by the dense eigen-solver, each mode stepped by its exact propagator in a
    plain loop, minus the gravity sag, turned forward with A13's body."""
    loads = response.loads
    system = loads.system_at(-1)
    modal = fem.modal_analysis(system, n_modes)  # dense: not the engine's Lanczos
    phi = np.asarray(system.transform @ modal.modes_reduced)  # full-DOF, mass-normalised
    k = np.asarray(modal.eigenvalues_rad2_s2)
    load, gravity = loads.loads_full(-1)
    p, pg = phi.T @ load, phi.T @ gravity  # (m, n)
    dt = float(loads.t_s[1] - loads.t_s[0])
    E, G0, G1 = fem.modal_integration.modal_step_matrices(k, DEFAULT_DAMPING.alpha_per_s + DEFAULT_DAMPING.beta_s * k, dt, "exact")
    x = np.stack([pg[:, 0] / k, np.zeros_like(k)], axis=1)
    eta = [x[:, 0]]
    for i in range(p.shape[1] - 1):
        x = np.einsum("mij,mj->mi", E, x) + G0 * p[:, i, None] + G1 * p[:, i + 1, None]
        eta.append(x[:, 0])
    d = np.array(eta) - (pg / k[:, None]).T
    out = system.output_matrix([(loads.end_node, "ux"), (loads.end_node, "uy"), (loads.end_node, "uz")])
    u = d @ (out @ modal.modes_reduced).T
    rot = loads.end_rotations
    return np.einsum("tij,tj->ti", np.matmul(rot, rot[-1].T), u)


def test_modes_frozen_at_the_end_pose_reproduce_the_end_pose_method():
    """20 kg with its COM 0.2 m off the plate and 5 cm off the axis, the gripper turning 50
    deg during the move: the engine on the end pose's modes (its per-body modal contraction
    of the loads, co-rotation, IIR propagation) against the end-pose method written out by
    hand (full fields, dense modes, stepped in a loop). Same equations: round-off, ~1e-12
    of the peak; 1e-9 leaves room for the two eigen-solvers' 1e-10 agreement on the modes."""
    robot = _offset_robot("D")
    move = _quintic(robot, START, END)
    response = _frozen(robot, move)
    by_hand = _end_pose_by_hand(response)
    during = response.deflection_m[: move.n_samples]
    peak = np.abs(by_hand).max()
    assert peak > 5e-4  # a real response: 0.5 mm and more
    np.testing.assert_allclose(during, by_hand, rtol=0, atol=1e-9 * peak)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_modal_response_is_newmark_on_the_full_beam_model(config):
    """Modes frozen at the end pose (the structure Newmark integrates), 30 modes integrated
    exactly vs Newmark (average acceleration, 8 sub-steps per 1 ms sample) on every DOF of
    the beam model under the same loads: within 1 % of the peak (the issue's bar; measured
    3e-5 to 8e-5: modal truncation of the quasi-static part and Newmark's period error)."""
    response = _frozen(_robot(config), _move(config))
    reference = newmark_reference(response)
    peak = np.abs(reference).max()
    assert peak > 1e-4  # a real response: 0.1 mm and more
    np.testing.assert_allclose(response.deflection_m, reference, rtol=0, atol=0.01 * peak)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_modes_along_the_path_are_newmark_on_the_changing_structure(config):
    """A short move (0.3 s at 1 kHz, every joint 10-20 deg, the offset 20 kg box turned 20
    deg) with the default refresh of the modes against a direct Newmark integration of every
    DOF of the beam model re-assembled at every sample (K(t), M(t); average acceleration, 4
    sub-steps: 7e-4 of the peak from 8), 0.2 s of the residual included: within 1 % of the
    peak (the issue's bar; measured 0.17 % A, 0.42 % D; with the modes piecewise constant
    between the sets, before their drift toward the neighbours', 0.58 % / 0.45 %). The end pose's structure frozen over
    the move is 16 % off here (so the check sees the changing structure), and the engine's
    former re-basing of the quasi-static part at each change of modes was 1.9 % off for A
    even with modes every 3 samples (0.27 % carrying the motion's quasi-static part, as now)."""
    robot = _offset_robot(config)
    a = np.radians([0, 0, 30, -20])
    move = _quintic(robot, a, a + np.radians([20, 10, 10, 20]), duration_s=0.3)
    response = flexible_response(robot, move, residual_s=0.2)
    reference = newmark_along_path(response, substeps=4)
    peak = np.abs(reference).max()
    assert peak > 1e-3  # a real response: 1 mm and more
    np.testing.assert_allclose(response.deflection_m, reference, rtol=0, atol=0.01 * peak)
    frozen = newmark_reference(response)
    assert np.abs(frozen - reference).max() > 0.05 * peak  # the structure's change matters on this move


def test_a_base_yaw_along_the_path_is_the_end_pose_response():
    """A pure base yaw with the offset box: the structure only turns, so the modes along the
    path are the end pose's turned with the bodies and the two must agree. The box's offset
    makes its centripetal load 0.2 m x omega^2 x 20 kg, which the old along-path engine (box
    as a rigid block riding its node) left out, with the box's own Euler moment: it was 1.7 %
    of the peak off here. Left: the Ritz update's convergence (1e-8 on omega^2) and the
    co-rotation's round-off (measured 7e-10 of the peak); 1e-6 of the peak."""
    robot = _offset_robot("D")
    a = np.radians([0, 10, 40, 0])
    move = _quintic(robot, a, a + np.radians([90, 0, 0, 0]))
    along = flexible_response(robot, move, residual_s=1.0, structure_tolerance=1e-6)
    frozen = _frozen(robot, move, n_modes=flex.DEFAULT_N_MODES)
    assert len(along.settings["stage_poses"]) == 2  # the frequencies do not move: first and last pose only
    peak = np.abs(frozen.deflection_m).max()
    assert peak > 1e-4
    np.testing.assert_allclose(along.deflection_m, frozen.deflection_m, rtol=0, atol=1e-6 * peak)


def _every(robot, trajectory, every: int, n_modes: int = flex.DEFAULT_N_MODES):
    """The engine with a set of modes every ``every`` samples (and at the end), each used on
    the samples nearest its pose: the full-refresh path as ``every`` goes to 1."""
    last = trajectory.n_samples - 1
    poses = sorted({*range(0, last, every), last})
    return response_on_poses(robot, trajectory, poses, n_modes=n_modes, residual_s=1.0)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_default_refresh_of_the_modes_against_a_refresh_every_10_ms(config):
    """The default (new modes where A13's static flexibility on the modes changed by 2 %: 74 /
    64 sets for A / D on this 0.6 s move, whose gripper turns the box and moves the third mode
    from 31 to 16 Hz) against a set every 10 samples (61): the peak during the move and the
    peak residual within 0.5 % of the peak during the move. Both are approximations of the
    changing structure; against Newmark with K(t), M(t) on this move (1.3 s record) the
    default's history was 0.63 % / 0.42 % of the peak off, every 10 samples 0.64 % / 0.41 %
    (with the modes piecewise constant between the sets; not re-measured)
    (the short move's Newmark test holds the 1 % bar); the peaks are integrals of the history
    and agree closer (measured 0.003 / 0.001 % during, 1e-4 / 5e-4 % residual; 0.13 / 0.03 % and
    0.13 / 0.02 % with the modes piecewise constant between the sets)."""
    robot = _offset_robot(config)
    move = _quintic(robot, START, END)
    default = flexible_response(robot, move, residual_s=1.0)
    fine = _every(robot, move, 10)
    np.testing.assert_allclose(default.peak_during_m, fine.peak_during_m, rtol=0.005)
    np.testing.assert_allclose(default.peak_residual_m, fine.peak_residual_m, rtol=0, atol=0.005 * fine.peak_during_m)


def test_ritz_update_matches_a_fresh_eigensolution():
    """Modes at a pose 6 deg (every joint) away from a pose whose modes are known: two steps of
    subspace iteration with Rayleigh-Ritz against shift-invert Lanczos at the new pose."""
    robot = _robot("D")
    a = np.radians([0.0, 10.0, 40.0, 0.0])
    loads = flex.move_loads(robot, _quintic(robot, a, a + np.radians(6.0), 0.1))
    first = engine.stage(0, 0, loads.system_at(0), 16)
    system = loads.system_at(-1)
    ritz = engine.stage(100, 100, system, 16, first)
    fresh = fem.modal_analysis(system, 16, method="sparse", sigma_rad2_s2=0.0)
    lam = np.asarray(fresh.eigenvalues_rad2_s2)
    # from a basis this close the lowest converge to ~1e-10 (the Lanczos reference's own
    # accuracy) and the highest used (16th, next to the 8 guard vectors) to ~5e-6 on omega^2
    np.testing.assert_allclose(ritz.omega2[:8], lam[:8], rtol=1e-8)
    np.testing.assert_allclose(ritz.omega2, lam, rtol=1e-5)
    shapes = ritz.modes_reduced[:, :16]
    mac = np.abs(np.einsum("ij,ij->j", shapes, system.mass @ fresh.modes_reduced))
    # the same shapes (unit modal mass, sign-free): 1 - MAC ~ the eigenvalue error
    np.testing.assert_allclose(mac, 1.0, atol=1e-4)


def test_the_default_number_of_modes_is_converged():
    """The default 16 modes against 60 on the end pose's structure: the deflection within 0.1 %
    of the peak. A move's spectrum lies below ~10 Hz, so the modes above the 16th (~150 Hz and
    up) respond quasi-statically and what leaving them out costs is their static share of
    A13's deflection, ~1e-4 (measured 1.2e-4 for D with the offset 20 kg box, 6e-6 for A)."""
    robot = _offset_robot("D")
    move = _quintic(robot, START, END)
    many = _frozen(robot, move, n_modes=60)
    default = _frozen(robot, move, n_modes=flex.DEFAULT_N_MODES)
    peak = np.abs(many.deflection_m).max()
    np.testing.assert_allclose(default.deflection_m, many.deflection_m, rtol=0, atol=1e-3 * peak)


def test_rest_stays_rest():
    """No motion: the structure starts in static equilibrium under gravity and stays there;
    the deflection from the sag is round-off of ~1e-3 m sags (1e-12 m)."""
    robot = _robot("D")
    theta = robot.workspace.from_host(START)
    t = np.arange(200) * 1e-3
    still = Trajectory("D", t, np.tile(theta, (t.size, 1)), np.zeros((t.size, 4)), np.zeros((t.size, 4)))
    response = flexible_response(robot, still, residual_s=0.1)
    np.testing.assert_allclose(response.deflection_m, 0.0, atol=1e-12)
    assert response.settle_s == 0.0


def test_the_settling_time_bounds_the_sampled_residual_and_a_box_rings_longer():
    empty = flexible_response(_robot("D", None), point_to_point(_robot("D", None), START, END, host=True), residual_s=3.0)
    loaded = flexible_response(_robot("D"), _move("D"), residual_s=3.0)
    for r in (empty, loaded):
        after = r.t_s >= r.move_end_s  # from the last sample of the move on
        norm = np.linalg.norm(r.deflection_m[after], axis=1)
        settled = r.t_s[after] >= r.move_end_s + r.settle_s
        assert np.all(norm[settled] <= r.tolerance_m)  # the envelope is an upper bound
        # the peak residual is the envelope's maximum: at least the sampled one, and within a
        # few % of it (the envelope is the modulus of the modal sum; 1 ms samples of a ~10 Hz ring)
        assert norm.max() <= r.peak_residual_m * (1 + 1e-12)
        np.testing.assert_allclose(norm.max(), r.peak_residual_m, rtol=0.1)
        assert r.settling.settled and r.settling.time_within_s >= r.settling.required_within_s  # the record runs on past it
    # with the box this move rings beyond 0.1 mm (empty it stays within ~0.05 mm)
    assert loaded.peak_residual_m > max(loaded.tolerance_m, 2 * empty.peak_residual_m) and loaded.settle_s > 0
    assert loaded.frequencies_hz[0] < 0.9 * empty.frequencies_hz[0]  # 20 kg lowers the first mode by > 10 %


@pytest.mark.parametrize(("kwargs", "named"), [
    ({"n_modes": 0}, "n_modes = 0 must be an integer in [1, 200]"),
    ({"tolerance_m": -1.0}, "tolerance_m = -1.0 m must be finite and > 0"),
    ({"residual_s": 100.0}, "residual_s = 100.0 s must be in [0, 30] s"),
    ({"structure_tolerance": 1.5}, "structure_tolerance = 1.5 must be a fraction in [0, 1)"),
])
def test_bad_flexible_input_names_the_value(kwargs, named):
    with pytest.raises(InputError) as info:
        flexible_response(_robot("D"), _move("D"), **kwargs)
    assert named in str(info.value)


def test_a_move_that_does_not_end_at_rest_is_refused():
    """The free decay after the move and the static start assume rest: half a quintic (still
    moving at its last sample) used to get a settling time."""
    robot = _robot("D")
    whole = _quintic(robot, START, END)
    half = whole.n_samples // 2
    cut = Trajectory(whole.config, whole.t_s[:half], whole.theta_rad[:half], whole.theta_dot_rad_s[:half],
                     whole.theta_ddot_rad_s2[:half])
    with pytest.raises(InputError, match="not at rest at its end .joint speed"):
        flexible_response(robot, cut)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_nodal_loads_add_up_to_the_mechanism_momentum_rate(config):
    """At the last sample (where the structure's axes are the world's) the loads on all nodes
    add up to m g - d/dt(linear momentum), the latter from Pinocchio's centre-of-mass
    acceleration of the closed-loop motion (an independent path to the same number). The
    members' consistent mass gives the exact resultant of an affine acceleration field and
    the lumped bodies are exact: round-off, 1e-9 of ~1e3 N."""
    import pinocchio as pin

    from cmrobot.motion import LoopKinematics

    robot = cmrobot.load(config, payload=OFFSET_BOX)
    move = point_to_point(robot, START, END, host=True)
    moving_kg = sum(robot.model.inertias[j].mass for j in range(1, robot.model.njoints))
    for k in (150, 300, 600):
        part = Trajectory(config, move.t_s[:k], move.theta_rad[:k], move.theta_dot_rad_s[:k], move.theta_ddot_rad_s2[:k])
        load, _ = flex.move_loads(robot, part).loads_full()
        resultant = load[:, -1].reshape(-1, 6)[:, :3].sum(axis=0)
        pose = robot.solve(part.theta_rad[-1])
        loops = LoopKinematics(robot)
        G, P = loops.tangent(pose.q)
        v = G @ part.theta_dot_rad_s[-1]
        a = G @ part.theta_ddot_rad_s2[-1] + loops.drift(pose.q, v, P)
        data = robot.model.createData()
        pin.centerOfMass(robot.model, data, pose.q, v, a)
        expected = moving_kg * robot.model.gravity.linear - data.mass[0] * data.acom[0]
        assert np.abs(data.mass[0] * data.acom[0]).max() > 50.0  # the arm is accelerating
        np.testing.assert_allclose(resultant, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
