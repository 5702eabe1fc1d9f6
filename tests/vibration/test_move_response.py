"""The flexible response to a move (kineto-elastodynamics, cmrobot.dynamics.move_response):
the rigid accelerations on an analytic case, a 1-DOF oscillator's closed form, zero motion,
the Ritz update of the modes, a direct Newmark integration of the full beam model, the
settling rule and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from cmrobot import fem
from cmrobot.dynamics import move_response as mr
from cmrobot.errors import InputError, WorkspaceError


def rest_to_rest(t_s: np.ndarray, duration_s: float) -> np.ndarray:
    """7th-order rest-to-rest profile s(t) in [0, 1] (zero velocity, acceleration and jerk at both ends)."""
    s = np.clip(t_s / duration_s, 0.0, 1.0)
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


def host_move(start_deg, end_deg, duration_s: float = 1.0, rate_hz: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    a, b = np.radians(start_deg), np.radians(end_deg)
    return t, a + (b - a) * rest_to_rest(t, duration_s)[:, None]


# -- kinematics ---------------------------------------------------------------------------------
def test_second_derivative_is_fourth_order():
    # sin(w t) at 1 kHz, w = 2 pi 5 rad/s: the stencils' error is ~ h^4 w^6 / 90 relative to w^2,
    # i.e. ~1e-8 inside and ~1e-7 at the one-sided ends; 1e-6 leaves room for both.
    w, h = 2 * np.pi * 5.0, 1e-3
    t = np.arange(0.0, 0.5, h)
    got = mr.second_derivative(np.sin(w * t), h)
    np.testing.assert_allclose(got, -(w**2) * np.sin(w * t), rtol=0, atol=1e-6 * w**2)
    # halving the step divides the error by ~16 (fourth order), checked on the ends where it is largest
    err = [abs(mr.second_derivative(np.sin(w * np.arange(0.0, 0.5, d) + 0.7), d)[0] + w**2 * np.sin(0.7)) for d in (4e-3, 2e-3)]
    assert 12 < err[0] / err[1] < 20


def test_node_accelerations_of_a_rotating_body():
    """A body turning about world z by theta(t): a node at r has a = theta'' z x (R r) - theta'^2 (R r)_xy
    and the angular acceleration theta'' z, in closed form."""
    t = np.arange(0, 501) * 1e-3
    theta = 1.2 * rest_to_rest(t, 0.5)
    s = t / 0.5
    theta_d = 1.2 * (140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6) / 0.5
    theta_dd = 1.2 * (420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5) / 0.25
    c, si = np.cos(theta), np.sin(theta)
    rot = np.zeros((t.size, 2, 3, 3))
    rot[:, 0] = np.eye(3)  # body 0: the ground (fixed)
    rot[:, 1, 0, 0], rot[:, 1, 0, 1], rot[:, 1, 1, 0], rot[:, 1, 1, 1], rot[:, 1, 2, 2] = c, -si, si, c, 1.0
    origin = np.zeros((t.size, 2, 3))
    origin[:, 1] = [0.0, 0.0, 0.3]  # on a raised hub
    local = np.array([[0.2, 0.0, 0.0], [0.8, 0.1, -0.05], [0.4, 0.4, 0.4]])
    acc = mr.node_rigid_accelerations(rot, origin, np.array([0, 1, 1]), local, 1e-3).reshape(t.size, 3, 6)
    r = np.einsum("tij,nj->tni", rot[:, 1], local[1:])
    expected = theta_dd[:, None, None] * np.cross([0.0, 0.0, 1.0], r) - (theta_d**2)[:, None, None] * r * [1.0, 1.0, 0.0]
    # fourth-order differences of a 7th-order polynomial through cos/sin at 1 kHz: ~1e-6 of the
    # peak acceleration (|theta''| ~ 28 rad/s^2 x 0.8 m); 1e-5 m/s^2 absolute leaves a margin
    np.testing.assert_allclose(acc[:, 1:, :3], expected, rtol=0, atol=1e-5)
    np.testing.assert_allclose(acc[:, 1:, 5], np.repeat(theta_dd[:, None], 2, axis=1), rtol=0, atol=1e-5)
    np.testing.assert_allclose(acc[:, 1:, 3:5], 0.0, atol=1e-9)  # no tilt of the axis
    np.testing.assert_array_equal(acc[:, 0], 0.0)  # the ground node does not move


# -- a single mode in closed form ---------------------------------------------------------------
def one_dof(mass_kg: float, omega_rad_s: float) -> mr._Stage:
    """A unit-modal-mass oscillator on one DOF (u), as the modal integration sees it."""
    phi = np.array([[1.0 / np.sqrt(mass_kg)]])
    return mr._Stage(0, np.array([omega_rad_s**2]), phi, sp.csr_matrix([[mass_kg]]), phi)


def test_triangular_base_acceleration_pulse_on_one_dof_oscillator():
    """Base acceleration a(t) = a0 (1 - |t - T| / T) on [0, 2T] of an undamped oscillator:
    u'' + w^2 u = -a(t), by superposing ramps g(tau) = tau - sin(w tau) / w; afterwards a free
    vibration of amplitude 4 a0 sin^2(w T / 2) / (T w^3)."""
    mass, w, a0, T, dt = 2.5, 2 * np.pi * 7.3, 3.0, 0.05, 1e-3
    t = np.arange(int(round(2 * T / dt)) + 1) * dt
    accel = (a0 * (1 - np.abs(t - T) / T))[:, None]

    def g(tau):
        tau = np.maximum(tau, 0.0)
        return tau - np.sin(w * tau) / w

    resp = mr._respond([one_dof(mass, w)], t, dt, accel, np.array([0]), damping=fem.RayleighDamping(0.0, 0.0),
                       tolerance_m=1e-4, modes_every=t.size, method="modal", record_after_s=0.5)
    exact = -(a0 / (T * w**2)) * (g(resp.t_s) - 2 * g(resp.t_s - T) + g(resp.t_s - 2 * T))
    peak = 4 * a0 * np.sin(w * T / 2) ** 2 / (T * w**3)
    # the load is exactly piecewise linear in the samples, so the exact propagator and the
    # analytic free decay reproduce the closed form to round-off (1e-9 of the peak)
    np.testing.assert_allclose(resp.displacement_m[:, 0], exact, rtol=0, atol=1e-9 * peak)
    np.testing.assert_allclose(resp.peak_residual_m, peak, rtol=1e-9)
    np.testing.assert_allclose(resp.dominant_frequency_hz, w / (2 * np.pi), rtol=1e-12)
    assert not resp.settling.settled  # undamped, above the tolerance: it never settles


def test_damped_one_dof_settles_on_its_envelope():
    """A damped oscillator released by a pulse: its residual envelope is A exp(-zeta w t), so
    it settles at ln(A / tol) / (zeta w) after the move, whatever the phase of the last sample."""
    mass, w, zeta, dt = 1.0, 2 * np.pi * 10.0, 0.02, 1e-3
    damping = fem.RayleighDamping(2 * zeta * w, 0.0)  # mass-proportional: exactly zeta at w
    t = np.arange(41) * dt
    accel = (20.0 * np.sin(np.pi * t / t[-1]) ** 2)[:, None]
    resp = mr._respond([one_dof(mass, w)], t, dt, accel, np.array([0]), damping=damping, tolerance_m=1e-4,
                       modes_every=t.size, method="modal", record_after_s=None)
    amplitude = resp.residual_envelope_m[0]
    tau = np.arange(resp.residual_envelope_m.size) * dt
    np.testing.assert_allclose(resp.residual_envelope_m, amplitude * np.exp(-zeta * w * tau), rtol=1e-9)  # a single mode's envelope
    assert resp.settling.settled
    # the crossing is interpolated linearly between 1 ms samples of an exponential: ~dt^2 x rate^2 / 8
    np.testing.assert_allclose(resp.settling.settling_time_s, np.log(amplitude / 1e-4) / (zeta * w), rtol=0, atol=1e-6)
    free = resp.displacement_m[t.size - 1 :, 0]
    assert np.all(np.abs(free) <= resp.residual_envelope_m * (1 + 1e-12))  # the envelope bounds |u|


# -- the robot ------------------------------------------------------------------------------------
def test_zero_motion_gives_zero_deflection(robots):
    """A pose held still: no rigid acceleration, and gravity's static sag is not vibration."""
    t, theta = host_move([0.0, 10.0, 40.0, 0.0], [0.0, 10.0, 40.0, 0.0], 0.2)
    res = mr.move_response(robots["D"], t, theta, record_after_s=0.3)
    # what is left is round-off: ~1e-16 in the closed configurations, divided by dt^2 = 1e-6 s^2
    # in the accelerations, then through the modes (~1e-15 m); 1e-12 m is 1e-8 of the tolerance
    np.testing.assert_allclose(np.stack([res.x_m, res.y_m, res.z_m]), 0.0, atol=1e-12)
    assert res.peak_residual_m <= 1e-12 and res.settling.settled and res.settle_s == 0.0


def test_ritz_update_matches_a_fresh_eigensolution(robots):
    """Modes at a pose 6 deg (every joint) away from a pose whose modes are known: two steps of
    subspace iteration with Rayleigh-Ritz against shift-invert Lanczos at the new pose."""
    robot = robots["D"]
    t, theta = host_move([0.0, 10.0, 40.0, 0.0], [6.0, 16.0, 46.0, 0.0], 0.1)
    base, assembler, qs, _ = mr.move_accelerations(robot, t, theta)
    first = mr._stage(0, assembler.assemble(base.geometry_at(qs[0])), 16)
    system = assembler.assemble(base.geometry_at(qs[-1]))
    ritz = mr._stage(100, system, 16, first)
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


def test_against_newmark_on_the_full_beam_model(robots):
    """A move small enough that the pose barely changes (1 deg of base yaw and of the big arm
    in 0.25 s): the modal KED (one set of modes: the fixed-pose model) against the Newmark
    integration (average acceleration, dt = 0.1 ms) of the full beam model at the first pose
    under the same loads (-M a_rigid(t), turned to the first pose as the KED's co-rotating
    modes see them; the output turned forward), within 1 % of the peak."""
    robot = robots["D"]
    t, theta = host_move([0.0, 10.0, 40.0, 0.0], [1.0, 11.0, 40.0, 0.0], 0.25)
    res = mr.move_response(robot, t, theta, modes_every=t.size, n_modes=40, record_after_s=0.5)
    base, assembler, qs, accel, rotation = mr._move_kinematics(robot, t, theta, host=True, factors=None, elements=None,
                                                               locked=False)
    system = assembler.assemble(base.geometry_at(qs[0]))
    node_rot = rotation[:, base.node_bodies]
    turn = np.einsum("tnij,nkj->tnik", node_rot, node_rot[0])  # each node's body: R(t) R(0)^T
    loads_full = -(system.mass_full @ mr._turn(accel, turn, inverse=True).T).T  # (n_t, 6N)
    u, sv, vt = np.linalg.svd(loads_full, full_matrices=False)
    keep = sv > 1e-12 * sv[0]  # the load history is low rank: exact to round-off with these terms
    t_all = np.concatenate([t, t[-1] + 1e-3 * np.arange(1, 501)])
    loads = [fem.VectorLoad(fem.SampledHistory(t_all, np.concatenate([u[:, k] * sv[k], np.zeros(500)])), vt[k])
             for k in np.flatnonzero(keep)]
    end = base.end_node
    ref = fem.simulate(system, duration_s=float(t_all[-1]), dt_s=1e-4, outputs=[(end, "ux"), (end, "uy"), (end, "uz")],
                       loads=loads, damping=mr.DEFAULT_DAMPING, method="newmark")
    ref_u = ref.displacement[::10][: t_all.size]
    end_turn = np.concatenate([turn[:, end], np.repeat(turn[-1:, end], t_all.size - t.size, axis=0)])[: ref_u.shape[0]]
    ref_u = np.einsum("tij,tj->ti", end_turn, ref_u)
    ked = np.stack([res.x_m, res.y_m, res.z_m], axis=1)[: ref_u.shape[0]]
    peak = np.abs(ref_u).max()
    assert peak > 1e-6  # a response worth comparing (m)
    np.testing.assert_allclose(ked, ref_u, rtol=0, atol=0.01 * peak)


def test_move_response_d_and_a(robots):
    """The report's move, host (0, 0, 40, 0) -> (60, 20, 60, 0) deg in 1 s at 1 kHz: D rings
    less than A (the paper's finding, here on a real move), and the result carries its settings."""
    t, theta = host_move([0.0, 0.0, 40.0, 0.0], [60.0, 20.0, 60.0, 0.0], 1.0)
    out = {c: mr.move_response(robots[c], t, theta) for c in ("A", "D")}
    assert out["D"].peak_residual_m < out["A"].peak_residual_m
    for res in out.values():
        assert res.n_mode_updates == 11 and res.n_modes == 16 and res.tolerance_m == mr.DEFAULT_TOLERANCE_M
        assert res.t_s.size == res.x_m.size and res.move_end_s == pytest.approx(1.0)
        doc = res.residual_dict()
        assert set(doc) >= {"peak_m", "settle_s", "tolerance_m"}
        # the peak residual is the envelope's maximum; sampled |u| after the move never exceeds it
        after = res.t_s >= res.move_end_s - 1e-12
        sampled = np.sqrt(res.x_m[after] ** 2 + res.y_m[after] ** 2 + res.z_m[after] ** 2)
        assert sampled.max() <= res.peak_residual_m * (1 + 1e-12)
    # modes every 100 samples (the default) against every 5: the residual within 3 % (measured 1.5 %
    # for A, 1.9 % for D: the path's modes change slowly and a change of basis re-bases the
    # quasi-static part instead of stepping it); the peak during the move within 1 %
    for c in ("A", "D"):
        fine = mr.move_response(robots[c], t, theta, modes_every=5)
        np.testing.assert_allclose(fine.peak_residual_m, out[c].peak_residual_m, rtol=0.03)
        np.testing.assert_allclose(fine.peak_move_m, out[c].peak_move_m, rtol=0.01)


def test_bad_input(robots):
    robot = robots["D"]
    t, theta = host_move([0.0, 10.0, 40.0, 0.0], [5.0, 12.0, 42.0, 0.0], 0.05)
    with pytest.raises(InputError, match="uniform step"):
        mr.move_response(robot, t * np.linspace(1.0, 1.1, t.size), theta)
    with pytest.raises(InputError, match="theta_rad"):
        mr.move_response(robot, t, theta[:, :3])
    with pytest.raises(InputError, match="tolerance_m"):
        mr.move_response(robot, t, theta, tolerance_m=0.0)
    with pytest.raises(InputError, match="modes_every"):
        mr.move_response(robot, t, theta, modes_every=0)
    with pytest.raises(InputError, match="method"):
        mr.move_response(robot, t, theta, method="euler")
    with pytest.raises(WorkspaceError, match="host theta2"):
        bad = theta.copy()
        bad[-1, 1] = np.radians(80.0)
        mr.move_response(robot, t, bad)


# -- Exudyn: a flexible link with a tip mass on a hub ---------------------------------------------
LINK = {"length_m": 1.0, "width_m": 0.03, "thickness_m": 0.01, "young_pa": 70e9, "density_kgm3": 2700.0, "tip_kg": 0.5,
        "elements": 8, "move_s": 0.4, "turn_rad": 0.1, "after_s": 1.0}


def hub_motion(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hub's rest-to-rest angle [rad], rate [rad/s] and acceleration [rad/s^2] (7th order)."""
    T, d = LINK["move_s"], LINK["turn_rad"]
    s = np.clip(t_s / T, 0.0, 1.0)
    return (d * rest_to_rest(t_s, T), d * (140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6) / T,
            d * (420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5) / T**2)


def exudyn_link_tip(exu) -> tuple[np.ndarray, np.ndarray]:
    """Exudyn: ANCFCable2D elements (geometrically exact Euler-Bernoulli, no rotary inertia)
    clamped (GenericJoint) to a rigid hub whose angle is prescribed (CoordinateConstraint with
    an offset user function), a mass point at the tip; generalized-alpha (spectral radius 0.9:
    no numerical damping at the link's 4.4 Hz with 0.5 ms steps). Returns the record times [s]
    and the tip's transverse displacement in the hub frame [m]."""
    from exudyn.itemInterface import (
        CoordinateConstraint,
        GenericJoint,
        MarkerBodyRigid,
        MarkerNodeCoordinate,
        MarkerNodeRigid,
        NodePoint2DSlope1,
        NodePointGround,
        ObjectANCFCable2D,
        ObjectGround,
        ObjectMassPoint2D,
        RevoluteJoint2D,
        SensorNode,
    )
    from exudyn.utilities import InertiaCuboid

    p = LINK
    length, n = p["length_m"], p["elements"]
    ei = p["young_pa"] * p["width_m"] * p["thickness_m"] ** 3 / 12
    ea = p["young_pa"] * p["width_m"] * p["thickness_m"]
    rho_a = p["density_kgm3"] * p["width_m"] * p["thickness_m"]
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))
    coord0 = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0])), coordinate=0))
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[length * i / n, 0, 1, 0])) for i in range(n + 1)]
    for i in range(n):
        mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[nodes[i], nodes[i + 1]], length=length / n, massPerLength=rho_a,
                                        bendingStiffness=ei, axialStiffness=ea))
    mbs.AddObject(ObjectMassPoint2D(mass=p["tip_kg"], nodeNumber=nodes[-1]))
    hub = mbs.CreateRigidBody(referencePosition=[0, 0, 0], inertia=InertiaCuboid(1000, [0.01] * 3), create2D=True, returnDict=True)
    on_hub = mbs.AddMarker(MarkerBodyRigid(bodyNumber=hub["bodyNumber"], localPosition=[0, 0, 0]))
    mbs.AddObject(GenericJoint(markerNumbers=[mbs.AddMarker(MarkerNodeRigid(nodeNumber=nodes[0])), on_hub], constrainedAxes=[1, 1, 0, 0, 0, 1]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[on_hub, mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0]))]))
    angle = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=hub["nodeNumber"], coordinate=2))
    mbs.AddObject(CoordinateConstraint(markerNumbers=[coord0, angle], offset=0.0,
                                       offsetUserFunction=lambda mbs, t, item, offset: float(hub_motion(np.array([t]))[0][0])))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], outputVariableType=exu.OutputVariableType.Position, storeInternal=True))
    mbs.Assemble()
    settings = exu.SimulationSettings()
    end_s, dt = p["move_s"] + p["after_s"], 5e-4
    settings.timeIntegration.numberOfSteps = int(round(end_s / dt))
    settings.timeIntegration.endTime = end_s
    settings.timeIntegration.generalizedAlpha.spectralRadius = 0.9
    settings.timeIntegration.newton.useModifiedNewton = True
    settings.timeIntegration.newton.relativeTolerance = 1e-6
    settings.timeIntegration.verboseMode = 0
    settings.linearSolverType = exu.LinearSolverType.EigenSparse
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = 1e-3
    mbs.SolveDynamic(settings)
    data = mbs.GetSensorStoredData(sensor)
    t = data[:, 0]
    theta = hub_motion(t)[0]
    return t, -np.sin(theta) * data[:, 1] + np.cos(theta) * data[:, 2]


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_flexible_link_against_exudyn():
    """The same link in cmrobot.fem (8 Euler-Bernoulli elements, no rotary inertia, in the
    hub's frame: a_rigid = (-theta'^2 x, theta'' x), alpha = theta'') through the KED
    routine, and in Exudyn (nonlinear, in the world): tip deflection within 2 % of the peak
    and the residual's frequency within 1 %."""
    exu = pytest.importorskip("exudyn")
    p = LINK
    frame = fem.Frame()
    root, tip = frame.add_node(0.0, 0.0, 0.0), frame.add_node(p["length_m"], 0.0, 0.0)
    material = fem.Material(p["young_pa"], 26e9, p["density_kgm3"])
    frame.add_member(root, tip, p["elements"], material, fem.rectangle(p["thickness_m"], p["width_m"]),
                     formulation="euler-bernoulli", ref_vector=(0, 0, 1), rotary_inertia=False)
    frame.add_mass(tip, p["tip_kg"])
    frame.fix(root)
    system = frame.assemble()
    t = np.arange(int(round(p["move_s"] / 1e-3)) + 1) * 1e-3
    _, rate, accel = hub_motion(t)
    x = system.node_xyz_m[:, 0]
    rigid = np.zeros((t.size, system.n_nodes, 6))
    rigid[:, :, 0] = -(rate**2)[:, None] * x
    rigid[:, :, 1] = accel[:, None] * x
    rigid[:, :, 5] = accel[:, None]
    ked = mr.frame_move_response(system, t, rigid.reshape(t.size, -1), outputs=[(tip, "uy")],
                                 damping=fem.RayleighDamping(0.0, 0.0), record_after_s=p["after_s"])
    t_exu, w_exu = exudyn_link_tip(exu)
    w_ked = np.interp(t_exu, ked.t_s, ked.displacement_m[:, 0])
    peak = np.abs(w_exu).max()
    assert peak > 1e-3  # a deflection worth comparing (m)
    np.testing.assert_allclose(w_ked, w_exu, rtol=0, atol=0.02 * peak)
    after = t_exu > p["move_s"] + 0.05
    tt, ww = t_exu[after], w_exu[after]
    k = np.flatnonzero(np.diff(np.sign(ww)) != 0)
    crossings = tt[k] - ww[k] * (tt[k + 1] - tt[k]) / (ww[k + 1] - ww[k])  # zero crossings, interpolated
    f_exu = 0.5 * (crossings.size - 1) / (crossings[-1] - crossings[0])  # half a period between crossings
    np.testing.assert_allclose(ked.dominant_frequency_hz, f_exu, rtol=0.01)
