"""/v1/cycle over HTTP on a real ``cmrobot serve``: a pallet cycle as a job whose result is
the cycle report's document computed in-process (numbers to the last bit), with progress
per box and a cancellation between boxes; bad input is refused with 422 before any work,
naming the key or the limit. Every answer validates against the models the route declares."""

from __future__ import annotations

import http.client
import json
import time

import yaml

from cmrobot.motion.cycle import pallet_cycles
from cmrobot.motion.pattern import SHIPPED_PATTERNS, pattern_from_dict
from cmrobot.report.cycle import cycle_document
from cmrobot.service.models import MAX_CYCLE_BOXES
from cmrobot.service.responses import ErrorDocument, JobDocument, JobSubmitted

TIMEOUT_S = 120
SHIPPED = yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text())
#: Two boxes of the shipped pattern's geometry (small work: rate 100 Hz, the lower legs' responses only).
TWO_BOXES = {**SHIPPED, "rows": 1, "columns": 2, "layers": 1}
CYCLE = {"config": ["D"], "pattern": TWO_BOXES, "payload_kg": 12.0, "rate_hz": 100.0, "n_modes": 10, "residual_legs": "lower"}


def call(served, method: str, path: str, body=None) -> tuple[int, bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", served.port, timeout=TIMEOUT_S)
    try:
        data = None if body is None else json.dumps(body).encode()
        connection.request(method, path, body=data, headers={"content-type": "application/json"} if data else {})
        response = connection.getresponse()
        return response.status, response.read()
    finally:
        connection.close()


def submit(served, body) -> str:
    for _ in range(3):  # a worker's first robot build on a loaded machine can outlast the time limit (503)
        status, text = call(served, "POST", "/v1/cycle", body)
        if status != 503:
            break
    assert status == 202, text[:500]
    answer = JobSubmitted.model_validate_json(text)
    assert answer.state == "queued" and answer.url == f"/v1/jobs/{answer.id}"
    return answer.id


def wait(served, job_id: str, until, timeout_s: float = 600.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status, text = call(served, "GET", f"/v1/jobs/{job_id}")
        assert status == 200, text[:500]
        JobDocument.model_validate_json(text)  # every state of the job is the declared document
        doc = json.loads(text)
        if until(doc):
            return doc
        time.sleep(0.2)
    raise AssertionError(f"job {job_id} did not reach the state asked for within {timeout_s} s: {doc}")


def without_elapsed(doc: dict) -> dict:
    """The document without the wall times of its computation (settings.elapsed_s)."""
    doc = json.loads(json.dumps(doc))
    for config in doc["configs"].values():
        config["settings"].pop("elapsed_s")
    return doc


def test_a_two_box_cycle_job_gives_the_in_process_cycle_document_to_the_last_bit(served):
    job_id = submit(served, CYCLE)
    doc = wait(served, job_id, lambda d: d["state"] not in ("queued", "running"))
    assert doc["state"] == "done", doc["message"]
    assert doc["kind"] == "cycle" and doc["progress"] == 1.0
    assert doc["request"]["pattern"] == TWO_BOXES
    assert JobDocument.model_validate(doc).result.kind == "cycle"
    cycles = pallet_cycles(["D"], pattern_from_dict(TWO_BOXES), payload_kg=12.0, rate_hz=100.0, n_modes=10,
                           residual_legs="lower", progress=False)
    expected = cycle_document(cycles)
    assert without_elapsed(doc["result"]) == without_elapsed(expected)  # every number to the last bit
    result = doc["result"]["configs"]["D"]
    assert result["n_boxes"] == 2 and len(result["moves"]) == 12 and len(result["wait_s"]) == 2
    assert all(w > 0 for w in result["wait_s"])  # A13 rings after each lower leg: the release waits


def test_a_running_cycle_job_reports_progress_per_box_and_is_cancelled_between_boxes(served):
    body = {**CYCLE, "config": "all", "pattern": {**SHIPPED, "rows": 2, "columns": 3, "layers": 2}}  # 4 x 12 boxes
    job_id = submit(served, body)
    running = wait(served, job_id, lambda d: d["state"] != "queued" and d["progress"] > 0)
    assert running["state"] == "running", running
    # progress is counted in boxes of every configuration: a multiple of 1 / 48
    assert abs(running["progress"] * 48 - round(running["progress"] * 48)) < 1e-9, running["progress"]
    status, text = call(served, "POST", f"/v1/jobs/{job_id}/cancel")
    assert status == 200 and json.loads(text)["cancel_requested"] is True
    doc = wait(served, job_id, lambda d: d["state"] not in ("queued", "running"))
    assert doc["state"] == "cancelled" and doc["message"] == "cancelled while running", doc
    assert doc["progress"] < 1.0 and "result" not in doc


def refused(served, body) -> dict:
    status, text = call(served, "POST", "/v1/cycle", body)
    assert status == 422, text[:500]
    return ErrorDocument.model_validate_json(text).error.model_dump()


def test_bad_patterns_and_too_much_work_are_refused_naming_the_key_or_the_limit(served):
    missing = {k: v for k, v in TWO_BOXES.items() if k != "approach_height_m"}
    error = refused(served, {**CYCLE, "pattern": missing})
    assert error["type"] == "validation" and error["errors"][0]["field"] == "pattern"
    assert "'approach_height_m'" in error["message"], error
    error = refused(served, {**CYCLE, "pattern": {**TWO_BOXES, "box_m": [0.006, -0.05, 0.008]}})
    assert "pattern key 'box_m'" in error["message"] and "(0, 2]" in error["message"], error
    error = refused(served, {**CYCLE, "pattern": {**TWO_BOXES, "rows": 7, "columns": 7}})
    assert f"MAX_CYCLE_BOXES = {MAX_CYCLE_BOXES}" in error["message"] and "49 boxes" in error["message"], error
    error = refused(served, {**CYCLE, "rate_hz": 5000.0})
    assert error["errors"][0]["field"] == "rate_hz", error
    # the project's refusals, before the job is queued: an overload, a box out of reach
    error = refused(served, {**CYCLE, "payload_kg": 25.0})
    assert error["type"] == "InputError" and "rated" in error["message"], error
    error = refused(served, {**CYCLE, "pattern": {**TWO_BOXES, "pallet_origin_m": [2.5, -0.1, 0.978]}})
    assert error["type"] == "WorkspaceError" and "box (row 0, column 0, layer 0)" in error["message"], error


def test_a_pick_far_out_of_reach_is_refused_in_under_two_seconds(served):
    # the reach envelope refuses it before the inverse-kinematics search (~24 s for A-D before)
    body = {**CYCLE, "config": "all", "pattern": {**TWO_BOXES, "pick_m": [0.0, 8.0, 1.0]}}
    error = refused(served, body)  # the first answer also builds the robots A-C on the server
    assert error["type"] == "WorkspaceError" and "the pick point" in error["message"], error
    assert "distance from the base axis 8 m" in error["message"], error
    start = time.perf_counter()
    refused(served, body)
    assert time.perf_counter() - start < 2.0
