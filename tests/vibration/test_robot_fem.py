"""The beam model of the posed robot: geometry from Pinocchio, orientation, hinges,
peer code, and the paper's qualitative results checked (not assumed)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.sparse.linalg

import cmrobot
from cmrobot import fem
from cmrobot.bridge.beam_model import build_beam_model
from cmrobot.cli.main import main
from cmrobot.dynamics.vibration import (
    ROUND_OFF_RATIO,
    Excitation,
    beam_model_at,
    natural_frequencies,
    simulate_vibration,
)

HOST = np.radians([0.0, 10.0, 40.0, 0.0])


@pytest.fixture
def posed(robots):
    return {c: (r, r.solve(HOST, host=True)) for c, r in robots.items()}


def test_nodes_are_the_pinocchio_points_and_sections_follow_the_link_frames(posed):
    robot, pose = posed["D"]
    beam = build_beam_model(robot, pose)
    assert 50 <= beam.n_elements <= 70  # the paper's D has about 60
    points = robot.frame_positions(pose)
    for name, node in beam.point_nodes.items():
        if name in points:
            np.testing.assert_allclose(beam.frame.nodes[node].xyz_m, points[name], atol=1e-12)
    model = robot.model
    data = model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(model, data, pose.q)
    for link, elements in beam.member_elements.items():
        z_link = data.oMf[model.getFrameId(link)].rotation[:, 2]
        for e in elements:
            np.testing.assert_allclose(beam.frame.elements[e].rotation[2], z_link, atol=1e-12)  # section axis = link z


def test_first_frequency_at_the_workspace_corners_obeys_the_rayleigh_bound(robots):
    """At the corners of the workspace every configuration is a structure (assembly checks
    for mechanisms) and its first frequency lies below the Rayleigh quotient of any trial
    shape (the minimum principle): here the static deflections under a load at A13 along
    x, y and z. The eigen-pair itself satisfies K phi = lambda M phi."""
    for robot in robots.values():
        for host in np.radians([[0, -7.49, 18.03, 0], [0, 37.4, 70, 0], [40, -7.49, 70, 30], [-90, 37.4, 18.03, -60]]):
            pose = robot.solve(host, host=True)
            modes = natural_frequencies(robot, pose, n_modes=3)
            system = modes.beam.frame.assemble()
            K, M = system.stiffness, system.mass
            bound = np.inf
            for dof in ("ux", "uy", "uz"):
                q = scipy.sparse.linalg.spsolve(K.tocsc(), system.reduce(system.force_vector(modes.beam.end_node, dof, 1.0)))
                bound = min(bound, float(q @ (K @ q)) / float(q @ (M @ q)))
            lam = (2 * np.pi * modes.frequencies_hz[0]) ** 2
            assert 0 < lam <= bound * (1 + 1e-9), (robot.config, np.degrees(host), lam, bound)
            phi = modes.modal.modes_reduced[:, 0]
            # residual of the eigen-equation relative to |K phi|: the solver's accuracy, 1e-8
            assert np.linalg.norm(K @ phi - lam * (M @ phi)) <= 1e-8 * np.linalg.norm(K @ phi)


def test_free_actuated_joints_make_a_mechanism(posed):
    robot, pose = posed["B"]
    beam = build_beam_model(robot, pose, reducer_stiffness_nm_per_rad=0.0)
    with pytest.raises(fem.MechanismError, match="node|hinge"):
        beam.frame.assemble()


def test_frame_export_rebuilds_the_same_model(posed, tmp_path):
    out = tmp_path / "frame.json"
    assert main(["frame", "--config", "D", "--theta", "0,10,40,0", "--host", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "fem-frame/2" and doc["cmrobot"]["excitation"]["point"] == "A13"
    rebuilt = fem.modal_analysis(fem.frame_from_dict(doc).assemble(), 8).frequencies_hz
    robot, pose = posed["D"]
    built_here = fem.modal_analysis(beam_model_at(robot, pose).frame.assemble(), 8).frequencies_hz
    # the JSON carries every number with repr precision: the same model, to round-off
    np.testing.assert_allclose(rebuilt, built_here, rtol=1e-12)
    # natural_frequencies turns one model (built at the workspace centre) to the pose: its node
    # coordinates differ from a model built there by round-off (1e-16 m), which the eigenvalues
    # of this stiff, light frame amplify ~1e4 times
    np.testing.assert_allclose(natural_frequencies(robot, pose, n_modes=8).frequencies_hz, built_here, rtol=1e-10)
    element = doc["elements"][0]
    assert {"E_pa", "G_pa", "rho_kgm3", "area_m2", "iy_m4", "iz_m4", "j_m4", "ip_m4", "shear_area_y_m2", "shear_area_z_m2", "ref_vector_z"} <= set(element)


def test_opensees_agrees_on_the_robot_model(posed):
    pytest.importorskip("openseespy.opensees", reason="OpenSeesPy (and the system BLAS) not installed", exc_type=ImportError)
    from cmrobot.fem.opensees import opensees_frequencies_hz, opensees_newmark

    robot, pose = posed["D"]
    beam = build_beam_model(robot, pose, reducer_stiffness_nm_per_rad=robot.params["reducer_stiffness_nm_per_rad"], torsional_inertia="torsion_constant")
    system = beam.frame.assemble()
    np.testing.assert_allclose(fem.modal_analysis(system, 10).frequencies_hz, opensees_frequencies_hz(beam.frame, 10), rtol=1e-8)
    dt, n = 1e-4, 3000
    pulse = fem.HalfSinePulse(-50.0, 0.01)
    damping = fem.RayleighDamping.from_ratios(5.0, 0.02, 60.0, 0.02)
    outputs = [(beam.end_node, "uy"), (beam.end_node, "uz")]
    theirs = opensees_newmark(beam.frame, beam.end_node, "uz", pulse.sample(dt * np.arange(n + 1), dt), dt, n, outputs, damping)
    ours = fem.simulate(system, duration_s=n * dt, dt_s=dt, outputs=outputs, loads=[fem.NodalLoad(pulse, beam.end_node, "uz")],
                        damping=damping, method="newmark")
    np.testing.assert_allclose(ours.displacement, theirs, atol=1e-9 * np.abs(theirs).max())


def test_paper_qualitative_results(posed):
    """D's first in-plane frequency is above A's (the paper's companion study: 135.94 %),
    Y amplitude < Z amplitude, and the Z amplitude falls from A to D."""
    modes = {c: natural_frequencies(r, p, n_modes=6) for c, (r, p) in posed.items()}
    f1 = {c: m.first_in_plane_hz() for c, m in modes.items()}
    assert f1["B"] > f1["A"] and f1["C"] > f1["A"] and f1["D"] > f1["A"]
    results = {c: simulate_vibration(r, p, t_end_s=1.0, extend_record=False) for c, (r, p) in posed.items()}
    for c, result in results.items():  # the Z response is matched to an in-plane mode, not a lateral one
        k = result.metrics["z"].matched_mode
        assert abs(modes[c].end_direction[k][0]) < 0.5, (c, k)
    for c, result in results.items():
        assert result.metrics["y"].max_amplitude_m < result.metrics["z"].max_amplitude_m, c
    assert results["D"].metrics["z"].max_amplitude_m < results["A"].metrics["z"].max_amplitude_m
    assert results["D"].metrics["z"].dominant_period_s < results["A"].metrics["z"].dominant_period_s
    # attenuation to 5 %: ~1 % modal damping at 10-17 Hz needs 3-4 s, so a 6 s window
    settle = {c: simulate_vibration(r, p, t_end_s=6.0).metrics["z"].attenuation_time_s for c, (r, p) in posed.items() if c in "AD"}
    assert settle["D"] < settle["A"], settle


def test_excitation_shapes_and_methods_agree(posed):
    robot, pose = posed["C"]
    fixed = {"extend_record": False}  # the same 0.3 s record for every series compared
    exact = simulate_vibration(robot, pose, t_end_s=0.3, dt_s=2e-4, **fixed)
    newmark = simulate_vibration(robot, pose, t_end_s=0.3, dt_s=2e-4, method="newmark", **fixed)
    # average-acceleration Newmark vs the exact modal solution: second order in dt
    np.testing.assert_allclose(newmark.z_m, exact.z_m, atol=2e-2 * np.abs(exact.z_m).max())
    release = simulate_vibration(robot, pose, excitation=Excitation("release", -50.0), t_end_s=0.3, **fixed)
    # the release starts at the static deflection under -50 N: K u0 = F
    beam = build_beam_model(robot, pose, reducer_stiffness_nm_per_rad=robot.params["reducer_stiffness_nm_per_rad"])
    system = beam.frame.assemble()
    u0 = system.solve_static(system.force_vector(beam.end_node, "uz", -50.0))
    np.testing.assert_allclose(release.z_m[0], u0[6 * beam.end_node + 2], rtol=1e-10)
    t = np.linspace(0, 0.02, 41)
    series = simulate_vibration(robot, pose, excitation=Excitation("series", series_t_s=tuple(t), series_f_n=tuple(-50.0 * np.sin(np.pi * t / 0.02))), t_end_s=0.3, **fixed)
    half = simulate_vibration(robot, pose, excitation=Excitation("half-sine", -50.0, 0.02), t_end_s=0.3, **fixed)
    np.testing.assert_allclose(series.z_m, half.z_m, atol=1e-3 * np.abs(half.z_m).max())


def test_bad_vibration_input(posed):
    robot, pose = posed["A"]
    with pytest.raises(cmrobot.InputError, match="dt"):
        simulate_vibration(robot, pose, dt_s=0.0)
    with pytest.raises(cmrobot.InputError, match="one step|duration"):
        simulate_vibration(robot, pose, dt_s=1e-3, t_end_s=1e-4)
    with pytest.raises(cmrobot.InputError, match="force_n"):
        Excitation("rectangular", float("nan"))


def test_a_yawed_arm_moves_along_world_x_too(robots):
    """The arm turned by theta1 about z is the same structure turned: A13's in-plane response
    (Y at theta1 = 0) splits into world X and Y as the reach direction (-sin, cos, 0); Z is
    unchanged. The first release recorded only Y and Z and lost the X part. Tolerance: the
    two models differ by a rotation of every node and section (round-off, 1e-9 of the peak)."""
    robot = robots["D"]
    straight = simulate_vibration(robot, robot.solve(HOST, host=True), t_end_s=0.3, extend_record=False)
    yaw = np.radians(35.0)
    turned = simulate_vibration(robot, robot.solve(HOST + np.array([yaw, 0, 0, 0]), host=True), t_end_s=0.3, extend_record=False)
    scale = np.abs(straight.z_m).max()
    np.testing.assert_allclose(turned.x_m, -np.sin(yaw) * straight.y_m, atol=1e-9 * scale)
    np.testing.assert_allclose(turned.y_m, np.cos(yaw) * straight.y_m, atol=1e-9 * scale)
    np.testing.assert_allclose(turned.z_m, straight.z_m, atol=1e-9 * scale)
    np.testing.assert_allclose(straight.x_m, 0.0, atol=1e-12 * scale)  # the arm plane is a symmetry plane
    assert turned.metrics["x"].max_amplitude_m > 0.3 * straight.metrics["y"].max_amplitude_m
    # the turned arm's X metrics are Y's scaled by sin(yaw): the same period, the same mode
    assert turned.metrics["x"].dominant_period_s == pytest.approx(straight.metrics["y"].dominant_period_s, rel=1e-9)
    # the straight arm's X is round-off (~1e-17 of Z): reported as no motion, not as the
    # period and decay of noise (which it was: a 25 Hz "period" and a 2.5 s "attenuation")
    still = straight.metrics_dict()["x"]
    assert (still["max_amplitude_m"], still["dominant_period_s"], still["attenuation_time_s"], still["settled"]) == (0.0, None, 0.0, True)
    assert still["matched_mode"] is None


def test_a_lateral_force_gives_a_lateral_response(tmp_path, capsys):
    """--direction x excites the lateral modes: X is the response (it printed zeros before)."""
    out = tmp_path / "lateral"
    assert main(["vibration", "--config", "B", "--direction", "x", "--t-end-s", "0.3", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    metrics = doc["configs"]["B"]["metrics"]
    assert metrics["x"]["max_amplitude_m"] > 1e3 * max(metrics["y"]["max_amplitude_m"], metrics["z"]["max_amplitude_m"], 1e-300)
    rows = np.loadtxt(out / "response_B.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(np.abs(rows[rows[:, 0] >= 0.01 - 1e-12, 1]).max(), metrics["x"]["max_amplitude_m"], rtol=1e-12)


def test_modes_cli_json(capsys):
    assert main(["modes", "--config", "D", "--theta", "0,10,40,0", "--host", "--n", "6", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    robot = cmrobot.load("D")
    expected = natural_frequencies(robot, robot.solve(HOST, host=True), n_modes=6).frequencies_hz
    np.testing.assert_allclose(doc["frequencies_hz"], expected, rtol=1e-12)
    assert doc["n_elements"] >= 50


def test_plain_modes_labels_each_mode_as_the_json_does(capsys):
    """Plain `modes` prints each mode's kind (lateral / in-plane / local), the same list as
    --json's mode_kinds; at theta1 = 0 the arm plane's normal is world x, so a lateral mode's
    A13 direction has |x| > 1/sqrt(2) and an in-plane one not."""
    argv = ["modes", "--config", "D", "--theta", "0,10,40,0", "--host", "--n", "8"]
    assert main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    lines = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("mode ")]
    assert [line[4] for line in lines] == doc["mode_kinds"] and len(lines) == 8
    assert {"lateral", "in-plane"} <= set(doc["mode_kinds"])
    for kind, direction in zip(doc["mode_kinds"], doc["end_direction"]):
        if kind != "local":
            assert (abs(direction[0]) > 2**-0.5) == (kind == "lateral"), (kind, direction)
    assert doc["first_lateral_hz"] == doc["frequencies_hz"][doc["mode_kinds"].index("lateral")]
    assert doc["first_in_plane_hz"] == doc["frequencies_hz"][doc["mode_kinds"].index("in-plane")]


def test_vibration_cli_outputs(tmp_path, capsys):
    out = tmp_path / "vib"
    assert main(["vibration", "--config", "A,D", "--theta", "0,10,40,0", "--t-end-s", "0.4", "--out", str(out)]) == 2  # needs --host
    assert "--host" in capsys.readouterr().err and not out.exists()
    assert main(["vibration", "--config", "A,D", "--theta", "0,10,40,0", "--host", "--t-end-s", "0.4", "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc["configs"]) == {"A", "D"} and doc["excitation"]["force_n"] == -50.0
    for config in "AD":
        rows = np.loadtxt(out / f"response_{config}.csv", delimiter=",", skiprows=1)
        assert (out / f"response_{config}.csv").read_text().splitlines()[0] == "t_s,x_m,y_m,z_m"
        after = rows[rows[:, 0] >= 0.01 - 1e-12]
        largest = np.abs(after[:, 1:]).max()
        for k, axis in ((2, "y"), (3, "z")):
            np.testing.assert_allclose(np.abs(after[:, k]).max(), doc["configs"][config]["metrics"][axis]["max_amplitude_m"],
                                       rtol=1e-12, atol=1e-300)
        # x is zero by the arm plane's symmetry at theta1 = 0: the CSV keeps the solve's
        # round-off, the metrics say no motion
        assert doc["configs"][config]["metrics"]["x"]["max_amplitude_m"] == 0.0
        assert np.abs(after[:, 1]).max() <= ROUND_OFF_RATIO * largest
    assert (out / "response.png").stat().st_size > 0 and "| D |" in (out / "metrics.md").read_text()
    assert main(["vibration", "--config", "A", "--dt-s", "-1", "--out", str(out)]) == 2
    assert "dt" in capsys.readouterr().err


def _vibration_json(argv, tmp_path, capsys, name):
    code = main(["vibration", "--config", "B", "--t-end-s", "0.1", "--dt-s", "0.001", "--out", str(tmp_path / name), "--json", *argv])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if code == 0 else None), captured.err


def test_force_n_sets_the_force_and_impulse_n_is_its_deprecated_alias(tmp_path, capsys):
    """--force-n is the force at A13 [N]; the old --impulse-n still works, warns in one line,
    and gives the same run; both at once is an error naming both."""
    code, new, err = _vibration_json(["--force-n", "-20"], tmp_path, capsys, "new")
    assert code == 0 and "deprecated" not in err
    assert new["excitation"]["force_n"] == -20.0
    code, default, _ = _vibration_json([], tmp_path, capsys, "default")
    # the response is linear in the force: -20 N gives 20/50 of the default -50 N's peak (round-off)
    np.testing.assert_allclose(new["configs"]["B"]["metrics"]["z"]["max_amplitude_m"],
                               0.4 * default["configs"]["B"]["metrics"]["z"]["max_amplitude_m"], rtol=1e-12)
    code, old, err = _vibration_json(["--impulse-n", "-20"], tmp_path, capsys, "old")
    assert code == 0 and old == new
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert warnings == ["cmrobot vibration: warning: --impulse-n is deprecated (its value is a force in N, not an impulse); "
                        "use --force-n -20"]
    code, _, err = _vibration_json(["--force-n", "-20", "--impulse-n", "-30"], tmp_path, capsys, "both")
    assert code == 2 and "--force-n -20 and --impulse-n -30 both given" in err and err.count("\n") == 1
    assert not (tmp_path / "both").exists()


def test_dynamics_map_reads_force_n_and_the_old_name(tmp_path, capsys):
    base = ["dynamics-map", "--config", "A", "--grid", "2", "--n-modes", "4", "--quiet", "--json"]
    assert main([*base, "--force-n", "-10", "--out", str(tmp_path / "new")]) == 0
    new = json.loads(capsys.readouterr().out)
    assert new["excitation"]["force_n"] == -10.0
    assert main([*base, "--impulse-n", "-10", "--out", str(tmp_path / "old")]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["maps"] == new["maps"] and "--impulse-n is deprecated" in captured.err
    assert main([*base, "--impulse-n", "-10", "--force-n", "-10", "--out", str(tmp_path / "both")]) == 2
    assert "both given" in capsys.readouterr().err and not (tmp_path / "both").exists()


def test_modes_static_animation(tmp_path):
    page = tmp_path / "mode.html"
    assert main(["modes", "--config", "B", "--theta", "0,10,40,0", "--host", "--static", str(page), "--mode", "2"]) == 0
    assert "mode 2" in page.read_text()


def test_member_sections_come_from_the_warping_analysis(posed):
    """The big arm's box gets the two shear areas of the warping analysis (verified against
    Cowper's thin-wall theory in tests/fem/test_section_solver.py), in-plane along the
    link's z and lateral along the pin; the hand formulas (k = 6/5) remain as a check."""
    from cmrobot.fem.section_solver import warping_rectangle

    robot, pose = posed["D"]
    p = robot.params
    expected = warping_rectangle(p["big_arm_b_m"], p["big_arm_h_m"], p["big_arm_wall_m"],
                                 poissons_ratio=p["link_young_pa"] / (2 * p["link_shear_pa"]) - 1)
    props = next(e for e in build_beam_model(robot, pose).frame.elements if e.name.startswith("big_arm")).properties
    assert (props.shear_area_y_m2, props.shear_area_z_m2, props.j_m4) == (
        expected.shear_area_y_m2, expected.shear_area_z_m2, expected.j_m4)
    # the webs parallel to the longer side carry more shear: in-plane (z) when h > b
    assert (props.shear_area_z_m2 > props.shear_area_y_m2) == (p["big_arm_h_m"] > p["big_arm_b_m"])
    hand = next(e for e in build_beam_model(robot, pose, section_method="hand").frame.elements
                if e.name.startswith("big_arm")).properties
    # the mesh integrates the polygon's area exactly up to round-off of the wall coordinates
    np.testing.assert_allclose(hand.area_m2, props.area_m2, rtol=1e-9)
    np.testing.assert_allclose([hand.shear_area_y_m2, hand.shear_area_z_m2], [hand.area_m2 / 1.2] * 2, rtol=1e-12)


def test_results_carry_the_settings_that_made_them_and_count_modes_from_one(posed):
    robot, pose = posed["D"]
    result = simulate_vibration(robot, pose, dt_s=2e-4, t_end_s=0.5, threshold_ratio=0.1, locked=True, extend_record=False)
    assert (result.dt_s, result.t_end_s, result.threshold_ratio, result.formulation) == (2e-4, 0.5, 0.1, "timoshenko")
    assert result.locked and result.reducer_stiffness_nm_per_rad is None and result.params == robot.params
    doc = result.metrics_dict()["z"]
    # the JSON's mode number is the 1-based position of the matched frequency among the modes
    k = int(np.argmin(np.abs(result.frequencies_hz - doc["matched_mode_frequency_hz"])))
    assert doc["matched_mode"] == k + 1 == result.metrics["z"].matched_mode + 1


def test_a_plain_urdf_has_no_beam_model_and_says_so():
    import importlib.metadata

    share = importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    ur5 = cmrobot.load_urdf(share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf")
    pose = ur5.solve(np.zeros(len(ur5.actuated_joints)))
    for call in (natural_frequencies, simulate_vibration):
        with pytest.raises(cmrobot.ModelError, match="carries no beam model"):
            call(ur5, pose)
