"""/v1/move and the payload of the pose routes, over HTTP on a real ``cmrobot serve``: the
answers equal the in-process API and ``cmrobot move --json`` to the last bit (robots cached
per payload), and bad input gets 422 naming the field and the limit."""

from __future__ import annotations

import http.client
import json
import math

import numpy as np
import pytest

import cmrobot
from cmrobot.cli.main import main as cli_main
from cmrobot.dynamics import natural_frequencies
from cmrobot.inertia import composite_inertia
from cmrobot.motion import closed_loop_torques, drive_limits, flexible_response, point_to_point

TIMEOUT_S = 120
FROM_DEG, TO_DEG = (0.0, 0.0, 30.0, -20.0), (60.0, 30.0, 60.0, 30.0)
MOVE = {"config": "D", "from_theta_rad": np.radians(FROM_DEG).tolist(), "to_theta_rad": np.radians(TO_DEG).tolist(),
        "host": True, "rate_hz": 500.0, "payload": {"mass_kg": 12.0, "box_m": [0.4, 0.3, 0.25]}}
BOX = cmrobot.Payload(12.0, box_m=(0.4, 0.3, 0.25))
POSE = {"config": "D", "theta_rad": np.radians([0.0, 10.0, 40.0, 0.0]).tolist(), "host": True}


def post(served, path: str, body, *, raw: str | None = None) -> tuple[int, dict]:
    """POST ``body`` (or the text ``raw``) and the decoded answer; asked again after a 503 (a
    worker's first modal analysis on a loaded machine can outlast the time limit)."""
    text = raw if raw is not None else json.dumps(body)
    for _ in range(3):
        connection = http.client.HTTPConnection("127.0.0.1", served.port, timeout=TIMEOUT_S)
        try:
            connection.request("POST", path, body=text.encode(), headers={"content-type": "application/json"})
            response = connection.getresponse()
            status, answer = response.status, json.loads(response.read())
        finally:
            connection.close()
        if status != 503:
            break
    return status, answer


@pytest.fixture(scope="module")
def in_process():
    """The same move in-process: robot, trajectory, torques, flexible response."""
    robot = cmrobot.load("D", payload=BOX)
    trajectory = point_to_point(robot, MOVE["from_theta_rad"], MOVE["to_theta_rad"], host=True, rate_hz=500.0,
                                limits=drive_limits(robot.params))
    return robot, trajectory, closed_loop_torques(robot, trajectory), flexible_response(robot, trajectory)


def test_move_equals_the_in_process_api_and_the_cli_to_the_last_bit(served, in_process, capsys):
    robot, trajectory, torques, flexible = in_process
    status, doc = post(served, "/v1/move", MOVE)
    assert status == 200, doc
    assert doc["t_s"] == trajectory.t_s.tolist()
    assert doc["theta_rad"] == trajectory.theta_rad.tolist()
    assert doc["theta_ddot_rad_s2"] == trajectory.theta_ddot_rad_s2.tolist()
    assert doc["torque_nm"] == torques.torque_nm.tolist()
    assert doc["a13_deflection_m"] == flexible.deflection_m.tolist()
    assert doc["residual"]["peak_m"] == flexible.peak_residual_m and doc["residual"]["settle_s"] == flexible.settle_s
    assert doc["payload_kg"] == 12.0 and doc["payload"]["box_m"] == [0.4, 0.3, 0.25]
    # the end poses in rad: D's motor angles of the host poses (theta3 = thetaA3 + theta2, theta4 = thetaA4 / 2)
    np.testing.assert_allclose(doc["to_theta_rad"], np.radians([60, 30, 90, 15]), atol=1e-15)  # round-off of the host map
    assert doc["to_host_theta_rad"] == robot.workspace.to_host(trajectory.theta_rad[-1]).tolist()
    # cmrobot move --json: the same document with the end poses in degrees
    argv = ["move", "--config", "D", "--host", "--from-theta", ",".join(f"{v:g}" for v in FROM_DEG), "--to-theta",
            ",".join(f"{v:g}" for v in TO_DEG), "--rate-hz", "500", "--payload-kg", "12", "--payload-box-m", "0.4,0.3,0.25",
            "--json"]
    assert cli_main(argv) == 0
    cli = json.loads(capsys.readouterr().out)
    renamed = {k.replace("_deg", "_rad"): v for k, v in cli.items()}
    assert set(renamed) == set(doc)
    for key in ("from_theta", "to_theta", "from_host_theta", "to_host_theta"):
        np.testing.assert_allclose(np.radians(cli[f"{key}_deg"]), doc[f"{key}_rad"], rtol=1e-15, atol=1e-16)  # deg<->rad round-off
        del renamed[f"{key}_rad"], doc[f"{key}_rad"]
    assert renamed == doc  # every other field, every sample, to the last bit


def test_a_rigid_move_and_an_allowed_overload(served):
    status, doc = post(served, "/v1/move", {**MOVE, "payload": {"mass_kg": 35.0}, "allow_overload": True, "rigid_only": True})
    assert status == 200, doc
    assert doc["payload_kg"] == 35.0 and "residual" not in doc and "a13_deflection_m" not in doc
    heavy = cmrobot.load("D", payload=cmrobot.Payload(35.0), allow_overload=True)
    trajectory = point_to_point(heavy, MOVE["from_theta_rad"], MOVE["to_theta_rad"], host=True, rate_hz=500.0)
    assert doc["torque_nm"] == closed_loop_torques(heavy, trajectory).torque_nm.tolist()


def test_bad_moves_get_422_naming_the_field(served):
    nan = json.dumps({**MOVE, "to_theta_rad": [0.0, "@", 0.5, 0.0]}).replace('"@"', "NaN")  # JSON text with a NaN
    status, doc = post(served, "/v1/move", None, raw=nan)
    assert status == 422 and doc["error"]["errors"][0]["field"] == "to_theta_rad.1", doc
    status, doc = post(served, "/v1/move", {**MOVE, "to_theta_rad": [0.0, 0.9, 0.5, 0.0]})  # host theta2 = 51.6 deg > 37.4
    assert status == 422 and doc["error"]["type"] == "WorkspaceError", doc
    assert doc["error"]["message"].startswith("to_theta_rad = [0.0, 0.9, 0.5, 0.0] rad") and "host theta2" in doc["error"]["message"]
    status, doc = post(served, "/v1/move", {**MOVE, "payload": {"mass_kg": 35.0}})
    assert status == 422 and doc["error"]["errors"][0]["field"] == "payload", doc
    assert "payload.mass_kg = 35 kg exceeds the rated payload rated_payload_kg = 20 kg" in doc["error"]["message"]
    assert "allow_overload" in doc["error"]["message"]
    status, doc = post(served, "/v1/move", {**MOVE, "payload": {"mass_kg": 5.0, "box_m": [0.4, 0.3, 0.25],
                                                                 "inertia_kgm2": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}})
    assert status == 422 and doc["error"]["errors"][0]["field"] == "payload" and "not both" in doc["error"]["message"], doc
    status, doc = post(served, "/v1/move", {**MOVE, "rate_hz": 10_000.0})  # 30.8 s of record at 10 kHz
    assert status == 422 and doc["error"]["type"] == "InputError" and "MAX_RECORD_SAMPLES = 100000" in doc["error"]["message"], doc
    status, doc = post(served, "/v1/move", {**MOVE, "rate_hz": 20_000.0, "rigid_only": True})
    assert status == 422 and doc["error"]["errors"][0]["field"] == "rate_hz", doc
    status, doc = post(served, "/v1/move", {**MOVE, "payload": {"mass_kg": 12.0, "box_m": [0.4, 0.3, -0.1]}})
    assert status == 422 and doc["error"]["errors"][0]["field"] == "payload", doc


def test_inertia_and_modes_with_a_payload_equal_the_in_process_api_bit_for_bit(served):
    body = {**POSE, "payload": {"mass_kg": 9.5, "box_m": [0.4, 0.3, 0.2], "offset_m": [0.02, 0.0, -0.2]}}
    payload = cmrobot.Payload(9.5, box_m=(0.4, 0.3, 0.2), offset_m=(0.02, 0.0, -0.2))
    robot = cmrobot.load("D", payload=payload)
    pose = robot.solve(POSE["theta_rad"], host=True)
    ref = composite_inertia(robot, pose)
    status, loaded = post(served, "/v1/inertia", body)
    assert status == 200, loaded
    assert loaded["inertia_tensor_kgm2"] == ref.inertia_tensor_kgm2.tolist() and loaded["mass_kg"] == ref.mass_kg
    assert (loaded["Jx_kgm2"], loaded["Jz_kgm2"], loaded["com_m"]) == (ref.Jx_kgm2, ref.Jz_kgm2, ref.com_m.tolist())
    assert loaded["payload"] == payload.to_dict(robot.params)
    # the cache is keyed by the payload: the empty robot's answer is the empty robot's, after the loaded one
    status, empty = post(served, "/v1/inertia", POSE)
    empty_robot = cmrobot.load("D")
    assert empty["Jz_kgm2"] == composite_inertia(empty_robot, empty_robot.solve(POSE["theta_rad"], host=True)).Jz_kgm2
    assert empty["payload"] is None
    np.testing.assert_allclose(loaded["mass_kg"] - empty["mass_kg"], 9.5, rtol=1e-12)  # the box's mass, to round-off
    status, modes = post(served, "/v1/modes", {**body, "n_modes": 4})
    assert status == 200, modes
    assert modes["frequencies_hz"] == natural_frequencies(robot, pose, n_modes=4).frequencies_hz.tolist()
    status, empty_modes = post(served, "/v1/modes", {**POSE, "n_modes": 4})
    assert empty_modes["first_in_plane_hz"] > modes["first_in_plane_hz"]  # the box lowers the frequency


def test_frame_and_vibration_carry_the_payload(served):
    body = {**POSE, "payload": {"mass_kg": 9.5}}
    status, frame = post(served, "/v1/frame", body)
    assert status == 200, frame
    assert [m["mass_kg"] for m in frame["masses"] if m["name"] == "payload"] == [9.5]
    status, vibration = post(served, "/v1/vibration", {**body, "t_end_s": 0.2, "dt_s": 1e-3, "extend_record": False})
    assert status == 200 and vibration["payload"]["mass_kg"] == 9.5, vibration
    status, doc = post(served, "/v1/inertia", {**POSE, "payload": {"mass_kg": 21.0}})
    assert status == 422 and doc["error"]["errors"][0]["field"] == "payload", doc
    assert math.isfinite(post(served, "/v1/inertia", {**POSE, "payload": {"mass_kg": 21.0}, "allow_overload": True})[1]["Jz_kgm2"])
