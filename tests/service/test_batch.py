"""POST /v1/inertia/batch over real HTTP (a running ``cmrobot serve``): every pose's answer is
the single-pose /v1/inertia's, bad poses are named by index, too many poses get 413 with the
error document, and the answer's schema is in the OpenAPI document."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import numpy as np
import pytest

from cmrobot.inertia import composite_inertia
from cmrobot.service.models import MAX_BATCH_POSES

TIMEOUT_S = 120


def post(served, path: str, body: dict) -> tuple[int, dict]:
    request = urllib.request.Request(served.url + path, data=json.dumps(body).encode(), method="POST",
                                     headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=TIMEOUT_S) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def host_poses(robot, n: int, seed: int) -> np.ndarray:
    """``n`` random host poses inside the workspace box [rad]."""
    ws = robot.workspace
    rng = np.random.default_rng(seed)
    return ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * rng.random((n, 4))


@pytest.mark.parametrize("config, include_fixed", [("A", True), ("D", False)])
def test_every_pose_is_the_single_pose_answer(served, reference, config, include_fixed):
    robot = reference(config)
    poses = host_poses(robot, 200, seed=7)
    status, doc = post(served, "/v1/inertia/batch", {"config": config, "theta_rad": poses.tolist(), "host": True,
                                                     "include_fixed": include_fixed, "about_point_m": [0.1, 0.0, 0.2],
                                                     "include_tensor": True})
    assert status == 200 and doc["n_poses"] == 200 and doc["errors"] == []
    for k in range(0, 200, 19):
        single = composite_inertia(robot, theta_rad=poses[k], host=True, include_fixed=include_fixed, about_point_m=(0.1, 0.0, 0.2))
        # the batch closes its poses as one sweep (tangent predictor), the single pose by Newton from
        # the cold start: both within the closure tolerance (1e-10 m on links of ~0.1-1 m), so the
        # inertia agrees to ~1e-10 relative, not bit for bit; the sums run in another order (1e-15)
        scale = np.abs(single.inertia_tensor_kgm2).max()
        np.testing.assert_allclose(doc["inertia_tensor_kgm2"][k], single.inertia_tensor_kgm2, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose([doc["Jx_kgm2"][k], doc["Jy_kgm2"][k], doc["Jz_kgm2"][k]],
                                   np.diag(single.inertia_tensor_kgm2), rtol=1e-9)
        np.testing.assert_allclose(doc["com_m"][k], single.com_m, rtol=0, atol=1e-10)
        assert doc["mass_kg"] == pytest.approx(single.mass_kg, rel=1e-14)


def test_bad_poses_are_named_and_the_rest_answered(served, reference):
    robot = reference("C")
    poses = host_poses(robot, 6, seed=3)
    poses[2, 1] = robot.workspace.host_upper_rad[1] + 0.2  # theta2 beyond its bound
    status, doc = post(served, "/v1/inertia/batch", {"config": "C", "theta_rad": poses.tolist(), "host": True})
    assert status == 200
    assert [e["index"] for e in doc["errors"]] == [2] and "outside the workspace" in doc["errors"][0]["message"]
    assert doc["Jx_kgm2"][2] is None and doc["com_m"][2] == [None, None, None]
    assert all(isinstance(doc["Jx_kgm2"][k], float) for k in (0, 1, 3, 4, 5))
    assert doc["inertia_tensor_kgm2"] is None  # not asked


def test_too_many_poses_get_413_and_malformed_ones_422(served):
    status, doc = post(served, "/v1/inertia/batch", {"config": "A", "theta_rad": [[0.0, 0.2, 0.5, 0.0]] * (MAX_BATCH_POSES + 1)})
    assert status == 413 and doc["error"]["status"] == 413 and doc["error"]["type"] == "TooManyPoses"
    assert str(MAX_BATCH_POSES) in doc["error"]["message"]
    status, doc = post(served, "/v1/inertia/batch", {"config": "A", "theta_rad": [[0.0, 0.2, 0.5]]})
    assert status == 422 and "theta_rad" in json.dumps(doc["error"])
    status, doc = post(served, "/v1/inertia/batch", {"config": "A", "theta_rad": []})
    assert status == 422


def test_the_answer_schema_is_in_openapi(served):
    with urllib.request.urlopen(served.url + "/openapi.json", timeout=TIMEOUT_S) as response:
        spec = json.loads(response.read())
    operation = spec["paths"]["/v1/inertia/batch"]["post"]
    assert operation["operationId"] == "inertia_batch"
    assert operation["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/InertiaBatchDocument")
    assert operation["responses"]["413"]["content"]["application/json"]["schema"]["$ref"].endswith("/ErrorDocument")
    fields = spec["components"]["schemas"]["InertiaBatchDocument"]["properties"]
    assert {"Jx_kgm2", "Jy_kgm2", "Jz_kgm2", "com_m", "errors", "mass_kg"} <= set(fields)
