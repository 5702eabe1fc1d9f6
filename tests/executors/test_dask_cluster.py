"""A real Dask cluster: a ``dask scheduler`` and two ``dask worker`` processes started on
127.0.0.1. The map equals the serial one, survives a worker killed mid-map, and a
scheduler that cannot be reached or has no worker is a clear error, not a hang."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time

import numpy as np
import pytest

from cmrobot import executors
from cmrobot.cli.main import main
from cmrobot.errors import CMRobotError, InputError
from cmrobot.executors import Executor
from cmrobot.inertia.maps import inertia_map

#: Same blocks and code on every executor: bit-identical maps; 1e-12 kg m^2 is the promise.
SAME_ATOL_KGM2 = 1e-12


def assert_same_map(actual, expected):
    np.testing.assert_array_equal(np.isnan(actual.Jx_kgm2), np.isnan(expected.Jx_kgm2))
    np.testing.assert_allclose(actual.Jx_kgm2, expected.Jx_kgm2, rtol=0, atol=SAME_ATOL_KGM2)
    np.testing.assert_allclose(actual.Jz_kgm2, expected.Jz_kgm2, rtol=0, atol=SAME_ATOL_KGM2)


def test_the_map_on_two_workers_equals_the_serial_map(dask_cluster, robot, blocks_module, tmp_path):
    dask_cluster.ensure_workers(2)
    r = robot("D")
    serial = inertia_map(r, 21, rows_per_block=2)
    with Executor("dask", scheduler=dask_cluster.address).session() as session:
        assert session.parallelism == 2  # two single-threaded workers: how many blocks run at once
        remote = inertia_map(r, 21, rows_per_block=2, executor=blocks_module.Slowed(session, tmp_path, 0.05))
    assert_same_map(remote, serial)
    ran_in = {pid for pid, _ in blocks_module.markers(tmp_path)}
    assert ran_in == {w.pid for w in dask_cluster.alive_workers()}  # both workers took blocks, nothing else did


def test_the_cli_map_on_the_cluster_equals_the_serial_one(dask_cluster, tmp_path):
    dask_cluster.ensure_workers(2)
    serial, remote = tmp_path / "serial", tmp_path / "remote"
    args = ["inertia-map", "--config", "D", "--grid", "9", "--quiet", "--out"]
    assert main([*args, str(serial)]) == 0
    assert main([*args, str(remote), "--scheduler", dask_cluster.address]) == 0
    for name in ("inertia_D.csv", "summary.json", "comparison.md"):  # numbers printed with 17 digits
        assert (remote / name).read_text() == (serial / name).read_text(), name


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_unreachable_scheduler_is_a_clear_error_within_10_s():
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    start = time.monotonic()
    with pytest.raises(InputError, match=f"cannot reach the Dask scheduler at {address} within 5 s") as info:
        Executor("dask", scheduler=address).map(abs, [1, 2], progress=False)
    assert time.monotonic() - start < 10.0
    assert "dask scheduler" in str(info.value) and "dask worker" in str(info.value)


@pytest.fixture
def lone_scheduler(dask_cluster, tmp_path):
    """The address of a second ``dask scheduler``, without workers."""
    cluster = type(dask_cluster)(tmp_path)
    try:
        cluster.start_scheduler()
        yield cluster.address
    finally:
        cluster.stop()


def test_a_scheduler_without_workers_is_a_clear_error(lone_scheduler, monkeypatch):
    monkeypatch.setattr(executors, "WORKERS_TIMEOUT_S", 1.0)  # 10 s by default
    start = time.monotonic()
    with pytest.raises(InputError, match=f"the Dask scheduler at {lone_scheduler} has no worker after 1 s; "
                                         f"start some with `dask worker {lone_scheduler}`"):
        Executor("dask", scheduler=lone_scheduler).map(abs, [1, 2], progress=False)
    assert time.monotonic() - start < 1.0 + executors.CONNECT_TIMEOUT_S


def test_a_worker_killed_mid_map_changes_nothing(dask_cluster, robot, blocks_module, tmp_path):
    dask_cluster.ensure_workers(2)
    workers = {w.pid: w for w in dask_cluster.alive_workers()}
    r = robot("D")
    serial = inertia_map(r, 21, rows_per_block=2)  # 11 blocks
    killed = []

    def kill_the_first_runner():  # the worker that starts the first block dies while it runs it
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            marks = blocks_module.markers(tmp_path)
            if marks:
                pid, label = marks[0]
                assert pid in workers  # one of this test's worker processes, nothing else
                os.kill(pid, signal.SIGKILL)
                killed.append((pid, label))
                return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_the_first_runner)
    with Executor("dask", scheduler=dask_cluster.address).session() as session:
        killer.start()
        try:
            remote = inertia_map(r, 21, rows_per_block=2, executor=blocks_module.Slowed(session, tmp_path, 0.3))
        finally:
            killer.join(timeout=70)
    assert killed, "no block started"
    pid, label = killed[0]
    assert workers[pid].wait(timeout=10) == -signal.SIGKILL
    marks = blocks_module.markers(tmp_path)
    assert len(marks) > 1 and [p for p, text in marks if text == label and p != pid], \
        f"the killed worker's block ({label}) was not run again by the other worker"
    assert_same_map(remote, serial)


def test_a_cluster_that_loses_every_worker_is_an_error_not_a_hang(dask_cluster, robot, blocks_module, tmp_path, monkeypatch):
    # last test of the cluster: it leaves it without workers
    monkeypatch.setattr(executors, "WORKERS_TIMEOUT_S", 1.0)  # 10 s by default
    dask_cluster.ensure_workers(2)
    workers = {w.pid: w for w in dask_cluster.alive_workers()}

    def kill_every_worker_once_a_block_runs():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not blocks_module.markers(tmp_path):
            time.sleep(0.005)
        for pid in workers:  # this test's worker processes, by pid
            os.kill(pid, signal.SIGKILL)

    killer = threading.Thread(target=kill_every_worker_once_a_block_runs)
    with Executor("dask", scheduler=dask_cluster.address).session() as session:
        killer.start()
        try:
            with pytest.raises(CMRobotError, match=f"has had no worker for 1 s with .* of 11 blocks left; start workers "
                                                   f"with `dask worker {dask_cluster.address}`"):
                inertia_map(robot("D"), 21, rows_per_block=2, executor=blocks_module.Slowed(session, tmp_path, 0.3))
            stopped = time.time()  # wall clock, as the markers' times
        finally:
            killer.join(timeout=70)
    assert all(w.wait(timeout=10) == -signal.SIGKILL for w in workers.values())
    killed_at = max(p.stat().st_mtime for p in tmp_path.iterdir())  # the first block had started: the kill came right after
    assert stopped - killed_at < 1.0 + 2 * 1.0 + 2.0  # the timeout, two looks at the workers a second apart, slack
