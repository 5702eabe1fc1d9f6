"""The one KED engine (cmrobot.dynamics.move_response): a 1-DOF oscillator's closed form, the
settling rule on the envelope, and Exudyn on a flexible link with a tip mass (the robot's
flexible response, on the same engine, is tested in tests/motion/test_flexible.py)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from cmrobot import fem
from cmrobot.dynamics import move_response as mr


def rest_to_rest(t_s: np.ndarray, duration_s: float) -> np.ndarray:
    """7th-order rest-to-rest profile s(t) in [0, 1] (zero velocity, acceleration and jerk at both ends)."""
    s = np.clip(t_s / duration_s, 0.0, 1.0)
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


# -- a single mode in closed form ---------------------------------------------------------------
def one_dof(mass_kg: float, omega_rad_s: float, n_t: int) -> mr.Stage:
    """A unit-modal-mass oscillator on one DOF (u), as the modal integration sees it."""
    phi = np.array([[1.0 / np.sqrt(mass_kg)]])
    return mr.Stage(0, n_t - 1, np.array([omega_rad_s**2]), phi, sp.csr_matrix([[mass_kg]]), phi)


def base_loads(stage: mr.Stage, accel: np.ndarray):
    """The engine's load callback for a base acceleration ``accel`` (n_t, 1): -M a on the modes, no static part."""
    modal = -(accel @ (stage.mass_full @ stage.modes_full))

    def loads(st, first, stop):
        return modal[first : stop + 1], np.zeros_like(modal[first : stop + 1])

    return loads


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

    st = one_dof(mass, w, t.size)
    resp = mr.respond([st], base_loads(st, accel), t, dt, np.array([0]), damping=fem.RayleighDamping(0.0, 0.0),
                      tolerance_m=1e-4, record_after_s=0.5)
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
    st = one_dof(mass, w, t.size)
    resp = mr.respond([st], base_loads(st, accel), t, dt, np.array([0]), damping=damping, tolerance_m=1e-4, record_after_s=None)
    amplitude = resp.residual_envelope_m[0]
    tau = np.arange(resp.residual_envelope_m.size) * dt
    np.testing.assert_allclose(resp.residual_envelope_m, amplitude * np.exp(-zeta * w * tau), rtol=1e-9)  # a single mode's envelope
    assert resp.settling.settled
    # the crossing is interpolated linearly between 1 ms samples of an exponential: ~dt^2 x rate^2 / 8
    np.testing.assert_allclose(resp.settling.settling_time_s, np.log(amplitude / 1e-4) / (zeta * w), rtol=0, atol=1e-6)
    free = resp.displacement_m[t.size - 1 :, 0]
    assert np.all(np.abs(free) <= resp.residual_envelope_m * (1 + 1e-12))  # the envelope bounds |u|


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
    assert ked.stage_poses == (t.size - 1,)  # one set of modes: the link's matrices do not change in the hub's frame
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


def test_short_and_long_stretches_step_the_same_recurrence(monkeypatch):
    """A stretch shorter than SHORT_STRETCH is stepped with all modes at once, a longer one by
    an IIR filter per mode: the same exact propagator, so the same history and final state
    to round-off (1e-12 of the response) on random loads of 6 modes from 1 to 80 Hz."""
    rng = np.random.default_rng(3)
    omega2 = (2 * np.pi * np.linspace(1.0, 80.0, 6)) ** 2
    E, G0, G1 = fem.modal_integration.modal_step_matrices(omega2, 0.5 + 1e-4 * omega2, 1e-3, "exact")
    q0, v0 = rng.normal(size=6) * 1e-3, rng.normal(size=6) * 1e-2
    loads = rng.normal(size=(3 * mr.SHORT_STRETCH, 6))
    filtered = mr._propagate(E, G0, G1, q0, v0, loads)
    monkeypatch.setattr(mr, "SHORT_STRETCH", loads.shape[0] + 1)  # the same stretch, stepped
    stepped = mr._propagate(E, G0, G1, q0, v0, loads)
    for got, want in zip(stepped, filtered):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
