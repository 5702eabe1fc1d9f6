"""POST /v1/modes/batch over real HTTP (a running ``cmrobot serve``): every pose's answer is
the single-pose /v1/modes's to the last bit (the same calls: the cold-start solve and
``natural_frequencies``), bad poses are named by index with the single pose's message, too
many poses get 413 with the error document, and the answer's schema is in the OpenAPI document."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from cmrobot.errors import SweepCancelled
from cmrobot.service.api import _modes_batch
from cmrobot.service.models import MAX_MODES_BATCH_POSES, ModesBatchRequest
from cmrobot.service.robots import RobotCache

TIMEOUT_S = 120


def post(served, path: str, body: dict) -> tuple[int, dict]:
    request = urllib.request.Request(served.url + path, data=json.dumps(body).encode(), method="POST",
                                     headers={"content-type": "application/json"})
    for _ in range(3):  # asked again after a 503: on a loaded machine a worker's first beam model can outlast the limit
        try:
            with urllib.request.urlopen(request, timeout=TIMEOUT_S) as response:
                return response.status, json.loads(response.read())
        except urllib.error.HTTPError as exc:
            status, doc = exc.code, json.loads(exc.read())
            if status != 503:
                break
    return status, doc


def host_poses(robot, n: int, seed: int) -> np.ndarray:
    """``n`` random host poses inside the workspace box [rad]."""
    ws = robot.workspace
    rng = np.random.default_rng(seed)
    return ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * rng.random((n, 4))


def single(served, body: dict, theta) -> dict:
    """The /v1/modes answer of one pose of a batch request ``body``."""
    status, doc = post(served, "/v1/modes", {**{k: v for k, v in body.items() if k != "theta_rad"}, "theta_rad": list(theta)})
    assert status == 200, doc
    return doc


def test_every_pose_is_the_single_pose_answer_bit_for_bit(served, reference):
    robot = reference("D")
    body = {"config": "D", "theta_rad": host_poses(robot, 7, seed=5).tolist(), "host": True, "n_modes": 6,
            "payload": {"mass_kg": 8.0, "box_m": [0.3, 0.2, 0.2]}}
    status, doc = post(served, "/v1/modes/batch", body)
    assert status == 200 and doc["n_poses"] == 7 and doc["n_modes"] == 6 and doc["errors"] == []
    for k, theta in enumerate(body["theta_rad"]):
        one = single(served, body, theta)
        # the same calls on the same robot: equal to the last bit, no tolerance
        assert doc["frequencies_hz"][k] == one["frequencies_hz"]
        assert doc["first_in_plane_hz"][k] == one["first_in_plane_hz"]
        assert doc["first_lateral_hz"][k] == one["first_lateral_hz"]
        assert (doc["n_elements"], doc["joints"], doc["payload"]) == (one["n_elements"], one["joints"], one["payload"])
    assert doc["payload"]["mass_kg"] == 8.0
    freqs = np.array(doc["frequencies_hz"])
    assert np.all(np.diff(freqs, axis=1) >= 0) and np.all(freqs > 0)  # ascending, positive: a structure, not a mechanism


def test_motor_angles_and_locked_joints(served, reference):
    robot = reference("C")
    motor = robot.workspace.from_host(host_poses(robot, 3, seed=11))
    body = {"config": "C", "theta_rad": motor.tolist(), "n_modes": 4, "locked": True}
    status, doc = post(served, "/v1/modes/batch", body)
    assert status == 200 and doc["errors"] == [] and doc["joints"] == "locked"
    for k, theta in enumerate(body["theta_rad"]):
        assert doc["frequencies_hz"][k] == single(served, body, theta)["frequencies_hz"]
    status, free = post(served, "/v1/modes/batch", {**body, "locked": False})
    assert status == 200
    # joints held by a finite spring are softer than rigid ones: no mode higher (Rayleigh's monotonicity;
    # 1e-12 relative: the eigen-solver's round-off), the lowest one lower
    free_hz, locked_hz = np.array(free["frequencies_hz"]), np.array(doc["frequencies_hz"])
    assert np.all(free_hz <= locked_hz * (1 + 1e-12)) and np.all(free_hz[:, 0] < locked_hz[:, 0])


def test_bad_poses_are_named_with_the_single_pose_message_and_the_rest_answered(served, reference):
    robot = reference("B")
    poses = host_poses(robot, 5, seed=3)
    poses[1, 1] = robot.workspace.host_upper_rad[1] + 0.2  # theta2 beyond its bound
    body = {"config": "B", "theta_rad": poses.tolist(), "host": True, "n_modes": 3}
    status, doc = post(served, "/v1/modes/batch", body)
    assert status == 200
    assert [e["index"] for e in doc["errors"]] == [1] and "outside the workspace" in doc["errors"][0]["message"]
    status, refused = post(served, "/v1/modes", {**{k: v for k, v in body.items() if k != "theta_rad"},
                                                 "theta_rad": body["theta_rad"][1]})
    assert status == 422 and refused["error"]["message"] == doc["errors"][0]["message"]
    assert doc["frequencies_hz"][1] == [None] * 3
    assert doc["first_in_plane_hz"][1] is None and doc["first_lateral_hz"][1] is None
    for k in (0, 2, 3, 4):
        assert doc["frequencies_hz"][k] == single(served, body, body["theta_rad"][k])["frequencies_hz"]


def test_too_many_poses_get_413_and_malformed_ones_422(served):
    pose = [0.0, 0.2, 0.5, 0.0]
    status, doc = post(served, "/v1/modes/batch", {"config": "A", "theta_rad": [pose] * (MAX_MODES_BATCH_POSES + 1)})
    assert status == 413 and doc["error"]["status"] == 413 and doc["error"]["type"] == "TooManyPoses"
    assert f"{MAX_MODES_BATCH_POSES + 1} poses" in doc["error"]["message"] and str(MAX_MODES_BATCH_POSES) in doc["error"]["message"]
    for bad in ({"theta_rad": [[0.0, 0.2, 0.5]]}, {"theta_rad": []}, {"theta_rad": [pose], "n_modes": 0},
                {"theta_rad": [pose], "n_modes": 51}):
        status, doc = post(served, "/v1/modes/batch", {"config": "A", **bad})
        assert status == 422, bad
        assert doc["error"]["status"] == 422


def test_the_answer_schema_is_in_openapi(served):
    with urllib.request.urlopen(served.url + "/openapi.json", timeout=TIMEOUT_S) as response:
        spec = json.loads(response.read())
    operation = spec["paths"]["/v1/modes/batch"]["post"]
    assert operation["operationId"] == "modes_batch"
    assert operation["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/ModesBatchDocument")
    for code in ("413", "422", "503"):
        assert operation["responses"][code]["content"]["application/json"]["schema"]["$ref"].endswith("/ErrorDocument")
    fields = spec["components"]["schemas"]["ModesBatchDocument"]["properties"]
    assert {"frequencies_hz", "first_in_plane_hz", "first_lateral_hz", "errors", "n_modes", "payload"} <= set(fields)


def test_a_batch_past_the_request_time_limit_stops_at_its_next_block():
    """The route's computation is cancelled once the request's deadline has passed (its answer
    is the time limit's 503 already), instead of running to its end on the computing thread."""
    body = ModesBatchRequest(config="A", theta_rad=[[0.0, 0.2, 0.5, 0.0]] * 20, n_modes=2)
    with pytest.raises(SweepCancelled, match="after 0 of 3 blocks"):
        _modes_batch(RobotCache(1), body, time.monotonic() - 1.0)
