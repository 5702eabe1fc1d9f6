"""Fixtures of the executor tests: the worker-side test functions, started sessions (a
process pool, a LocalCluster) and a real Dask cluster: ``dask scheduler`` and ``dask
worker`` subprocesses on 127.0.0.1, stopped (by their pids) even when a test fails.

Sessions are shared by the whole run: starting workers (spawned processes import numpy,
Pinocchio and cmrobot) is what costs time here, not the maps.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cmrobot
from cmrobot.executors import ONE_THREAD_ENV, Executor

WORKERSIDE = Path(__file__).parent / "workerside"

#: Bounds of the cluster's start [s] (a loaded 2-core machine starts a worker in ~3 s).
START_TIMEOUT_S = 60.0


@pytest.fixture(scope="session")
def blocks_module():
    """The module of worker-side test functions, importable by worker processes."""
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(WORKERSIDE))
        yield importlib.import_module("executor_test_blocks")


@functools.cache
def _robot(config: str, **params):
    return cmrobot.load(config, **params)


@pytest.fixture(scope="session")
def robot():
    """``robot(config, **params)``: robots compiled once per session."""

    def make(config: str, **params):
        r = _robot(config, **params)
        return r

    return make


def _warmed_up(session, blocks_module):
    """``session`` once both of its workers have run a block (imports done)."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while len(set(session.map(blocks_module.pid_after, [0.2] * 4, progress=False))) < 2:
        if time.monotonic() > deadline:
            raise RuntimeError(f"the {session.kind} session never ran blocks in two workers")
    return session


@pytest.fixture(scope="session")
def process_session(blocks_module):
    """A pool of two spawned worker processes, both up."""
    with Executor("processes", workers=2).session() as session:
        yield _warmed_up(session, blocks_module)


@pytest.fixture(scope="session")
def local_cluster_session(blocks_module):
    """A Dask LocalCluster of two single-threaded worker processes on 127.0.0.1, both up."""
    with Executor("dask", workers=2).session() as session:
        yield _warmed_up(session, blocks_module)


@dataclasses.dataclass
class DaskCluster:
    """``dask scheduler`` + ``dask worker`` subprocesses (no nanny: a worker's pid is the
    process that runs the blocks)."""

    folder: Path
    address: str = ""
    processes: list = dataclasses.field(default_factory=list)
    workers: list = dataclasses.field(default_factory=list)

    def _start(self, name: str, args: list[str]) -> subprocess.Popen:
        env = {**os.environ, **ONE_THREAD_ENV,
               "PYTHONPATH": os.pathsep.join([str(WORKERSIDE), *filter(None, [os.environ.get("PYTHONPATH")])])}
        log = open(self.folder / f"{name}.log", "wb")
        process = subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, env=env, cwd=self.folder)
        log.close()
        self.processes.append(process)
        return process

    def start_scheduler(self) -> None:
        file = self.folder / "scheduler.json"
        scheduler = self._start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                              "--scheduler-file", str(file), "--idle-timeout", "600"])
        deadline = time.monotonic() + START_TIMEOUT_S
        while not file.exists():
            if scheduler.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"dask scheduler did not start: {self.log('scheduler')}")
            time.sleep(0.05)
        time.sleep(0.1)  # the file is written in one go; let the writer close it
        self.address = json.loads(file.read_text())["address"]

    def start_worker(self) -> subprocess.Popen:
        name = f"worker{len(self.workers)}"
        worker = self._start(name, ["worker", self.address, "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
                                    "--no-dashboard", "--name", name, "--death-timeout", "30",
                                    "--local-directory", str(self.folder / name)])
        self.workers.append(worker)
        return worker

    def alive_workers(self) -> list[subprocess.Popen]:
        return [w for w in self.workers if w.poll() is None]

    def ensure_workers(self, count: int) -> None:
        """Start workers until ``count`` are alive and wait until the scheduler has them."""
        from distributed import Client

        while len(self.alive_workers()) < count:
            self.start_worker()
        with Client(self.address, timeout=10, set_as_default=False) as client:
            try:
                client.wait_for_workers(count, timeout=START_TIMEOUT_S)
            except TimeoutError as exc:
                logs = "; ".join(self.log(f"worker{k}") for k in range(len(self.workers)))
                raise RuntimeError(f"the workers did not join the scheduler: {logs}") from exc

    def log(self, name: str) -> str:
        path = self.folder / f"{name}.log"
        return path.read_text(errors="replace")[-2000:] if path.exists() else "(no log)"

    def stop(self) -> None:
        for process in reversed(self.processes):  # workers first, then the scheduler
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in self.processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)


@pytest.fixture(scope="session")
def dask_cluster(blocks_module, tmp_path_factory):
    """A running scheduler with two workers (``ensure_workers`` restores them after a kill)."""
    cluster = DaskCluster(tmp_path_factory.mktemp("dask-cluster"))
    try:
        cluster.start_scheduler()
        cluster.ensure_workers(2)
        yield cluster
    finally:
        cluster.stop()
