"""Map jobs: submitted at once, polled, their result the in-process map's; a bounded queue,
cancellation, unknown ids, failures reported, a dead worker's jobs reported failed."""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest

import cmrobot
from cmrobot.dynamics.maps import dynamics_map, shown_name
from cmrobot.errors import InputError
from cmrobot.inertia import inertia_map
from cmrobot.service.jobs import JobCancelled, JobRunner, JobStore
from cmrobot.service.maps import run_map


def wait_done(client, job_id: str, timeout_s: float = 120.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        doc = client.get(f"/v1/jobs/{job_id}").json()
        if doc["state"] not in ("queued", "running"):
            return doc
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not finished after {timeout_s} s: {doc}")


def submit(client, body: dict) -> str:
    response = client.post("/v1/maps", json=body)
    assert response.status_code == 202, response.text
    return response.json()["id"]


@pytest.mark.parametrize(("config", "grid_kind"), [("C", "host"), ("D", "motor")])
def test_inertia_map_job_gives_the_in_process_map(client, reference, config, grid_kind):
    body = {"config": config, "points_per_axis": 31, "grid_kind": grid_kind, "theta1_rad": 0.3}
    doc = wait_done(client, submit(client, body))
    assert doc["state"] == "done" and doc["progress"] == 1.0 and doc["request"]["config"] == config
    result = doc["result"]
    ref = inertia_map(reference(config), 31, kind=grid_kind, theta1_rad=0.3)
    inside = ref.grid.inside
    assert result["grid"]["inside"] == inside.tolist()
    np.testing.assert_array_equal(result["grid"]["axis3_rad"], ref.grid.axis3_rad)
    for name in ("Jx_kgm2", "Jz_kgm2"):
        values = np.array([[np.nan if v is None else v for v in row] for row in result[name]])
        assert np.array_equal(np.isnan(values), ~inside)  # null exactly outside the workspace
        # the job is inertia_map itself on the sweep engine: the same blocks, the same bits
        np.testing.assert_array_equal(values[inside], getattr(ref, name)[inside])
        quantity = name.split("_")[0]
        stats = result["stats"][quantity]  # recomputed here from the arrays it came with
        np.testing.assert_allclose([stats["mean"], stats["max"], stats["min"]],
                                   [values[inside].mean(), values[inside].max(), values[inside].min()], rtol=1e-12)
    assert result["max_residual_m"] <= 1e-10


class _CancelledAfterFirst:
    """A job's ``cancelled()`` that says no once, then yes; counts how often it was asked."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls > 1


def test_map_runs_in_blocks_with_progress_and_stops_when_cancelled():
    request = {"config": "A", "params": {}, "kind": "inertia", "points_per_axis": 101, "grid_kind": "host",
               "theta1_rad": 0.0, "theta4_rad": 0.0, "about_point_m": [0.0, 0.0, 0.0], "include_fixed": True}
    seen = []
    result = run_map(request, seen.append, lambda: False)
    assert seen == pytest.approx([1 / 3, 2 / 3, 1.0])  # 101 rows in blocks of 4096 // 101 = 40 rows
    again = run_map(request, lambda f: None, lambda: False)
    assert again["Jx_kgm2"] == result["Jx_kgm2"]  # blocks start from the solver's fixed start: repeatable
    asked = _CancelledAfterFirst()
    with pytest.raises(JobCancelled):
        run_map(request, lambda f: None, asked)
    assert asked.calls == 2  # stopped before the second block


def test_a_dynamics_map_job_runs_in_the_engines_blocks_with_progress_stops_when_cancelled_and_is_the_library_map(monkeypatch):
    """The job is dynamics_map on the sweep engine: its blocks (3 of a 5 x 5 grid with 10
    nodes per block: 2 + 2 + 1 rows) report the progress, a cancellation stops it between
    two blocks, and its numbers are the library map's bit for bit (the same code on the
    same blocks; every pose closed from the same reference pose)."""
    from cmrobot.dynamics import maps as dynamics_maps

    monkeypatch.setattr(dynamics_maps, "BLOCK_NODES", 10)  # 10 // 5 = 2 rows per block
    request = {"config": "C", "params": {}, "kind": "dynamics", "points_per_axis": 5, "grid_kind": "host",
               "theta1_rad": 0.0, "theta4_rad": 0.0}
    seen = []
    result = run_map(request, seen.append, lambda: False)
    assert seen == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert result["settings"]["rows_per_block"] == 2
    # the grid's angles are radians under _rad keys (thetaA3 up to 70 deg = 1.22 rad), and the units say so
    assert max(abs(a) for a in result["grid"]["axis3_rad"]) < 1.3 and "rad where named _rad" in result["units"]["angles"]
    whole = dynamics_map(cmrobot.load("C"), 5, rows_per_block=5, progress=False)  # one block: the same bits
    for name in (*dynamics_maps.QUANTITIES, *dynamics_maps.TRUNCATION):
        key, _, factor = dynamics_maps.shown_name(name)  # lengths in mm under _mm keys: 1e3 x the map's metres
        np.testing.assert_array_equal(np.array(result[key], dtype=float), factor * getattr(whole, name), err_msg=name)
    np.testing.assert_array_equal(result["mechanism"], whole.mechanism)
    assert result["max_residual_m"] == whole.max_residual_m
    asked = _CancelledAfterFirst()
    with pytest.raises(JobCancelled):
        run_map(request, lambda f: None, asked)
    assert asked.calls == 2  # stopped before the second block


def test_a_map_job_on_worker_processes_is_the_serial_library_map(monkeypatch):
    """run_map on a processes executor (the engine's batches of two blocks): the serial
    in-process map's numbers, bit for bit, and the progress of every batch."""
    from cmrobot.executors import Executor
    from cmrobot.inertia import maps as inertia_maps

    monkeypatch.setattr(inertia_maps, "BLOCK_NODES", 610)  # 10 rows of 61 per block: 7 blocks (cut in this process)

    request = {"config": "B", "params": {}, "kind": "inertia", "points_per_axis": 61, "grid_kind": "host",
               "theta1_rad": 0.0, "theta4_rad": 0.0, "about_point_m": [0.0, 0.0, 0.1], "include_fixed": True}
    seen = []
    result = run_map(request, seen.append, lambda: False, executor=Executor("processes", workers=2))
    ref = inertia_map(cmrobot.load("B"), 61, about_point_m=(0.0, 0.0, 0.1))
    assert seen == pytest.approx([2 / 7, 4 / 7, 6 / 7, 1.0])  # batches of the 2 workers
    for name in ("Jx_kgm2", "Jz_kgm2"):
        values = np.array([[np.nan if v is None else v for v in row] for row in result[name]])
        np.testing.assert_array_equal(values, getattr(ref, name))


def test_a_full_queue_answers_429_and_a_queued_job_can_be_cancelled():
    from fastapi.testclient import TestClient

    from cmrobot.service import ServiceSettings, create_app

    big = {"config": "D", "points_per_axis": 201}
    with TestClient(create_app(ServiceSettings(max_active_jobs=2)), raise_server_exceptions=False) as limited:
        first, second = submit(limited, big), submit(limited, big)
        response = limited.post("/v1/maps", json=big)
        assert response.status_code == 429 and response.headers["retry-after"] == "5"
        assert response.json()["error"]["type"] == "JobQueueFull"
        cancelled = limited.post(f"/v1/jobs/{second}/cancel").json()
        assert cancelled["state"] == "cancelled" and cancelled["cancel_requested"]
        assert wait_done(limited, first)["state"] == "done"
        assert limited.get(f"/v1/jobs/{second}").json()["state"] == "cancelled"
        listed = {doc["id"]: doc["state"] for doc in limited.get("/v1/jobs").json()}
        assert listed == {first: "done", second: "cancelled"}
        assert "result" not in limited.get("/v1/jobs").json()[0]
        third = submit(limited, {"config": "A", "points_per_axis": 5})  # room again
        assert wait_done(limited, third)["state"] == "done"


def test_unknown_jobs_are_404(client):
    for path in ("/v1/jobs/0123456789abcdef", "/v1/jobs/../etc", "/v1/jobs/" + "f" * 300):
        response = client.get(path)
        assert response.status_code == 404 and response.json()["error"]["status"] == 404
    assert client.delete("/v1/jobs/0123456789abcdef").status_code == 404
    assert client.post("/v1/jobs/0123456789abcdef/cancel").status_code == 404


def test_fixed_angles_outside_the_workspace_are_refused_at_submission(client):
    response = client.post("/v1/maps", json={"config": "D", "theta4_rad": 2.0})
    assert response.status_code == 422
    assert "theta4_rad = 2.0 rad is outside" in response.json()["error"]["message"]


def test_a_dynamics_map_job_is_the_in_process_map(client):
    response = client.post("/v1/maps", json={"config": "D", "kind": "dynamics", "points_per_axis": 3})
    assert response.status_code == 202
    doc = wait_done(client, response.json()["id"])
    assert doc["state"] == "done", doc
    expected = dynamics_map(cmrobot.load("D"), 3, progress=False)
    for name in ("lateral_hz", "in_plane_hz", "compliance_z_m_per_n", "max_y_m", "max_z_m", "period_s", "attenuation_s"):
        key, unit, factor = shown_name(name)  # lengths in mm under _mm keys: 1e3 x the map's metres
        assert doc["result"]["units"][key] == unit
        shown = np.array(doc["result"][key], dtype=float)  # null (outside the workspace) -> nan
        np.testing.assert_array_equal(shown, factor * getattr(expected, name), err_msg=name)  # the same code: the same bits


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def test_store_reports_jobs_of_a_dead_worker_failed_and_keeps_a_bounded_history(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite", max_active=2, max_kept=3)
    orphan = store.submit("inertia", {"n": 1})
    store.update(orphan, pid=_dead_pid(), state="running")
    doc = store.get(orphan)
    assert doc["state"] == "failed" and "exited" in doc["message"]
    for k in range(6):  # the orphan does not count as active: the queue has room
        job = store.submit("inertia", {"n": k})
        store.update(job, state="done", result={"k": k})
    kept = store.list()
    # the orphan, marked failed at the next submission, is the oldest finished job: pruned;
    # kept: the 3 newest finished when the last job was submitted, and that last job
    assert len(kept) == 4 and orphan not in {doc["id"] for doc in kept}
    assert store.get(kept[0]["id"])["result"] == {"k": 5}
    assert store.get("not-a-job-id") is None


def test_runner_reports_failures_without_internals(tmp_path):
    store = JobStore(tmp_path / "jobs.sqlite", max_active=4, max_kept=10)

    def run(request, progress, cancelled):
        if request == "bad input":
            raise InputError("grid size n2 = 1 must be an integer >= 2")
        raise RuntimeError("secret internals")

    runner = JobRunner(store, run)
    try:
        ids = [store.submit("inertia", {}) for _ in range(2)]
        runner.submit(ids[0], "bad input")
        runner.submit(ids[1], "boom")
        deadline = time.monotonic() + 30
        while any(store.get(i)["state"] in ("queued", "running") for i in ids) and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        runner.stop()
    first, second = store.get(ids[0]), store.get(ids[1])
    assert first["state"] == "failed" and first["message"] == "grid size n2 = 1 must be an integer >= 2"
    assert second["state"] == "failed" and "secret" not in second["message"] and "server log" in second["message"]


def test_a_removed_job_stops_at_its_next_block_and_a_cancelled_one_is_kept(tmp_path):
    """DELETE removes a job and stops it if it runs; cancelling keeps it, state cancelled."""
    import threading

    store = JobStore(tmp_path / "jobs.sqlite", max_active=4, max_kept=10)
    started, blocks = {}, {}

    def run(request, progress, cancelled):
        started[request].set()
        blocks[request] = 0
        while not cancelled():
            blocks[request] += 1
            time.sleep(0.01)
        from cmrobot.service.jobs import JobCancelled

        raise JobCancelled

    runner = JobRunner(store, run)
    try:
        for name in ("removed", "cancelled"):
            started[name] = threading.Event()
            job_id = store.submit("inertia", {})
            runner.submit(job_id, name)
            assert started[name].wait(30)
            if name == "removed":
                assert store.delete(job_id) and store.get(job_id) is None and not store.delete(job_id)
            else:
                doc = store.cancel(job_id)
                assert doc["cancel_requested"] and doc["state"] in ("running", "cancelled")
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and (store.get(job_id) or {}).get("state") == "running":
                time.sleep(0.02)
            kept = store.get(job_id)
            if name == "removed":
                assert kept is None  # the runner's last word does not bring it back
            else:
                assert kept["state"] == "cancelled" and kept["message"] == "cancelled while running"
        queued = store.submit("inertia", {})
        assert store.delete(queued) and store.cancel_requested(queued)  # never started once it is gone
    finally:
        runner.stop()
    assert {doc["state"] for doc in store.list()} == {"cancelled"}
