"""A job's lifecycle over HTTP on a real ``cmrobot serve``: ``POST /v1/jobs/{id}/cancel``
stops it and keeps it (state cancelled); ``DELETE /v1/jobs/{id}`` removes it (stopping it
when it runs), after which every worker answers 404 for it."""

from __future__ import annotations

import http.client
import json
import time

TIMEOUT_S = 60
#: A dynamics map long enough to be caught running (1681 modal analyses).
LONG_MAP = {"config": "D", "kind": "dynamics", "points_per_axis": 41}


def call(served, method: str, path: str, body: dict | None = None) -> tuple[int, bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", served.port, timeout=TIMEOUT_S)
    try:
        payload = None if body is None else json.dumps(body).encode()
        connection.request(method, path, body=payload, headers={"content-type": "application/json"} if body else {})
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def running_job(served) -> str:
    status, text = call(served, "POST", "/v1/maps", LONG_MAP)
    assert status == 202, text
    job_id = json.loads(text)["id"]
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        doc = json.loads(call(served, "GET", f"/v1/jobs/{job_id}")[1])
        if doc["state"] == "running":
            return job_id
        assert doc["state"] == "queued", doc
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not start within 120 s")


def wait_finished(served, job_id: str, timeout_s: float = 180.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        doc = json.loads(call(served, "GET", f"/v1/jobs/{job_id}")[1])
        if doc["state"] not in ("queued", "running"):
            return doc
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still running after {timeout_s} s")


def listed(served) -> set[str]:
    return {doc["id"] for doc in json.loads(call(served, "GET", "/v1/jobs")[1])}


def test_a_cancelled_job_stops_and_is_kept_with_state_cancelled(served):
    job_id = running_job(served)
    status, text = call(served, "POST", f"/v1/jobs/{job_id}/cancel")
    assert status == 200
    doc = json.loads(text)
    assert doc["id"] == job_id and doc["cancel_requested"] and doc["state"] in ("running", "cancelled")
    doc = wait_finished(served, job_id)
    assert doc["state"] == "cancelled" and doc["message"] == "cancelled while running" and "result" not in doc
    assert doc["progress"] < 1.0  # stopped at a chunk, not run to its end
    for _ in range(4):  # either worker answers it, still there
        status, text = call(served, "GET", f"/v1/jobs/{job_id}")
        assert status == 200 and json.loads(text)["state"] == "cancelled"
    assert job_id in listed(served)


def test_a_deleted_job_is_gone_for_every_worker(served):
    job_id = running_job(served)
    status, text = call(served, "DELETE", f"/v1/jobs/{job_id}")
    assert (status, text) == (204, b"")
    for _ in range(4):  # both workers: 404, not the job
        status, text = call(served, "GET", f"/v1/jobs/{job_id}")
        assert status == 404 and json.loads(text)["error"]["type"] == "UnknownJob"
    assert job_id not in listed(served)
    assert call(served, "DELETE", f"/v1/jobs/{job_id}")[0] == 404
    assert call(served, "POST", f"/v1/jobs/{job_id}/cancel")[0] == 404
    time.sleep(1.0)  # the stopped job's runner writes nothing back
    assert call(served, "GET", f"/v1/jobs/{job_id}")[0] == 404
