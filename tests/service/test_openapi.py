"""The OpenAPI document tells the truth, checked over HTTP on a real ``cmrobot serve``:
every answer has a schema (no route answers "a string"), the answers a route gives
validate against the models it declares, and each error code a route answers is among the
responses it documents, with the service's error document."""

from __future__ import annotations

import http.client
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from cmrobot.service import ServiceSettings, create_app
from cmrobot.service.responses import ErrorDocument

TIMEOUT_S = 120
POSE = {"config": "D", "theta_rad": [0.0, math.radians(10.0), math.radians(40.0), 0.0], "host": True}
#: Every route with a body it can be sent (small work each).
BODIES = {
    "/v1/limits": POSE, "/v1/pose": POSE, "/v1/inertia": POSE, "/v1/modes": {**POSE, "n_modes": 4},
    "/v1/inertia/batch": {**{k: v for k, v in POSE.items() if k != "theta_rad"}, "theta_rad": [POSE["theta_rad"]] * 3},
    "/v1/modes/batch": {**{k: v for k, v in POSE.items() if k != "theta_rad"}, "theta_rad": [POSE["theta_rad"]] * 2, "n_modes": 3},
    "/v1/vibration": {**POSE, "t_end_s": 0.2, "dt_s": 1e-3}, "/v1/frame": POSE, "/v1/scene": POSE,
    "/v1/scene/mode": {**POSE, "frames": 2}, "/v1/maps": {"config": "A", "points_per_axis": 3},
    "/v1/move": {"config": "D", "from_theta_rad": [0.0, 0.0, 0.5, 0.0], "to_theta_rad": [0.3, 0.2, 0.6, 0.1], "host": True,
                 "rate_hz": 100.0, "payload": {"mass_kg": 5.0}},
}
UNKNOWN_JOB = "0123456789abcdef"


def request(served, method: str, path: str, body: bytes | None = None, headers: dict | None = None) -> tuple[int, bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", served.port, timeout=TIMEOUT_S)
    try:
        connection.request(method, path, body=body, headers=headers or {})
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def send_json(served, method: str, path: str, body) -> tuple[int, bytes]:
    """The answer to ``body``; asked again after a 503 (on a loaded machine a worker's first
    modal analysis, which builds the beam sections, can outlast the time limit; they are kept)."""
    for _ in range(3):
        status, text = request(served, method, path, json.dumps(body).encode(), {"content-type": "application/json"})
        if status != 503:
            break
    return status, text


@pytest.fixture(scope="module")
def openapi(served) -> dict:
    status, text = request(served, "GET", "/openapi.json")
    assert status == 200
    return json.loads(text)


def operations(openapi: dict):
    for path, methods in openapi["paths"].items():
        for method, operation in methods.items():
            yield path, method, operation


def model_of(openapi: dict, path: str, method: str, status: int):
    """The response model the route declares for ``status`` (the schema's component name
    resolved to the service's pydantic model)."""
    from cmrobot.service import responses

    schema = openapi["paths"][path][method]["responses"][str(status)]["content"]["application/json"]["schema"]
    if schema.get("type") == "array":
        return list, getattr(responses, schema["items"]["$ref"].rsplit("/", 1)[1])
    return None, getattr(responses, schema["$ref"].rsplit("/", 1)[1])


def assert_documented(openapi: dict, path: str, method: str, status: int, text: bytes) -> None:
    """``status`` is among the route's documented answers, and an error answer is the error document."""
    documented = openapi["paths"][path][method.lower()]["responses"]
    assert str(status) in documented, (method, path, status, sorted(documented))
    if status >= 400:
        schema = documented[str(status)]["content"]["application/json"]["schema"]
        assert schema == {"$ref": "#/components/schemas/ErrorDocument"}, (method, path, status)
        doc = ErrorDocument.model_validate_json(text)
        assert doc.error.status == status


def test_every_answer_has_a_schema_and_none_is_a_plain_string(openapi):
    seen = 0
    for path, method, operation in operations(openapi):
        for status, answer in operation["responses"].items():
            if status == "204":
                assert "content" not in answer, (method, path)
                continue
            schema = answer["content"]["application/json"]["schema"]
            assert schema not in ({"type": "string"}, {}), (method, path, status, schema)
            assert "$ref" in schema or ("$ref" in schema.get("items", {})), (method, path, status, schema)
            seen += 1
    assert seen > 50  # 16 operations with 4-8 documented answers each
    assert "HTTPValidationError" not in json.dumps(openapi)  # FastAPI's own 422 schema is never answered


def test_answers_validate_against_the_declared_models(served, openapi):
    """A field added to a document but missing from its model (or of another type) fails here."""
    answers = {("GET", "/v1/configurations"): request(served, "GET", "/v1/configurations"),
               ("GET", "/v1/parameters"): request(served, "GET", "/v1/parameters")}
    for path, body in BODIES.items():
        answers["POST", path] = send_json(served, "POST", path, body)
    answers["POST", "/v1/vibration"] = send_json(served, "POST", "/v1/vibration", {**BODIES["/v1/vibration"], "include_response": True})
    for (method, path), (status, text) in answers.items():
        assert status in (200, 202), (path, text[:300])
        many, model = model_of(openapi, path, method.lower(), status)
        if many:
            assert [model.model_validate(item) for item in json.loads(text)]
        else:
            model.model_validate_json(text)
    job_id = json.loads(answers["POST", "/v1/maps"][1])["id"]
    for _ in range(600):
        status, text = request(served, "GET", f"/v1/jobs/{job_id}")
        if json.loads(text)["state"] not in ("queued", "running"):
            break
    job = model_of(openapi, "/v1/jobs/{job_id}", "get", 200)[1].model_validate_json(text)
    assert job.state == "done" and job.result is not None and job.result.kind == "inertia"
    status, text = request(served, "GET", "/v1/jobs")
    assert status == 200 and job_id in [j.id for j in map(model_of(openapi, "/v1/jobs", "get", 200)[1].model_validate, json.loads(text))]


def test_a_dynamics_map_result_validates_against_its_model():
    from cmrobot.service.jsonout import encode_json
    from cmrobot.service.maps import run_map
    from cmrobot.service.models import MapRequest
    from cmrobot.service.responses import DynamicsMapResult

    request_doc = MapRequest(config="B", kind="dynamics", points_per_axis=2).model_dump()
    result = run_map(request_doc, lambda fraction: None, lambda: False)
    DynamicsMapResult.model_validate_json(encode_json(result))


def test_every_error_a_route_gives_is_documented_with_the_error_document(served, openapi):
    for path, body in BODIES.items():
        status, text = request(served, "POST", path, b"\xff\xfe\x00", {"content-type": "application/json"})
        assert status == 400, (path, text)
        assert_documented(openapi, path, "POST", status, text)
        status, text = send_json(served, "POST", path, {**body, "config": "E"})
        assert status == 422, (path, text)
        assert_documented(openapi, path, "POST", status, text)
    status, text = send_json(served, "POST", "/v1/pose", {**POSE, "theta_rad": [0.0, 3.0, 3.0, 0.0]})  # the project's refusal
    assert status == 422 and json.loads(text)["error"]["type"] == "WorkspaceError"
    assert_documented(openapi, "/v1/pose", "POST", status, text)
    big = b'{"pad": "' + b"x" * (2100 * 1024) + b'"}'  # over the default 2 MiB
    for path, method, _ in operations(openapi):
        concrete = path.replace("{job_id}", UNKNOWN_JOB)
        status, text = request(served, method.upper(), concrete, big, {"content-type": "application/json"})
        assert status == 413, (method, path, text[:200])
        assert_documented(openapi, path, method, status, text)
        status, text = request(served, "PUT", concrete)  # no route has PUT
        assert status == 405, (path, text[:200])
        assert_documented(openapi, path, method, status, text)
        if "{job_id}" in path:
            status, text = request(served, method.upper(), concrete)
            assert status == 404, (method, path, text[:200])
            assert_documented(openapi, path, method, status, text)


def test_queue_full_time_limit_and_unexpected_failures_are_documented(monkeypatch):
    """429, 503 and 500 need a server with other limits or a broken part: the app in-process,
    whose OpenAPI document is the served one."""
    with TestClient(create_app(ServiceSettings(max_active_jobs=1, time_limit_s=1e-3)), raise_server_exceptions=False) as client:
        openapi = client.get("/openapi.json").json()
        response = client.post("/v1/vibration", json=BODIES["/v1/vibration"])
        assert response.status_code == 503
        assert_documented(openapi, "/v1/vibration", "POST", 503, response.content)
    with TestClient(create_app(ServiceSettings(max_active_jobs=1)), raise_server_exceptions=False) as client:
        openapi = client.get("/openapi.json").json()
        big = {"config": "D", "points_per_axis": 201}
        assert client.post("/v1/maps", json=big).status_code == 202
        response = client.post("/v1/maps", json=big)
        assert response.status_code == 429
        assert_documented(openapi, "/v1/maps", "POST", 429, response.content)
        from cmrobot import documents

        def broken(*args, **kwargs):
            raise RuntimeError("secret internals")

        monkeypatch.setattr(documents, "parameters_document", broken)
        response = client.get("/v1/parameters")
        assert response.status_code == 500
        assert_documented(openapi, "/v1/parameters", "GET", 500, response.content)


def _generator() -> str | None:
    """The ``openapi-python-client`` command of this environment (the test extra installs it)."""
    beside = Path(sys.executable).with_name("openapi-python-client")
    return str(beside) if beside.exists() else shutil.which("openapi-python-client")


@pytest.mark.skipif(_generator() is None, reason="openapi-python-client is not installed (it is in the test extra)")
def test_a_generated_client_types_every_answer_and_gets_the_models(served, openapi, tmp_path):
    """openapi-python-client generates a client from the live document without a warning;
    every operation returns its declared models (only DELETE's 204, which has no body, is
    untyped); its calls against the server give those models, with the server's numbers."""
    spec = tmp_path / "openapi.json"
    spec.write_text(json.dumps(openapi))
    out = subprocess.run([_generator(), "generate", "--path", str(spec), "--meta", "none", "--output-path",
                          str(tmp_path / "cmrobot_client")], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "warning" not in text.lower() and "error" not in text.lower(), text
    models = {path.stem for path in (tmp_path / "cmrobot_client" / "models").glob("*.py")}
    operations_seen = 0
    for module in sorted((tmp_path / "cmrobot_client" / "api" / "default").glob("*.py")):
        if module.stem == "__init__":
            continue
        returns = re.search(r"def sync_detailed\(.*?\) -> Response\[(.*?)\]:", module.read_text(), re.S).group(1)
        members = {m.strip() for m in returns.split("|")}
        untyped = {m for m in members if m == "Any" or not re.fullmatch(r"(list\[)?[A-Z]\w*\]?", m)}
        assert untyped == ({"Any"} if module.stem == "delete_job" else set()), (module.stem, returns)
        named = {re.sub(r"(?<!^)([A-Z])", r"_\1", m.removeprefix("list[").removesuffix("]")).lower() for m in members - {"Any"}}
        assert named <= models, (module.stem, named - models)
        assert "ErrorDocument" in members, module.stem
        operations_seen += 1
    assert operations_seen == len(list(operations(openapi)))

    sys.path.insert(0, str(tmp_path))
    try:
        from cmrobot_client import Client
        from cmrobot_client.api.default import inertia, job, pose
        from cmrobot_client.models import ErrorDocument as GeneratedError
        from cmrobot_client.models import InertiaDocument, InertiaRequest, PoseDocument, PoseRequest

        client = Client(base_url=served.url, timeout=httpx_timeout())
        answer = pose.sync(client=client, body=PoseRequest.from_dict(POSE))
        assert isinstance(answer, PoseDocument)
        status, text = send_json(served, "POST", "/v1/pose", POSE)
        assert answer.to_dict() == json.loads(text)  # every field, the server's numbers
        answer = inertia.sync(client=client, body=InertiaRequest.from_dict(POSE))
        assert isinstance(answer, InertiaDocument)
        assert answer.to_dict() == json.loads(send_json(served, "POST", "/v1/inertia", POSE)[1])
        missing = job.sync(UNKNOWN_JOB, client=client)
        assert isinstance(missing, GeneratedError) and missing.error.status == 404
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m == "cmrobot_client" or m.startswith("cmrobot_client.")]:
            del sys.modules[name]


def httpx_timeout():
    import httpx

    return httpx.Timeout(TIMEOUT_S)
