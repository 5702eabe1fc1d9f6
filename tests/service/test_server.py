"""A real ``cmrobot serve --workers 2`` queried over HTTP: loopback only, answers equal to
the in-process API, jobs shared by the worker processes, clients that go away mid-request
or mid-job leave a server that keeps serving, every asset served from the installed
packages (the page works offline)."""

from __future__ import annotations

import http.client
import json
import re
import socket
import time
import urllib.error
import urllib.request
from importlib import resources, util
from pathlib import Path

import numpy as np

import cmrobot
from cmrobot.inertia import composite_inertia

TIMEOUT_S = 60


def get(served, path: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(served.url + path, timeout=TIMEOUT_S) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def post(served, path: str, body: dict) -> tuple[int, dict]:
    request = urllib.request.Request(served.url + path, data=json.dumps(body).encode(), method="POST",
                                     headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=TIMEOUT_S) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_listens_on_loopback_only(served, listening_sockets):
    assert listening_sockets(served.proc.pid) == {("127.0.0.1", served.port)}


def test_answers_over_http_equal_the_in_process_api(served, reference):
    rng = np.random.default_rng(41)
    for config in ("A", "D", "B", "C", "D", "A"):
        robot = reference(config)
        host = rng.uniform(robot.workspace.host_lower_rad, robot.workspace.host_upper_rad)
        status, doc = post(served, "/v1/inertia", {"config": config, "theta_rad": host.tolist(), "host": True})
        assert status == 200, doc
        ref = composite_inertia(robot, robot.solve(host, host=True))
        assert (doc["Jx_kgm2"], doc["Jz_kgm2"]) == (ref.Jx_kgm2, ref.Jz_kgm2)
    status, doc = post(served, "/v1/inertia", {"config": "D", "theta_rad": [0, 0, 0, 0]})
    assert status == 422 and doc["error"]["type"] == "WorkspaceError"


def test_jobs_are_shared_by_the_worker_processes(served):
    status, job = post(served, "/v1/maps", {"config": "B", "points_per_axis": 61})
    assert status == 202
    states = []
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        status, body = get(served, job["url"])  # a new connection each time: either worker answers
        assert status == 200, body
        states.append(json.loads(body)["state"])
        # 20 polls on new connections: were the table not shared, about half would reach the
        # worker that does not know the job (all 20 on one worker: p = 2e-6) and get 404
        if states[-1] == "done" and len(states) >= 20:
            break
        time.sleep(0.02)
    assert states[-1] == "done"
    result = json.loads(get(served, job["url"])[1])["result"]
    assert len(result["Jx_kgm2"]) == 61 and result["config"] == "B"


def _send_and_vanish(served, path: str, body: bytes, declared_length: int | None = None) -> None:
    with socket.create_connection(("127.0.0.1", served.port), timeout=TIMEOUT_S) as sock:
        length = len(body) if declared_length is None else declared_length
        sock.sendall(f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                     f"Content-Length: {length}\r\n\r\n".encode() + body)


def test_clients_that_go_away_leave_a_server_that_keeps_serving(served):
    pose = {"config": "D", "theta_rad": np.radians([0, 10, 40, 0]).tolist(), "host": True}
    _send_and_vanish(served, "/v1/vibration", json.dumps(pose).encode())  # gone before the answer
    _send_and_vanish(served, "/v1/modes", json.dumps(pose).encode()[:20], declared_length=400)  # gone mid-body
    marker = 0.123456789  # finds the job again without its id
    _send_and_vanish(served, "/v1/maps", json.dumps({"config": "D", "points_per_axis": 41, "theta1_rad": marker}).encode())
    assert post(served, "/v1/inertia", pose)[0] == 200
    deadline = time.monotonic() + TIMEOUT_S
    mine = []
    while time.monotonic() < deadline:
        jobs = json.loads(get(served, "/v1/jobs")[1])
        mine = [job for job in jobs if job["request"].get("theta1_rad") == marker]
        if mine and mine[0]["state"] == "done":
            break
        time.sleep(0.05)
    assert mine and mine[0]["state"] == "done"  # the job made by the vanished client ran to its end
    assert post(served, "/v1/modes", pose)[0] == 200


def test_page_docs_and_assets_come_from_the_installed_packages(served):
    status, page = get(served, "/")
    assert status == 200
    html = page.decode()
    scripts = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert scripts and all(s.startswith("/") or s.startswith("data:") for s in scripts), scripts
    for name in ("page.js", "page.css"):
        status, asset = get(served, f"/static/{name}")
        assert status == 200 and asset == resources.files("cmrobot.service").joinpath("static", name).read_bytes()
        assert not re.search(rb"https?://", asset), name  # no other host is ever contacted
    status, viewer = get(served, "/static/meshcat.js")
    meshcat_dir = Path(util.find_spec("meshcat").origin).parent  # found, not imported
    assert status == 200 and viewer == (meshcat_dir / "viewer" / "dist" / "main.min.js").read_bytes()
    status, docs = get(served, "/docs")
    assert status == 200
    urls = re.findall(r"""(?:url|src|href)\s*[:=]\s*['"]([^'"]+)['"]""", docs.decode())
    assert urls and all(u.startswith("/") for u in urls), urls
    for url in urls:
        assert get(served, url)[0] == 200, url
    openapi = json.loads(get(served, "/openapi.json")[1])
    paths = set(openapi["paths"])
    assert {"/v1/health", "/v1/pose", "/v1/inertia", "/v1/modes", "/v1/vibration", "/v1/frame", "/v1/maps", "/v1/jobs/{job_id}",
            "/v1/configurations", "/v1/parameters", "/v1/limits", "/v1/scene", "/v1/scene/mode"} <= paths


def test_the_client_example_gets_the_in_process_numbers(served, reference):
    import importlib.util

    from cmrobot.inertia import inertia_map

    path = Path(__file__).resolve().parents[2] / "examples" / "service_client.py"
    spec = util.spec_from_file_location("service_client", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    numbers = example.tour(served.url, "D", (0.0, 10.0, 40.0, 0.0), points_per_axis=21)
    robot = reference("D")
    ref = composite_inertia(robot, robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]), host=True))
    assert (numbers["Jx_kgm2"], numbers["Jz_kgm2"]) == (ref.Jx_kgm2, ref.Jz_kgm2)
    stats = inertia_map(reference("D"), 21).stats("Jz")
    # the map job is inertia_map itself on the sweep engine: the same bits (through JSON's exact float round trip)
    assert [numbers["map_stats"]["Jz"][k] for k in ("mean", "min", "max")] == [stats.mean, stats.min, stats.max]


def _health_twice_on_one_connection(served, pause_s: float) -> tuple[dict, dict]:
    """Two health answers of the same worker process (one keep-alive connection)."""
    connection = http.client.HTTPConnection("127.0.0.1", served.port, timeout=TIMEOUT_S)
    try:
        answers = []
        for k in range(2):
            if k:
                time.sleep(pause_s)
            connection.request("GET", "/v1/health")
            response = connection.getresponse()
            assert response.status == 200 and response.getheader("content-type") == "application/json"
            answers.append(json.loads(response.read()))
        return answers[0], answers[1]
    finally:
        connection.close()


def test_health_names_the_version_and_its_uptime_grows(served):
    pause_s = 0.5
    first, second = _health_twice_on_one_connection(served, pause_s)
    assert set(first) == {"status", "version", "uptime_s", "jobs_running", "jobs_queued"}
    assert first["status"] == "ok" and first["version"] == cmrobot.__version__
    assert 0.0 < first["uptime_s"] < 3600.0
    grown = second["uptime_s"] - first["uptime_s"]
    # the same process's monotonic clock: at least the pause; at most the pause plus a
    # generous bound on two loopback round trips on a loaded 2-core machine
    assert pause_s <= grown < pause_s + 5.0, (first, second)


def _running_ids(served) -> set[str]:
    status, body = get(served, "/v1/jobs")
    assert status == 200
    return {job["id"] for job in json.loads(body) if job["state"] == "running"}


def _wait_for_state(served, url: str, states: tuple[str, ...]) -> dict:
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        doc = json.loads(get(served, url)[1])
        if doc["state"] in states:
            return doc
        time.sleep(0.05)
    raise AssertionError(f"{url} did not reach {states} within {TIMEOUT_S} s: {doc}")


def test_health_counts_a_running_job(served):
    # the largest dynamics map (41 x 41 modal analyses): it runs for many seconds
    status, job = post(served, "/v1/maps", {"config": "C", "kind": "dynamics", "points_per_axis": 41})
    assert status == 202, job
    try:
        assert _wait_for_state(served, job["url"], ("running", "done", "failed"))["state"] == "running"
        for _ in range(20):  # a health answer between two equal listings of the running jobs
            before = _running_ids(served)
            status, body = get(served, "/v1/health")
            after = _running_ids(served)
            if before == after:
                break
        assert status == 200 and before == after and job["id"] in after
        assert json.loads(body)["jobs_running"] == len(after)
    finally:
        request = urllib.request.Request(served.url + job["url"] + "/cancel", data=b"", method="POST")
        with urllib.request.urlopen(request, timeout=TIMEOUT_S) as response:
            assert response.status == 200  # cancelled, and kept
    assert _wait_for_state(served, job["url"], ("cancelled", "done", "failed"))["state"] == "cancelled"
    status, body = get(served, "/v1/health")
    assert json.loads(body)["jobs_running"] == len(_running_ids(served) - {job["id"]})


def test_malformed_json_is_answered_with_the_text_near_the_error(served):
    body = '{"config": "D", "theta": [0, 10,, 40]}'
    request = urllib.request.Request(served.url + "/v1/pose", data=body.encode(), method="POST",
                                     headers={"content-type": "application/json"})
    try:
        urllib.request.urlopen(request, timeout=TIMEOUT_S)
        raise AssertionError("a malformed body was accepted")
    except urllib.error.HTTPError as exc:
        status, doc = exc.code, json.loads(exc.read())["error"]
    # 422 as for every other body the service cannot use (validation errors); the parser
    # stops at the second comma of ",,", the 33rd character of line 1
    assert status == 422 and doc["type"] == "validation"
    assert doc["message"] == f"the body is not valid JSON: Expecting value at line 1, column 33, near: {body}"
    assert doc["errors"] == [{"field": "body", "value": body, "allowed": "a JSON object (Expecting value)", "line": 1, "column": 33}]
