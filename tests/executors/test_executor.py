"""Executor.map on every kind: results in block order, retries of failed blocks, a block that
fails on every attempt named in the error, bad settings refused before any work."""

from __future__ import annotations

import math
import os
import pickle
from collections import Counter
from functools import partial

import numpy as np
import pytest

from cmrobot.errors import ClosureError, InputError, MechanismError, SweepError
from cmrobot.executors import Executor

KINDS = ("serial", "processes", "dask")


@pytest.fixture
def session(request, process_session, local_cluster_session):
    """A started executor of the kind ``request.param`` (pools: both workers up)."""
    if request.param == "serial":
        with Executor().session() as serial:
            yield serial
        return
    yield {"processes": process_session, "dask": local_cluster_session}[request.param]


@pytest.mark.parametrize("session", KINDS, indirect=True)
def test_results_come_back_in_block_order_whatever_order_they_finish_in(session, blocks_module, tmp_path):
    rng = np.random.default_rng(7)
    delays_s = rng.uniform(0.0, 0.2, 6)
    delays_s[0] = 0.8  # on two workers, blocks after the first finish before it
    items = [(x, float(d)) for x, d in zip(range(10, 16), delays_s)]
    out = session.map(partial(blocks_module.sleep_then_square, str(tmp_path)), items, progress=False)
    assert out == [x * x for x, _ in items]
    marks = blocks_module.markers(tmp_path)
    ends = sorted((int(t.split()[2]), int(t.split()[1])) for _, t in marks)
    finish_order = [x for _, x in ends]
    ran_in = {pid for pid, _ in marks}
    if session.kind == "serial":
        assert ran_in == {os.getpid()} and finish_order == [x for x, _ in items]
    else:  # two worker processes, not this one; block 10 (0.8 s) was not the first to finish
        assert len(ran_in) == 2 and os.getpid() not in ran_in
        assert finish_order[0] != 10, finish_order


@pytest.mark.parametrize("session", KINDS, indirect=True)
def test_a_block_that_fails_once_is_run_again(session, blocks_module, tmp_path):
    out = session.map(partial(blocks_module.fail_first_attempt, str(tmp_path)), [2, 3, 5], progress=False)
    assert out == [4, 9, 25]
    attempts = Counter(text for _, text in blocks_module.markers(tmp_path))
    assert attempts == {"2": 2, "3": 2, "5": 2}


@pytest.mark.parametrize("session", KINDS, indirect=True)
def test_a_block_that_fails_on_every_attempt_is_named(session, blocks_module, tmp_path):
    with pytest.raises(SweepError, match=r"^demo: block 2 of 3 failed on every attempt \(3\): 7\. Last error: RuntimeError: block 7 always fails") as info:
        session.map(partial(blocks_module.fail_on, str(tmp_path), 7), [6, 7, 8], desc="demo", progress=False)
    assert info.value.block_index == 1 and info.value.block_label == "7"
    # the failing block ran 1 + retries times
    assert Counter(text for _, text in blocks_module.markers(tmp_path))["7"] == 3


def test_retries_zero_fails_at_the_first_error(blocks_module, tmp_path):
    with pytest.raises(SweepError, match=r"failed on every attempt \(1\)"):
        Executor(retries=0).map(partial(blocks_module.fail_first_attempt, str(tmp_path)), [4], progress=False)


def test_processes_refuse_a_function_that_cannot_be_sent(process_session):
    with pytest.raises(InputError, match="cannot be sent to worker processes"):
        process_session.map(lambda x: x, [1, 2], progress=False)


def test_serial_map_keeps_the_order_of_the_blocks():
    assert Executor().map(math.factorial, [3, 1, 4], progress=False) == [6, 1, 24]


@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="threads"), "must be one of"), (dict(workers=0), "workers"),
    (dict(kind="serial", scheduler="tcp://127.0.0.1:1"), "needs executor 'dask'"),
    (dict(retries=-1), "retries"),
    (dict(kind="dask", scheduler="127.0.0.1:8786"), "must be tcp://HOST:PORT"),
    (dict(kind="dask", scheduler="tcp://127.0.0.1"), "must be tcp://HOST:PORT"),
    (dict(kind="dask", scheduler="tcp://127.0.0.1:99999"), "bad port"),
    (dict(kind="dask", scheduler="tcp://127.0.0.1:8786", workers=2), "applies to a local cluster"),
])
def test_bad_executor_settings(kwargs, match):
    with pytest.raises(InputError, match=match):
        Executor(**kwargs)


@pytest.mark.parametrize("error", [
    ClosureError("no closure", residual_m=2.5e-4, theta_rad=[0.0, 0.34, 0.31, 0.0]),
    MechanismError("a mechanism", node=3, dof=5, hinge="A9", n_modes=1),
    SweepError("block failed", block_index=4, block_label="rows 12-14", attempts=3),
    InputError("bad grid"),
], ids=lambda e: type(e).__name__)
def test_errors_come_back_from_workers_with_their_attributes(error):
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error) and vars(copy) == vars(error)


def test_an_executor_knows_how_many_blocks_it_will_run_at_once():
    """What the cost estimates and the block sizes of a sweep divide by, before any start:
    serial 1; a pool or LocalCluster its workers (default the CPUs this process may use);
    a remote scheduler its given workers, else 1 (unknown until connected)."""
    assert Executor().parallelism == 1
    assert Executor("processes", workers=3).parallelism == 3
    assert Executor("processes").parallelism == len(os.sched_getaffinity(0))
    assert Executor("dask", scheduler="tcp://127.0.0.1:8786").parallelism == 1


def test_a_local_clusters_workers_run_without_the_profiler_the_malloc_trim_threshold_and_busy_housekeeping(local_cluster_session, blocks_module):
    """The Dask defaults that cost a numpy-heavy block CPU are off in a local cluster's workers
    (the nanny's 64 KiB MALLOC_TRIM_THRESHOLD_: page faults on every large temporary; the
    statistical profiler; housekeeping every 20 / 100 ms), and the one-BLAS-thread limit is
    still on."""
    settings = local_cluster_session.client.run(blocks_module.worker_settings)  # by name: a worker cannot import test modules
    assert len(settings) == 2
    assert set(settings.values()) == {(None, "1", False, "1s", "1s")}
