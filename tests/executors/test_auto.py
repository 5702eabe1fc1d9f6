"""The ``auto`` executor: this process runs blocks from the first moment, worker processes
take blocks once they are up; results in block order, the serial numbers, retries and
lost workers handled as by the other kinds, and a sweep that ends before any worker is up
neither waits for them nor leaves them behind."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections import Counter
from functools import partial
from pathlib import Path

import numpy as np
import pytest

import cmrobot
from cmrobot.dynamics import maps
from cmrobot.dynamics.maps import QUANTITIES, dynamics_map
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation
from cmrobot.errors import SweepError
from cmrobot.executors import EXECUTORS, Executor

#: Longest a tiny sweep's session may take to open, run and close [s]: no waiting for a
#: worker's start-up (1-3 s on this 2-core machine, longer under load).
TINY_SESSION_S = 0.8
#: The worker-side block functions' folder (importable by a fresh interpreter).
WORKERSIDE = Path(__file__).parent / "workerside"


def _gone(process, timeout_s: float = 5.0) -> bool:
    """The worker process has exited: its exit code is known here, or no process has its pid
    any more. The second test is needed: when another thread or library reaps the child
    first, this ``Process`` object never learns its exit code and ``is_alive()`` stays True
    for a process that is long gone (a flaky failure under load, the full suite in one
    process). A process still running is not gone after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.exitcode is not None:
            return True
        try:
            os.kill(process.pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.01)
    return False


@pytest.fixture(scope="module")
def auto_session(blocks_module):
    """An auto session of this process and one worker process, the worker up."""
    with Executor("auto", workers=2).session() as session:
        deadline = time.monotonic() + 60.0
        while len({pid for pid, _ in session.map(partial(blocks_module.pid_and_square, 0.1), range(8), progress=False)}) < 2:
            assert time.monotonic() < deadline, "the auto session's worker never ran a block"
        yield session


def test_auto_is_an_executor_kind_counting_this_process():
    assert "auto" in EXECUTORS
    assert Executor("auto", workers=3).parallelism == 3
    assert Executor("auto").parallelism == len(os.sched_getaffinity(0))


def test_blocks_run_here_and_in_the_worker_in_block_order(auto_session, blocks_module):
    out = auto_session.map(partial(blocks_module.pid_and_square, 0.05), range(20), progress=False)
    assert [square for _, square in out] == [x * x for x in range(20)]
    ran = Counter(pid for pid, _ in out)
    assert len(ran) == 2 and os.getpid() in ran  # this process and its one worker
    assert min(ran.values()) >= 4, ran  # both took a share (each block 50 ms; the worker is up)


def test_a_sweep_that_ends_before_the_worker_is_up_runs_here_and_does_not_wait(blocks_module):
    start = time.perf_counter()
    with Executor("auto", workers=2).session() as session:
        out = session.map(partial(blocks_module.pid_and_square, 0.0), range(4), progress=False)
        processes = list(session._pool._processes.values())  # the worker being started
    elapsed = time.perf_counter() - start
    assert out == [(os.getpid(), x * x) for x in range(4)]
    assert elapsed < TINY_SESSION_S, elapsed
    assert processes and all(_gone(p) for p in processes)  # stopped, not left behind


def test_one_block_or_a_function_that_cannot_be_sent_runs_here_without_workers():
    with Executor("auto", workers=2).session() as session:
        assert session.map(abs, [-3], progress=False) == [3]
        assert session.map(lambda x: x + 1, [1, 2, 3], progress=False) == [2, 3, 4]
        assert session._pool is None  # no worker was started for either


def test_a_block_that_fails_once_is_run_again(auto_session, blocks_module, tmp_path):
    out = auto_session.map(partial(blocks_module.fail_first_attempt, str(tmp_path)), [2, 3, 5, 7], progress=False)
    assert out == [4, 9, 25, 49]
    assert Counter(text for _, text in blocks_module.markers(tmp_path)) == {"2": 2, "3": 2, "5": 2, "7": 2}


def test_a_block_that_fails_on_every_attempt_is_named(auto_session, blocks_module, tmp_path):
    with pytest.raises(SweepError, match=r"^demo: block 2 of 3 failed on every attempt \(3\): 7\. Last error: RuntimeError: block 7 always fails") as info:
        auto_session.map(partial(blocks_module.fail_on, str(tmp_path), 7), [6, 7, 8], desc="demo", progress=False)
    assert info.value.block_index == 1 and info.value.block_label == "7"
    assert Counter(text for _, text in blocks_module.markers(tmp_path))["7"] == 3


def test_a_worker_that_dies_gives_its_block_back(blocks_module, tmp_path):
    """The worker process is killed by its first block; that block and the rest are done
    (here, or in a new worker at the next sweep), and the sweep's numbers are whole."""
    with Executor("auto", workers=2).session() as session:
        function = partial(blocks_module.die_in_a_worker, os.getpid(), str(tmp_path))
        deadline = time.monotonic() + 60.0
        while not any(p.name.startswith(".died-") for p in tmp_path.iterdir()):  # until the worker took a block and died
            assert session.map(function, list(range(10)), progress=False) == [x * x for x in range(10)]
            assert time.monotonic() < deadline, "the worker never took a block"
        assert session.map(function, list(range(10)), progress=False) == [x * x for x in range(10)]


def test_dynamics_map_blocks_are_the_same_here_and_in_the_worker(auto_session, blocks_module):
    """The blocks of a 9 x 9 map of D, one row each, shared by this process and the worker
    (which rebuilds the robot and beam model from the blocks' plain data): every block's
    numbers are the serial ones, bit for bit."""
    robot = cmrobot.load("D")
    dynamics_map(robot, 9, executor=auto_session, rows_per_block=1)  # the worker builds its robot and beam model
    grid = maps._as_grid(robot, 9, 0.0, 0.0)
    reference = maps._reference_host(robot, grid)
    options = maps._map_options(Excitation(), DEFAULT_DAMPING, maps.DEFAULT_N_MODES, maps.DEFAULT_TRUNCATION_TARGET,
                                0.05, None)
    blocks, _ = maps._blocks(grid, 1, maps._common(robot, False, reference, options))
    shared = auto_session.map(blocks_module.pid_and_map_block, blocks, progress=False)
    assert len({pid for pid, _ in shared}) == 2  # this process and the worker each ran some
    for (_, result), block in zip(shared, blocks):
        alone = maps._map_block(block)
        for name, values in alone["values"].items():
            np.testing.assert_array_equal(result["values"][name], values, err_msg=name)


def test_dynamics_maps_on_auto_are_the_serial_numbers():
    """Two configurations on one auto session (the command line's default): the serial
    map's numbers, bit for bit, and the map says where it ran."""
    robots = {c: cmrobot.load(c) for c in "BD"}
    serial = {c: dynamics_map(r, 5) for c, r in robots.items()}
    with Executor("auto", workers=2).session() as session:
        auto = {c: dynamics_map(r, 5, executor=session, rows_per_block=1) for c, r in robots.items()}
    for config in robots:
        assert auto[config].settings["executor"] == "auto"
        for name in (*QUANTITIES, *maps.TRUNCATION):
            np.testing.assert_array_equal(getattr(auto[config], name), getattr(serial[config], name), err_msg=name)


def test_start_brings_the_worker_up_before_the_first_sweep(blocks_module):
    """``session.start()`` (the command line calls it before loading its models) starts the
    worker at once; the first sweep then shares its blocks with it from its first block."""
    with Executor("auto", workers=2).session() as session:
        session.start()
        deadline = time.monotonic() + 60.0
        while not all(hello.done() for hello in session._hellos):  # the worker says it is up
            assert time.monotonic() < deadline, "the started worker never came up"
            time.sleep(0.05)
        out = session.map(partial(blocks_module.pid_and_square, 0.1), range(6), progress=False)
        assert len({pid for pid, _ in out}) == 2


def test_closing_a_session_lets_its_worker_leave_without_leaking_semaphores(tmp_path):
    """A worker that made a semaphore (tqdm's lock, by a progress bar in a block) and is then
    stopped by ``terminate`` never unlinks it: Python's resource tracker warns "leaked semaphore
    objects" on the user's terminal at exit (seen after ``cmrobot cycle --executor auto``). An
    idle worker now leaves on the pool's sentinel, running its exit handlers. Run in a fresh
    interpreter: the warning is printed by its resource tracker as it exits."""
    script = tmp_path / "sweep.py"
    script.write_text(
        "import sys, time\n"
        f"sys.path.insert(0, {str(WORKERSIDE)!r})\n"
        "from functools import partial\n"
        "from executor_test_blocks import pid_under_a_progress_bar\n"
        "from cmrobot.executors import Executor\n"
        "if __name__ == '__main__':\n"
        "    with Executor('auto', workers=2).session() as session:\n"
        "        deadline = time.monotonic() + 60.0\n"
        "        while len({pid for pid, _ in session.map(partial(pid_under_a_progress_bar, 0.2), range(6), progress=False)}) < 2:\n"
        "            assert time.monotonic() < deadline, 'the worker never ran a block'\n"
        "    print('done')\n")
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "done"
    assert "leaked" not in run.stderr, run.stderr


def test_every_worker_of_a_larger_session_takes_blocks(blocks_module):
    """With three workers each worker process is known to be up by its own pid (sent as it
    starts), not by which process answered a hello task: one fast process used to answer
    several hellos while the others never counted as up, so they got no blocks (the session
    ran as this process and one worker) and were stopped as if still starting."""
    with Executor("auto", workers=4).session() as session:
        deadline = time.monotonic() + 120.0
        while True:
            out = session.map(partial(blocks_module.pid_and_square, 0.3), range(16), progress=False)
            assert [square for _, square in out] == [x * x for x in range(16)]
            pids = {pid for pid, _ in out}
            if len(pids) == 4:
                break
            assert time.monotonic() < deadline, f"only {len(pids)} processes took blocks: {pids}"
        assert session._ready == set(session._pool._processes) == pids - {os.getpid()}  # each worker known by its own pid
        processes = list(session._pool._processes.values())
    assert len(processes) == 3 and all(_gone(p) for p in processes)


def test_a_sweep_that_fails_while_a_worker_is_busy_leaks_no_semaphore(tmp_path):
    """A failed (or interrupted) sweep stops a worker in the middle of its block: it cannot run
    its exit handlers, so a semaphore it made would leak and Python's resource tracker would warn
    at exit (seen after Ctrl-C of ``cmrobot design``, whose blocks show quiet progress bars). The
    workers' tqdm lock is a thread lock, so nothing is left to leak. In a fresh interpreter."""
    script = tmp_path / "failing.py"
    script.write_text(
        "import os, sys, time\n"
        f"sys.path.insert(0, {str(WORKERSIDE)!r})\n"
        "from functools import partial\n"
        "from executor_test_blocks import fail_here_or_sleep_under_a_progress_bar, pid_under_a_progress_bar\n"
        "from cmrobot.errors import SweepError\n"
        "from cmrobot.executors import Executor\n"
        "if __name__ == '__main__':\n"
        "    with Executor('auto', workers=2, retries=0).session() as session:\n"
        "        deadline = time.monotonic() + 60.0\n"
        "        while len({pid for pid, _ in session.map(partial(pid_under_a_progress_bar, 0.2), range(6), progress=False)}) < 2:\n"
        "            assert time.monotonic() < deadline, 'the worker never ran a block'\n"
        "        try:\n"
        "            session.map(partial(fail_here_or_sleep_under_a_progress_bar, os.getpid(), 3.0), range(4), progress=False)\n"
        "        except SweepError:\n"
        "            print('failed')\n")
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "failed"
    assert "leaked" not in run.stderr, run.stderr
