"""Closed-loop motor torques verified three independent ways: the power balance against
Pinocchio's energies, static torques against the gradient of the potential energy, and a
forward simulation with Pinocchio's constrained dynamics driven by the torques."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import cmrobot
from cmrobot.motion import MotorTorques, Trajectory, closed_loop_torques, static_torques

from .conftest import QuinticMove, loaded_robot

CONFIGS = list(cmrobot.CONFIGURATIONS)


def _energy_j(robot, q, v) -> float:
    """Kinetic + potential energy of the whole tree [J] (Pinocchio's own functions)."""
    data = robot.model.createData()
    return pin.computeKineticEnergy(robot.model, data, q, v) + pin.computePotentialEnergy(robot.model, data, q)


@pytest.mark.parametrize("method", ["pinocchio", "batch"])
@pytest.mark.parametrize("config", CONFIGS)
def test_motor_power_is_the_rate_of_change_of_the_mechanism_energy(config, method):
    """sum_i tau_i theta_dot_i = d/dt (T + V) along the move, T and V from Pinocchio's
    computeKineticEnergy / computePotentialEnergy of the closed configurations.

    d/dt by the five-point stencil with h = 1 ms: truncation h^4 E^(5) ~ 1e-12 W, round-off
    ~ 1e-12 (closure to 1e-12 m) x 1e3 J/m / 1e-3 s ~ 1e-6 W against powers of ~1e2 W.
    Tolerance 1e-6 of the peak power, the issue's bar (measured: ~1e-9).
    """
    robot = loaded_robot(config)
    move = QuinticMove(robot)
    times = np.linspace(0.05, 0.75, 8)
    result = closed_loop_torques(robot, move(times), method=method)
    power = np.einsum("ki,ki->k", result.torque_nm, result.trajectory.theta_dot_rad_s)
    h = 1e-3
    rate = []
    for t in times:
        around = closed_loop_torques(robot, move(t + h * np.array([-2.0, -1.0, 1.0, 2.0])), method=method)
        e = [_energy_j(robot, q, v) for q, v in zip(around.q, around.v)]
        rate.append((e[0] - 8 * e[1] + 8 * e[2] - e[3]) / (12 * h))
    scale = np.abs(power).max()
    assert scale > 50.0  # a real move: the check is not vacuous
    np.testing.assert_allclose(power, rate, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("config", CONFIGS)
def test_static_torques_are_the_gradient_of_the_potential_energy(config):
    """G^T g(q) = dV(q(theta))/dtheta by central differences through the closure (each
    perturbed pose closed by Newton). Step 1e-5 rad: truncation ~1e-10 x V''' ~ 1e-8 N m,
    round-off ~1e-12 m x 1e3 N / 1e-5 ~ 1e-4 N m; tolerance 1e-6 of the largest torque
    (~1e2 N m)."""
    robot = loaded_robot(config)
    theta = robot.workspace.from_host(np.radians([20.0, 15.0, 45.0, 10.0]))
    pose = robot.solve(theta)
    tau = static_torques(robot, pose)
    data = robot.model.createData()
    gradient = np.zeros(4)
    for i in range(4):
        step = np.zeros(4)
        step[i] = 1e-5
        up = pin.computePotentialEnergy(robot.model, data, robot.solve(theta + step).q)
        down = pin.computePotentialEnergy(robot.model, data, robot.solve(theta - step).q)
        gradient[i] = (up - down) / 2e-5
    assert np.abs(tau).max() > 50.0
    np.testing.assert_allclose(tau, gradient, rtol=0, atol=1e-6 * np.abs(tau).max())
    # the yaw motor holds no weight (vertical axis), to round-off of the ~1e2 N m terms
    np.testing.assert_allclose(tau[0], 0.0, atol=1e-11)


def _rigid_constraints(robot):
    """The loop cuts as Pinocchio RigidConstraintModels (CONTACT_3D) and their data."""
    models = pin.StdVec_RigidConstraintModel()
    datas = pin.StdVec_RigidConstraintData()
    for cm in robot.constraint_models:
        rigid = pin.convertToRigidConstraintModel(robot.model, cm, pin.ReferenceFrame.LOCAL)
        models.append(rigid)
        datas.append(rigid.createData())
    return models, datas


def _kkt_acceleration(robot, data, q, v, u):
    """Forward dynamics of the tree with every closure (point cuts and joint couplings) as
    a bilateral constraint: [M J^T; J 0] [a; -lambda] = [u - h; -gamma] (least squares: the
    planar loops' 3-D cuts have redundant rows)."""
    model = robot.model
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nle(model, data, q, v)
    jac = robot.solver.jacobian(q)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    gamma = np.zeros(jac.shape[0])
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    cuts = [c for c in robot.closures if c.type == "point"]
    for k, c in enumerate(cuts):
        a1 = pin.getFrameClassicalAcceleration(model, data, model.getFrameId(c.frame1), lwa).linear
        a2 = pin.getFrameClassicalAcceleration(model, data, model.getFrameId(c.frame2), lwa).linear
        gamma[3 * k : 3 * k + 3] = a1 - a2
    n = model.nv
    kkt = np.block([[M, jac.T], [jac, np.zeros((jac.shape[0], jac.shape[0]))]])
    rhs = np.concatenate([u - h, -gamma])
    return np.linalg.lstsq(kkt, rhs, rcond=1e-12)[0][:n]


@pytest.mark.parametrize("config", CONFIGS)
def test_a_forward_simulation_driven_by_the_torques_reproduces_the_move(config):
    """RK4 (h = 2 ms) on the tree's state with the loops as constraints, driven by the
    computed torques at theta1..theta4 only: the motor angles follow the planned ones.

    A-C: Pinocchio's constraintDynamics with the loop cuts as RigidConstraintModels. D also
    has the bevel gear, a joint coupling RigidConstraintModel cannot express: its forward
    dynamics is the KKT system of Pinocchio's crba/nle with every closure row. No
    Baumgarte stabilisation was needed. Tolerance: RK4's global error ~ h^4 x (the motion's
    fifth derivative) ~ 1e-9 rad measured; 1e-8 rad, and the loops stay closed to 1e-9 m.
    """
    robot = loaded_robot(config)
    move = QuinticMove(robot)
    h = 2e-3
    t = np.arange(0.0, move.duration_s + h / 4, h / 2)
    plan = closed_loop_torques(robot, move(t), method="batch")
    model, data = robot.model, robot.model.createData()
    act = robot.solver.act_v
    if config == "D":
        def acceleration(q, v, u):
            return _kkt_acceleration(robot, data, q, v, u)
    else:
        models, datas = _rigid_constraints(robot)
        pin.initConstraintDynamics(model, data, models, datas)
        settings = pin.ProximalSettings(1e-12, 1e-10, 50)

        def acceleration(q, v, u):
            return pin.constraintDynamics(model, data, q, v, u, models, datas, settings)

    def f(q, v, k):
        u = np.zeros(model.nv)
        u[act] = plan.torque_nm[k]
        return v, acceleration(q, v, u)

    q, v = plan.q[0].copy(), plan.v[0].copy()
    worst = 0.0
    for k in range(0, len(t) - 1, 2):
        k1 = f(q, v, k)
        k2 = f(q + h / 2 * k1[0], v + h / 2 * k1[1], k + 1)
        k3 = f(q + h / 2 * k2[0], v + h / 2 * k2[1], k + 1)
        k4 = f(q + h * k3[0], v + h * k3[1], k + 2)
        q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        worst = max(worst, float(np.abs(q[robot.solver.act_q] - plan.trajectory.theta_rad[k + 2]).max()))
    assert np.abs(plan.trajectory.theta_rad[-1] - plan.trajectory.theta_rad[0]).max() > 0.5  # it moved
    assert worst < 1e-8, f"{config}: the simulated motor angles left the plan by {worst:.3e} rad"
    assert robot.solver.gap(q) < 1e-9


def test_per_motor_peak_rms_speed_and_power():
    """RMS of a sine over whole periods is amplitude / sqrt(2) (trapezoid: exact to the
    sampling, 1e-6 at 2001 samples); peak speed and power by hand."""
    t = np.linspace(0.0, 1.0, 2001)
    w = 2 * np.pi * 2.0
    theta = np.column_stack([np.sin(w * t) / w, np.zeros_like(t), t, t**2])
    theta_dot = np.column_stack([np.cos(w * t), np.zeros_like(t), np.ones_like(t), 2 * t])
    traj = Trajectory("A", t, theta, theta_dot, np.zeros_like(theta))
    torque = np.column_stack([100 * np.sin(w * t), np.full_like(t, -7.0), np.zeros_like(t), t])
    result = MotorTorques("A", traj, torque)
    np.testing.assert_allclose(result.rms_torque_nm(), [100 / np.sqrt(2), 7.0, 0.0, np.sqrt(1 / 3)], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(result.peak_torque_nm(), [100.0, 7.0, 0.0, 1.0], rtol=1e-5)
    np.testing.assert_allclose(result.peak_speed_rad_s(), [1.0, 0.0, 1.0, 2.0], rtol=1e-12)
    np.testing.assert_allclose(result.peak_power_w()[3], 2.0, rtol=1e-12)  # t * 2t at t = 1


def test_the_payload_raises_the_holding_torques():
    """A box makes motors 2 and 3 hold more, by far more than round-off."""
    empty = cmrobot.load("D")
    theta = empty.workspace.from_host(np.radians([0.0, 10.0, 40.0, 0.0]))
    loaded = loaded_robot("D")
    t0, t1 = static_torques(empty, empty.solve(theta)), static_torques(loaded, loaded.solve(theta))
    assert np.all(np.abs(t1[1:3]) > np.abs(t0[1:3]) + 5.0), (t0, t1)
