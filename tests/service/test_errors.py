"""Bad input gets a JSON error naming the field, the value and what is allowed; project
errors keep their messages; limits answer 413 / 503; never a 500, never a traceback."""

from __future__ import annotations

import json

import numpy as np
import pytest

HOST = np.radians([0.0, 10.0, 40.0, 0.0]).tolist()
BODY = {"config": "D", "theta_rad": HOST, "host": True}


def error(response, status: int) -> dict:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/json")
    assert "Traceback" not in response.text and 'File "' not in response.text
    doc = response.json()["error"]
    assert doc["status"] == status and doc["message"]
    return doc


def fields(doc: dict) -> dict:
    return {e["field"]: e for e in doc.get("errors", [])}


@pytest.mark.parametrize(("change", "field", "value", "allowed"), [
    ({"theta_rad": [0.0, 0.1, 0.7]}, "theta_rad", [0.0, 0.1, 0.7], "at least 4 items"),
    ({"theta_rad": [0.0, 0.1, float("nan"), 0.0]}, "theta_rad.2", "nan", "finite number"),
    ({"theta_rad": [0.0, 0.1, float("inf"), 0.0]}, "theta_rad.2", "inf", "finite number"),
    ({"theta_rad": "0,10,40,0"}, "theta_rad", "0,10,40,0", "valid list"),
    ({"config": "E"}, "config", "E", "'A', 'B', 'C' or 'D'"),
    ({"host": "yes"}, "host", "yes", "valid boolean"),
    ({"colour": "red"}, "colour", "red", "Extra inputs are not permitted"),
])
def test_invalid_fields_are_named_with_their_value_and_what_is_allowed(client, change, field, value, allowed):
    # json.dumps writes NaN and Infinity as JavaScript does; the server must refuse them
    body = json.dumps({**BODY, **change}).encode()
    doc = error(client.post("/v1/inertia", content=body, headers={"content-type": "application/json"}), 422)
    entry = fields(doc)[field]
    assert entry["value"] == value and allowed in entry["allowed"]
    assert field in doc["message"]


def test_a_missing_field_is_named(client):
    doc = error(client.post("/v1/pose", json={"config": "D"}), 422)
    assert fields(doc)["theta_rad"]["allowed"] == "this field is required"


def test_unknown_parameter_is_named_and_the_valid_ones_listed(client):
    doc = error(client.post("/v1/pose", json={**BODY, "params": {"arm_lenght_m": 0.5}}), 422)
    message = fields(doc)["params"]["allowed"]
    assert "arm_lenght_m" in message and "big_arm_length_m" in message and "motor4_mass_kg" in message


BASE_PARAMS = BODY


def test_parameter_out_of_its_range_is_refused_before_loading(client):
    doc = error(client.post("/v1/pose", json={**BODY, "params": {"motor2_mass_kg": -3.0}}), 422)
    from cmrobot.rigid.params import PARAMETERS

    top = {name: PARAMETERS[name].bounds[1] for name in ("motor2_mass_kg", "end_member_length_m")}  # the registry's range
    assert f"motor2_mass_kg = -3.0 must be in (0, {top['motor2_mass_kg']:g}]" in fields(doc)["params"]["allowed"]
    doc = error(client.post("/v1/pose", json={**BASE_PARAMS, "params": {"end_member_length_m": 5e102}}), 422)
    assert f"end_member_length_m = 5e+102 must be in (0, {top['end_member_length_m']:g}]" in fields(doc)["params"]["allowed"]


def test_pose_outside_the_workspace_names_the_limits(client):
    doc = error(client.post("/v1/inertia", json={"config": "B", "theta_rad": np.radians([0, 10, 20, 0]).tolist()}), 422)
    assert doc["type"] == "WorkspaceError"
    # B's forearm motor is absolute: thetaA3 = 20 - 10 = 10 deg is below 18.03
    assert "host theta3 = 10.0000 deg not in [18.03, 70.00] deg" in doc["message"]


def test_parameters_that_cannot_close_get_the_closure_error(client):
    doc = error(client.post("/v1/pose", json={**BODY, "params": {"lev_rod1_length_m": 5.0}}), 422)
    assert doc["type"] == "ClosureError" and "did not converge" in doc["message"]


def test_inconsistent_parameters_get_the_parameter_error(client):
    doc = error(client.post("/v1/pose", json={**BODY, "params": {"big_arm_wall_m": 0.2}}), 422)
    assert doc["type"] == "ParameterError" and "too thick" in doc["message"]


def test_malformed_json_and_non_objects(client):
    headers = {"content-type": "application/json"}
    doc = error(client.post("/v1/pose", content=b'{"config": "D", ', headers=headers), 422)
    assert fields(doc)["body"]["allowed"].startswith("a JSON object")
    error(client.post("/v1/pose", content=b"[1, 2, 3]", headers=headers), 422)
    # a long body over several lines: the line and column of the error and at most 80
    # characters around it, cut with "..." at both ends
    long_body = '{\n  "config": "D",\n  "pad": "' + "x" * 300 + '",\n  "theta_rad": [0, 0.1 0.5, 0],\n  "more": "' + "y" * 300 + '"\n}'
    doc = error(client.post("/v1/pose", content=long_body.encode(), headers=headers), 422)
    entry = fields(doc)["body"]
    assert (entry["line"], entry["column"]) == (4, 24)  # at 0.5, where a comma was expected
    excerpt = entry["value"]
    assert len(excerpt) <= 80 and excerpt.startswith("...") and excerpt.endswith("...")
    assert '"theta_rad": [0, 0.1 0.5, 0],' in excerpt and excerpt in doc["message"]
    doc = error(client.post("/v1/pose", content=b"\xff\xfe\x00", headers=headers), 400)
    assert "UTF-8" in doc["message"]


def test_oversized_bodies_get_413_with_or_without_content_length(client):
    big = b'{"config": "D", "pad": "' + b"x" * (2100 * 1024) + b'"}'
    doc = error(client.post("/v1/pose", content=big, headers={"content-type": "application/json"}), 413)
    assert "2097152 bytes" in doc["message"]

    def chunks():  # no Content-Length: counted while it streams in
        for k in range(0, len(big), 16 * 1024):
            yield big[k : k + 16 * 1024]

    error(client.post("/v1/pose", content=chunks(), headers={"content-type": "application/json"}), 413)
    assert client.post("/v1/pose", json=BODY).status_code == 200  # and the server goes on


def test_bounded_work_is_refused_up_front(client):
    doc = error(client.post("/v1/vibration", json={**BODY, "dt_s": 1e-6, "t_end_s": 20.0}), 422)
    assert "20000000 time steps exceeds 200000" in doc["message"]
    error(client.post("/v1/modes", json={**BODY, "n_modes": 5000}), 422)
    doc = error(client.post("/v1/maps", json={"config": "D", "points_per_axis": 100000}), 422)
    assert "points_per_axis" in doc["message"]


def test_unknown_paths_and_methods_are_json(client):
    assert error(client.get("/v2/pose"), 404)["type"] == "http"
    error(client.get("/v1/pose"), 405)
    error(client.get("/static/../../etc/passwd"), 404)
    assert "page.js" in error(client.get("/static/passwd"), 404)["message"]


def test_time_limit_answers_503_and_the_server_keeps_serving():
    from fastapi.testclient import TestClient

    from cmrobot.service import ServiceSettings, create_app

    with TestClient(create_app(ServiceSettings(time_limit_s=1e-3)), raise_server_exceptions=False) as limited:
        doc = error(limited.post("/v1/vibration", json=BODY), 503)
        assert doc["type"] == "TimeLimitExceeded" and "0.001 s" in doc["message"]
        assert limited.get("/").status_code == 200


def test_an_unexpected_failure_is_a_generic_500_without_traceback(client, monkeypatch):
    from cmrobot import documents

    def broken(*args, **kwargs):
        raise RuntimeError("secret internals")

    monkeypatch.setattr(documents, "pose_document", broken)
    doc = error(client.post("/v1/pose", json=BODY), 500)
    assert "secret" not in doc["message"] and "server log" in doc["message"]
