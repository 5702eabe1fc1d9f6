"""Property: every endpoint answers generated bad bodies with a 4xx JSON error document --
never a 500, never a traceback -- and a body the request model refuses gets a 422 naming
the broken field. Examples are derandomised (the same in every run)."""

from __future__ import annotations

import json
import math
import urllib.parse

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from cmrobot.rigid.params import PARAMETERS
from cmrobot.service import models

HOST = np.radians([0.0, 10.0, 40.0, 0.0]).tolist()
BASE = {"config": "D", "theta_rad": HOST, "host": True}
#: Endpoint -> (request model, a valid body that is cheap to answer).
ENDPOINTS = {
    "/v1/limits": (models.LimitsRequest, BASE),
    "/v1/pose": (models.PoseRequest, {**BASE, "params": {}}),
    "/v1/inertia": (models.InertiaRequest, {**BASE, "about_point_m": [0.0, 0.0, 0.0], "include_fixed": True}),
    "/v1/modes": (models.ModesRequest, {**BASE, "n_modes": 3, "locked": False}),
    "/v1/vibration": (models.VibrationRequest, {**BASE, "kind": "rectangular", "force_n": -50.0, "duration_s": 0.01,
                                                 "direction": "z", "dt_s": 1e-3, "t_end_s": 0.1, "method": "modal-exact"}),
    "/v1/frame": (models.FrameRequest, {**BASE, "locked": True}),
    "/v1/scene": (models.SceneRequest, {**BASE, "objects": False}),
    "/v1/scene/mode": (models.ModeSceneRequest, {**BASE, "mode": 1, "frames": 2, "scale_m": 0.1}),
    "/v1/maps": (models.MapRequest, {"config": "D", "kind": "inertia", "points_per_axis": 3, "grid_kind": "host"}),
    "/v1/move": (models.MoveRequest, {"config": "D", "from_theta_rad": HOST, "to_theta_rad": [0.2, 0.3, 0.8, 0.1], "host": True,
                                      "rate_hz": 50.0, "rigid_only": True, "payload": {"mass_kg": 5.0, "box_m": [0.3, 0.3, 0.2]}}),
}
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

json_leaf = (st.none() | st.booleans() | st.integers(min_value=-(2**70), max_value=2**70)
             | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12))
json_value = st.recursive(json_leaf, lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
                          max_leaves=12)


def assert_client_error(response) -> dict:
    """A 4xx JSON error document without any traceback."""
    assert 400 <= response.status_code < 500, (response.status_code, response.text[:500])
    assert "Traceback" not in response.text and 'File "' not in response.text
    assert response.headers["content-type"].startswith("application/json")
    doc = response.json()["error"]
    assert doc["status"] == response.status_code and isinstance(doc["message"], str) and doc["message"]
    return doc


def send(client, path: str, payload) -> object:
    """POST ``payload`` (a Python value written as JSON -- NaN and Infinity included, as
    JavaScript would -- or raw bytes)."""
    data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
    return client.post(path, content=data, headers={"content-type": "application/json"})


def refused(model, body) -> bool:
    try:
        model.model_validate(body)
    except ValidationError:
        return True
    return False


@pytest.mark.parametrize("path", ENDPOINTS)
@SETTINGS
@given(data=st.data())
def test_a_broken_field_gets_422_naming_it(client, path, data):
    model, base = ENDPOINTS[path]
    name = data.draw(st.sampled_from(sorted({*base, *model.model_fields, "unknown_option"})), label="field")
    body = dict(base)
    if name in body and data.draw(st.booleans(), label="delete"):
        del body[name]
    else:
        body[name] = data.draw(json_value, label="value")
    assume(refused(model, body))
    doc = assert_client_error(send(client, path, body))
    assert doc["status"] == 422
    named = {e["field"].split(".")[0] for e in doc["errors"]}
    assert name in named or name in doc["message"], (name, doc)


@pytest.mark.parametrize("path", ENDPOINTS)
@SETTINGS
@given(payload=st.one_of(json_value.filter(lambda v: not isinstance(v, dict)), st.dictionaries(st.text(max_size=8), json_value, max_size=4),
                         st.binary(max_size=64)))
def test_garbage_bodies_get_a_4xx_json_error(client, path, payload):
    model, _ = ENDPOINTS[path]
    if isinstance(payload, dict):
        assume(refused(model, payload))
    assert_client_error(send(client, path, payload))


@pytest.mark.parametrize("path", ["/v1/pose", "/v1/inertia", "/v1/limits"])
@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(config=st.sampled_from("ABCD"), theta=st.lists(st.floats(min_value=-1e300, max_value=1e300), min_size=4, max_size=4),
       host=st.booleans())
def test_well_typed_angles_anywhere_are_answered_or_refused_with_the_limits(client, path, config, theta, host):
    response = send(client, path, {"config": config, "theta_rad": theta, "host": host})
    if response.status_code != 200:
        doc = assert_client_error(response)
        assert doc["type"] == "WorkspaceError" and "outside the workspace" in doc["message"]


@settings(max_examples=12, deadline=None, derandomize=True, database=None)
@given(params=st.dictionaries(st.sampled_from(sorted(PARAMETERS)),
                              st.floats(min_value=1e-300, max_value=1e300) | st.sampled_from([1e-9, 1e-3, 10.0, 99.0]),
                              min_size=1, max_size=3))
def test_extreme_but_well_typed_parameters_never_break_the_server(client, params):
    """Parameters of the right kind but absurd size are refused (past the service's bounds)
    or load (Xacro today) and either work, with finite results, or fail with the project's
    error: never a 500. (Few examples: each one that loads compiles a model.)"""
    response = send(client, "/v1/inertia", {**BASE, "params": params})
    if response.status_code != 200:
        doc = assert_client_error(response)
        assert doc["type"] in ("ParameterError", "ModelError", "ClosureError", "WorkspaceError", "InputError", "validation")
    else:
        doc = response.json()
        assert all(math.isfinite(v) for v in (doc["Jx_kgm2"], doc["Jz_kgm2"]))


@SETTINGS
# not "", ".", ".." or "/" (quoted or not: the path is decoded): those name /v1/jobs itself
@given(job_id=st.text(st.characters(blacklist_characters="/"), min_size=1, max_size=40).filter(lambda t: t.strip(".")))
def test_unknown_job_ids_are_404(client, job_id):
    quoted = urllib.parse.quote(job_id, safe="")
    for response in (client.get(f"/v1/jobs/{quoted}"), client.delete(f"/v1/jobs/{quoted}")):
        assert_client_error(response)
