"""The /v1 endpoints through the ASGI app: answers equal the in-process API to the last bit
(whatever copy of a robot served them and whatever it served before), carry the CLI's
--json fields in radians, and the workspace data the page relies on is right."""

from __future__ import annotations

import json
import math
import threading

import numpy as np
import pytest

import cmrobot
from cmrobot.cli import main as cli_main
from cmrobot.dynamics import natural_frequencies, simulate_vibration
from cmrobot.inertia import composite_inertia
from cmrobot.rigid.params import PARAMETERS, resolve_params
from cmrobot.rigid.workspace import PAPER_HOST_LIMITS_DEG

CONFIGS = ("A", "B", "C", "D")
HOST_DEG = (0.0, 10.0, 40.0, 0.0)


def post(client, path: str, body: dict, status: int = 200) -> dict:
    response = client.post(path, json=body)
    assert response.status_code == status, response.text
    return response.json()


def random_host(rng, workspace, count: int) -> np.ndarray:
    return rng.uniform(workspace.host_lower_rad, workspace.host_upper_rad, size=(count, 4))


def cli_json(capsys, argv) -> dict:
    assert cli_main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("config", CONFIGS)
def test_inertia_and_pose_equal_the_in_process_api_bit_for_bit(client, reference, config):
    rng = np.random.default_rng(100 + CONFIGS.index(config))
    robot = reference(config)
    for k, host in enumerate(random_host(rng, robot.workspace, 6)):
        as_host = k % 2 == 0  # both ways of giving a pose
        theta = host if as_host else robot.workspace.from_host(host)
        body = {"config": config, "theta_rad": theta.tolist(), "host": as_host}
        doc = post(client, "/v1/inertia", body)
        pose = robot.solve(theta, host=as_host)
        ref = composite_inertia(robot, pose)
        assert doc["theta_rad"] == pose.theta_rad.tolist() and doc["host_theta_rad"] == pose.host_theta_rad.tolist()
        assert (doc["Jx_kgm2"], doc["Jy_kgm2"], doc["Jz_kgm2"]) == (ref.Jx_kgm2, ref.Jy_kgm2, ref.Jz_kgm2)
        assert doc["inertia_tensor_kgm2"] == ref.inertia_tensor_kgm2.tolist()
        assert doc["mass_kg"] == ref.mass_kg and doc["com_m"] == ref.com_m.tolist()
        assert doc["closure_residual_m"] == pose.residual_m <= 1e-10
        shape = post(client, "/v1/pose", body)
        assert shape["q"] == robot.joint_values(pose)
        assert shape["points"] == {k: v.tolist() for k, v in robot.frame_positions(pose).items()}


def test_answers_do_not_depend_on_what_was_asked_before(client):
    """No continuation state leaks between requests: the same pose asked again after
    others (far away, other configurations) gets the identical answer."""
    rng = np.random.default_rng(7)
    workspace = cmrobot.load("D").workspace
    body = {"config": "D", "theta_rad": random_host(rng, workspace, 1)[0].tolist(), "host": True}
    first = post(client, "/v1/inertia", body)
    for host in random_host(rng, workspace, 10):
        post(client, "/v1/inertia", {"config": str(rng.choice(CONFIGS)), "theta_rad": host.tolist(), "host": True})
    assert post(client, "/v1/inertia", body) == first


def test_concurrent_requests_use_their_own_robot_and_equal_the_in_process_api(reference):
    """Fresh app, 24 requests at once over all configurations: robots are loaded while
    others compute (cmrobot.load is serialised: Xacro is not thread-safe) and each request
    closes its pose on a robot copy of its own."""
    from fastapi.testclient import TestClient

    from cmrobot.service import create_app

    rng = np.random.default_rng(21)
    workspace = cmrobot.load("A").workspace
    jobs = [(str(rng.choice(CONFIGS)), host) for host in random_host(rng, workspace, 24)]
    answers: dict[int, dict] = {}
    with TestClient(create_app(), raise_server_exceptions=False) as fresh:
        def ask(k: int) -> None:
            config, host = jobs[k]
            answers[k] = fresh.post("/v1/inertia", json={"config": config, "theta_rad": host.tolist(), "host": True}).json()

        threads = [threading.Thread(target=ask, args=(k,)) for k in range(len(jobs))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=120)
    for k, (config, host) in enumerate(jobs):
        robot = reference(config)
        pose = robot.solve(host, host=True)
        assert answers[k]["config"] == config
        assert answers[k]["theta_rad"] == pose.theta_rad.tolist()
        assert answers[k]["Jx_kgm2"] == composite_inertia(robot, pose).Jx_kgm2


def test_fields_are_the_cli_json_fields_in_radians(client, capsys):
    argv = ["--config", "D", "--theta", ",".join(str(v) for v in HOST_DEG), "--host", "--json"]
    body = {"config": "D", "theta_rad": np.radians(HOST_DEG).tolist(), "host": True}
    for command, path in (("pose", "/v1/pose"), ("inertia", "/v1/inertia"), ("modes", "/v1/modes")):
        cli = cli_json(capsys, [command, *argv])
        api = post(client, path, body)
        renamed = {k.replace("_deg", "_rad") for k in cli}
        assert set(api) == renamed, command
        for key in ("theta", "host_theta"):
            # the CLI prints degrees(theta_rad): one deg <-> rad round trip, a few ulp
            np.testing.assert_allclose(api[f"{key}_rad"], np.radians(cli[f"{key}_deg"]), rtol=1e-15, atol=1e-16)
        for key in cli.keys() - {"theta_deg", "host_theta_deg"}:
            assert api[key] == cli[key], (command, key)


def test_modes_equal_the_in_process_api(client, reference):
    robot = reference("C")
    body = {"config": "C", "theta_rad": np.radians(HOST_DEG).tolist(), "host": True, "n_modes": 6, "locked": True}
    doc = post(client, "/v1/modes", body)
    modes = natural_frequencies(robot, robot.solve(body["theta_rad"], host=True), n_modes=6, locked=True)
    assert doc["frequencies_hz"] == modes.frequencies_hz.tolist()
    assert doc["first_in_plane_hz"] == modes.first_in_plane_hz()
    assert doc["first_lateral_hz"] == modes.first_lateral_hz()  # one rule: the dynamics layer's
    assert doc["joints"] == "locked" and doc["n_elements"] == modes.n_elements


def test_first_lateral_mode_moves_a13_across_the_arm_plane_whatever_the_yaw(client):
    """Turning the whole arm about the vertical yaw axis changes no frequency (the beam
    model is the same structure rotated); the first lateral mode is the lowest one whose
    A13 translation (from the mode shape itself) lies along the arm plane's normal."""
    docs = {}
    for yaw in (0.0, 0.7):
        body = {"config": "D", "theta_rad": [yaw, *np.radians(HOST_DEG[1:]).tolist()], "host": True, "n_modes": 8}
        docs[yaw] = post(client, "/v1/modes", body)
    # a rotation about z only reorders round-off in assembly and eigen-solution
    np.testing.assert_allclose(docs[0.7]["frequencies_hz"], docs[0.0]["frequencies_hz"], rtol=1e-9)
    np.testing.assert_allclose(docs[0.7]["first_lateral_hz"], docs[0.0]["first_lateral_hz"], rtol=1e-9)
    np.testing.assert_allclose(docs[0.7]["first_in_plane_hz"], docs[0.0]["first_in_plane_hz"], rtol=1e-9)
    for yaw, doc in docs.items():
        normal = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        along = np.abs(np.asarray(doc["end_direction"]) @ normal)
        first = int(np.argmax(along >= 0.5))
        assert doc["first_lateral_hz"] == doc["frequencies_hz"][first]
        assert along[first] > 0.99  # A13 moves straight across the plane in that mode
        assert doc["first_in_plane_hz"] == doc["frequencies_hz"][int(np.argmax(along < 0.5))]


def test_vibration_equals_the_in_process_api(client, reference):
    robot = reference("B")
    body = {"config": "B", "theta_rad": np.radians(HOST_DEG).tolist(), "host": True, "t_end_s": 0.5, "dt_s": 2e-4,
            "kind": "half-sine", "force_n": -40.0, "duration_s": 0.008, "include_response": True}
    doc = post(client, "/v1/vibration", body)
    pose = robot.solve(body["theta_rad"], host=True)
    ref = simulate_vibration(robot, pose, excitation=cmrobot.dynamics.Excitation("half-sine", -40.0, 0.008, "z"), dt_s=2e-4, t_end_s=0.5)
    assert doc["metrics"] == json.loads(json.dumps(ref.metrics_dict()))
    assert doc["frequencies_hz"] == ref.frequencies_hz.tolist()
    assert doc["z_m"] == ref.z_m.tolist() and doc["t_s"] == ref.t_s.tolist()
    assert doc["excitation"] == ref.excitation.to_dict() and doc["dt_s"] == 2e-4 and doc["t_end_s"] == 0.5


def test_frame_is_the_cli_frame_in_radians(client, tmp_path):
    out = tmp_path / "frame.json"
    assert cli_main(["frame", "--config", "D", "--theta", "0,10,40,0", "--host", "-o", str(out)]) == 0
    cli = json.loads(out.read_text())
    api = post(client, "/v1/frame", {"config": "D", "theta_rad": np.radians(HOST_DEG).tolist(), "host": True})
    assert api.keys() == cli.keys() and api["schema"] == cli["schema"]
    for key in cli.keys() - {"cmrobot"}:
        assert api[key] == cli[key], key
    context, cli_context = api.pop("cmrobot"), cli.pop("cmrobot")
    np.testing.assert_allclose(context.pop("host_theta_rad"), np.radians(cli_context.pop("host_theta_deg")), rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(context.pop("theta_rad"), np.radians(cli_context.pop("theta_deg")), rtol=1e-15, atol=1e-16)
    assert context == cli_context


def test_configurations_give_the_papers_workspace_and_the_sheared_host_map(client):
    docs = {doc["name"]: doc for doc in client.get("/v1/configurations").json()}
    assert list(docs) == list(CONFIGS)
    limits = np.radians(PAPER_HOST_LIMITS_DEG)
    for name, doc in docs.items():
        np.testing.assert_array_equal(doc["host_lower_rad"], limits[:, 0])
        np.testing.assert_array_equal(doc["host_upper_rad"], limits[:, 1])
        assert "A13" in doc["points"] and len(doc["actuated_joints"]) == 4
        # A: motors at their joints; B-D: the forearm motor is absolute, theta3 = thetaA3 + theta2
        assert doc["host_map"][2] == ([0.0, 0.0, 1.0, 0.0] if name == "A" else [0.0, 1.0, 1.0, 0.0])
    # the paper's box of B-D's forearm motor: [10.54, 107.40] deg
    np.testing.assert_allclose(np.degrees([docs["B"]["motor_box_lower_rad"][2], docs["B"]["motor_box_upper_rad"][2]]),
                               [10.54, 107.40], atol=1e-12)


def test_parameters_list_every_parameter_with_its_default_unit_and_bounds(client):
    docs = {doc["name"]: doc for doc in client.get("/v1/parameters").json()}
    assert set(docs) == set(PARAMETERS)
    defaults = resolve_params()
    for name, doc in docs.items():
        assert doc["value"] == defaults[name] and doc["kind"] == PARAMETERS[name].kind
        assert doc["lower"] <= doc["value"] <= doc["upper"]  # the shipped set is inside the service's bounds
        if doc["kind"] == "positive":
            assert doc["lower"] == 0.0 and not doc["lower_inclusive"] and doc["value"] > 0
        if doc["kind"] == "real":
            assert doc["lower"] == -doc["upper"]
    assert [docs[n]["unit"] for n in ("big_arm_length_m", "motor1_mass_kg", "link_young_pa", "link_density_kgm3",
                                      "big_arm_zero_deg", "reducer_stiffness_nm_per_rad", "d_bevel_ratio")] == \
        ["m", "kg", "Pa", "kg/m^3", "deg", "N m/rad", "1"]
    assert docs["lev_rod1_length_m"]["derived"] and docs["lev_rod1_length_m"]["value"] == defaults["big_arm_length_m"]


@pytest.mark.parametrize("config", CONFIGS)
def test_slider_limits_are_the_workspace_slice_through_the_pose(client, reference, config):
    """Each interval's ends are on the workspace boundary (just inside at the end, outside
    just beyond it) and, where the paper fixes them, equal the analytic ranges."""
    rng = np.random.default_rng(300 + CONFIGS.index(config))
    robot = reference(config)
    workspace = robot.workspace
    for host in random_host(rng, workspace, 5):
        theta = workspace.from_host(host)
        doc = post(client, "/v1/limits", {"config": config, "theta_rad": theta.tolist()})
        lower, upper = np.array(doc["lower_rad"]), np.array(doc["upper_rad"])
        for i in range(4):
            for end, outward in ((lower[i], -1.0), (upper[i], 1.0)):
                probe = theta.copy()
                probe[i] = end
                assert workspace.contains(probe, tol_rad=1e-12)
                probe[i] = end + outward * 1e-9
                assert not workspace.contains(probe)
        h_lo, h_up = workspace.host_lower_rad, workspace.host_upper_rad
        if config != "A":  # forearm motor: theta2 + [thetaA3 range] (the sheared domain)
            np.testing.assert_allclose([lower[2], upper[2]], [theta[1] + h_lo[2], theta[1] + h_up[2]], rtol=0, atol=1e-15)
        if config == "D":  # gripper motor through the bevel gear: host range / ratio
            ratio = robot.params["d_bevel_ratio"]
            np.testing.assert_allclose([lower[3], upper[3]], [h_lo[3] / ratio, h_up[3] / ratio], rtol=0, atol=1e-15)


def test_scene_draws_the_pose_that_show_pose_draws(client, reference):
    """The page's pose updates (objects=false) are the transforms of the full drawing of
    cmrobot.viz.show_pose at that pose, and the scene holds every visual of the URDF."""
    import pinocchio as pin

    body = {"config": "D", "theta_rad": np.radians([20.0, 5.0, 60.0, 10.0]).tolist(), "host": True}
    full = post(client, "/v1/scene", body)["commands"]
    update = post(client, "/v1/scene", {**body, "objects": False})["commands"]
    transforms = {c["path"]: c["matrix"] for c in full if c["type"] == "set_transform" and c["path"].startswith("/meshcat/cmrobot")}
    assert {c["path"]: c["matrix"] for c in update} == transforms
    robot = reference("D")
    visuals = pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.GeometryType.VISUAL)
    objects = {c["path"] for c in full if c["type"] == "set_object"}
    assert {f"/meshcat/cmrobot/visuals/{g.name}" for g in visuals.geometryObjects} <= objects
    # the placement of a body is Pinocchio's at the closed pose (meshcat matrices are column-major)
    pose = robot.solve(body["theta_rad"], host=True)
    data = robot.model.createData()
    geometry = visuals.createData()
    pin.updateGeometryPlacements(robot.model, data, visuals, geometry, pose.q)
    name = visuals.geometryObjects[0].name
    placed = np.array(transforms[f"/meshcat/cmrobot/visuals/{name}"]).reshape(4, 4).T
    np.testing.assert_allclose(placed[:3, 3], geometry.oMg[0].translation, atol=1e-12)


def test_mode_scene_animates_the_modes_frequency(client, reference):
    body = {"config": "D", "theta_rad": np.radians(HOST_DEG).tolist(), "host": True, "mode": 2, "frames": 8}
    doc = post(client, "/v1/scene/mode", body)
    robot = reference("D")
    modes = natural_frequencies(robot, robot.solve(body["theta_rad"], host=True), n_modes=2)
    assert doc["frequency_hz"] == modes.frequencies_hz[1]
    animation = [c for c in doc["commands"] if c["type"] == "set_animation"]
    assert len(animation) == 1
    tracks = animation[0]["animations"]
    assert len(tracks) == modes.n_elements + 1  # one tube per element and the end node
    assert all(len(t["clip"]["tracks"][0]["keys"]) == 9 for t in tracks)  # frames + 1 keys (a closed period)


def test_xacro_is_not_compiled_for_a_request_with_parameters(client, reference, monkeypatch):
    """Client parameters are applied to a model compiled once from the shipped defaults:
    no Xacro compilation happens for them (needs cmrobot.load's compile-once models)."""
    import cmrobot.rigid.xacro_compile

    body = {"config": "D", "theta_rad": np.radians(HOST_DEG).tolist(), "host": True}
    post(client, "/v1/pose", body)  # warm-up: D from the shipped defaults
    params = {"motor4_mass_kg": 4.375, "big_arm_length_m": 0.6125}
    robot = reference("D", **params)
    expected = composite_inertia(robot, robot.solve(body["theta_rad"], host=True))
    calls = []

    def refuse(*args, **kwargs):
        calls.append(args)
        raise AssertionError("Xacro compiled for a client's parameters")

    monkeypatch.setattr(cmrobot.rigid.xacro_compile, "_run", refuse)  # the one place Xacro runs
    response = client.post("/v1/inertia", json={**body, "params": params})
    assert calls == []
    assert response.status_code == 200, response.text
    assert response.json()["Jx_kgm2"] == expected.Jx_kgm2


def test_warm_up_loads_every_configuration_in_the_background():
    import time

    from fastapi.testclient import TestClient

    from cmrobot.service import ServiceSettings, create_app

    app = create_app(ServiceSettings(warm_up=True))
    with TestClient(app) as warm:
        assert warm.get("/v1/parameters").status_code == 200  # answers while warming up
        deadline = time.monotonic() + 120
        while len(app.state.runtime.robots.keys()) < 4 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert sorted(key[0] for key in app.state.runtime.robots.keys()) == list(CONFIGS)
