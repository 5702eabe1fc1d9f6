"""The examples run, and their numbers agree with independent recomputations."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy.linalg

import cmrobot
from cmrobot.dynamics.vibration import beam_model_at, simulate_vibration


def load_example(name: str):
    path = Path(__file__).resolve().parents[1] / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_quick_tour():
    host_deg = (0.0, 10.0, 40.0, 0.0)
    numbers = load_example("quick_tour").tour("D", host_deg)
    # D's forearm motor angle is absolute: theta3 = thetaA3 + theta2; its gripper motor turns half as far
    np.testing.assert_allclose(numbers["motor_angles_deg"], [0.0, 10.0, 50.0, 0.0], atol=1e-12)
    robot = cmrobot.load("D")
    pose = robot.solve(np.radians(host_deg), host=True)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, pose.q)
    # A13 from Pinocchio's frame placement directly (closure to 1e-10 m)
    np.testing.assert_allclose(numbers["A13_m"], data.oMf[model.getFrameId("A13")].translation, atol=1e-12)
    # Jx, Jz: a body-by-body parallel-axis sum in the world frame (not crba's composite)
    jx = jz = 0.0
    for j in range(model.njoints):
        placement = data.oMi[j]
        inertia = model.inertias[j]
        com = placement.act(inertia.lever)
        tensor = placement.rotation @ inertia.inertia @ placement.rotation.T
        jx += tensor[0, 0] + inertia.mass * (com[1] ** 2 + com[2] ** 2)
        jz += tensor[2, 2] + inertia.mass * (com[0] ** 2 + com[1] ** 2)
    # ~100 terms of ~1-10 kg m^2 summed in another order: round-off 1e-12 relative
    np.testing.assert_allclose([numbers["Jx_kgm2"], numbers["Jz_kgm2"]], [jx, jz], rtol=1e-12)
    # first frequency: LAPACK's dense generalised eigenproblem of the same beam model
    system = beam_model_at(robot, pose).frame.assemble()
    lam = scipy.linalg.eigh(system.stiffness.toarray(), system.mass.toarray(), eigvals_only=True, subset_by_index=[0, 0])
    np.testing.assert_allclose(numbers["first_frequency_hz"], np.sqrt(lam[0]) / (2 * np.pi), rtol=1e-9)
    # peak Z: the full-system Newmark integration (a different solver) at the same step;
    # its time-discretisation error at 0.1 ms on a ~17 Hz response is ~1e-4 of the peak
    newmark = simulate_vibration(robot, pose, t_end_s=1.0, method="newmark")
    np.testing.assert_allclose(numbers["max_z_mm"], 1e3 * newmark.metrics["z"].max_amplitude_m, rtol=1e-3)
