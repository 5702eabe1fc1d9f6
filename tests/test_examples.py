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
    newmark = simulate_vibration(robot, pose, t_end_s=1.0, method="newmark", extend_record=False)  # the peak is in the first 1 s
    np.testing.assert_allclose(numbers["max_z_mm"], 1e3 * newmark.metrics["z"].max_amplitude_m, rtol=1e-3)


def test_calibrate_table6():
    """The Table-6 procedure: what two amplitudes determine, and one-parameter calibrations
    whose numbers are recomputed here independently of the calibration."""
    from cmrobot.dynamics.vibration import simulate_vibration

    example = load_example("calibrate_table6")
    numbers = example.run(candidates=("fIy", "reducer_stiffness_nm_per_rad"), compare_configs=("A", "D"))
    paper = numbers["identifiability"]["paper_set"]
    assert paper["no_effect"] == ["fIz", "fJ"] and set(paper["undetermined"]) == {"fIy", "fIz", "fA", "fJ"}
    assert set(numbers["identifiability"]["amplitude_set"]["undetermined"]) == set(example.CANDIDATES)
    robot = cmrobot.load("D")
    pose = robot.solve(np.radians(example.HOST_DEG), host=True)
    y_mm, z_mm = example.TABLE6_MM["experiment"]
    for name, keyword in (("fIy", "factors"), ("reducer_stiffness_nm_per_rad", "reducer_stiffness_nm_per_rad")):
        s = numbers["single"][name]
        value = {name: s["value"]} if keyword == "factors" else s["value"]
        check = simulate_vibration(robot, pose, dt_s=1e-4, t_end_s=1.0, **{keyword: value})  # the calibration's grid
        # the same samples (modal-exact is causal: a longer record leaves them unchanged)
        np.testing.assert_allclose([1e3 * check.metrics["y"].max_amplitude_m, 1e3 * check.metrics["z"].max_amplitude_m],
                                   [s["max_y_mm"], s["max_z_mm"]], rtol=1e-10)
        np.testing.assert_allclose([s["misses"]["max_y"], s["misses"]["max_z"]],
                                   [(s["max_y_mm"] - y_mm) / example.UNCERTAINTY_MM, (s["max_z_mm"] - z_mm) / example.UNCERTAINTY_MM],
                                   rtol=1e-12)
        assert s["converged"]
        # one parameter sets the overall size: Z (the larger amplitude) is met within 2 uncertainties;
        # Y then follows the pose's Y/Z ratio, and "poor fit" says exactly whether it missed by more
        assert abs(s["misses"]["max_z"]) <= 2.0
        assert s["poor_fit"] == (max(abs(s["misses"]["max_y"]), abs(s["misses"]["max_z"])) > 2.0)
        # softer: the calibrated D vibrates slower than the uncalibrated one, and D still faster than A
        applied = numbers["applied"][name]
        assert applied["D"]["period_z_s"] > numbers["uncalibrated"]["D"]["period_z_s"]
        assert applied["D"]["first_frequency_hz"] > applied["A"]["first_frequency_hz"]
    # two calibrations that meet D's Z amplitude disagree on A: the amplitudes cannot tell them apart
    a_fiy, a_k = numbers["applied"]["fIy"]["A"]["max_z_mm"], numbers["applied"]["reducer_stiffness_nm_per_rad"]["A"]["max_z_mm"]
    assert abs(a_fiy - a_k) > 0.2 * a_fiy
    # the Y/Z ratio moves more over the workspace than over a 60 x range of fIy and 10 x of fA
    factors_lo, factors_hi = numbers["yz_ratio_over_factors"]
    poses_lo, poses_hi = numbers["yz_ratio_over_poses"]
    assert poses_hi / poses_lo > 2 * factors_hi / factors_lo
    assert "| fIy |" in example.report(numbers)
