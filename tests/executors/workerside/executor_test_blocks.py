"""Block functions that the executor tests send to worker processes.

Workers import this module by name: the tests put its folder on ``sys.path`` (inherited by
spawned processes) and on ``PYTHONPATH`` (the ``dask worker`` subprocesses). Test modules
themselves cannot be imported in another process under pytest's ``--import-mode=importlib``.
Every function leaves a marker file per attempt, so a test sees which process ran what.
"""

from __future__ import annotations

import functools
import os
import time
import uuid
from pathlib import Path

from cmrobot.executors import describe_block


def _mark(marker_dir, text: str) -> None:
    """A file ``<pid>-<random>`` holding ``text``, written atomically (a reader never sees it half-written)."""
    path = Path(marker_dir) / f"{os.getpid()}-{uuid.uuid4().hex}"
    partial = path.with_name("." + path.name)
    partial.write_text(text)
    partial.rename(path)


def markers(marker_dir) -> list[tuple[int, str]]:
    """(pid, text) of every marker written so far."""
    return [(int(p.name.split("-")[0]), p.read_text()) for p in Path(marker_dir).iterdir() if not p.name.startswith(".")]


def pid_after(delay_s):
    """This process's pid, after ``delay_s``."""
    time.sleep(delay_s)
    return os.getpid()


def sleep_then_square(marker_dir, item):
    """``x * x`` of ``item = (x, delay_s)`` after sleeping ``delay_s`` (blocks finish out of
    order); marks ``"end <x> <time_ns>"`` when done."""
    x, delay_s = item
    time.sleep(delay_s)
    _mark(marker_dir, f"end {x} {time.time_ns()}")
    return x * x


def fail_first_attempt(marker_dir, x):
    """``x * x``, but the first attempt at each ``x`` raises: a transient failure."""
    _mark(marker_dir, str(x))
    try:
        (Path(marker_dir) / f".attempted-{x}").open("x").close()
    except FileExistsError:
        return x * x
    raise RuntimeError(f"the first attempt at {x} fails on purpose")


def fail_on(marker_dir, bad, x):
    """``x * x``, except that block ``bad`` raises on every attempt."""
    _mark(marker_dir, str(x))
    if x == bad:
        raise RuntimeError(f"block {x} always fails")
    return x * x


def record_then(function, marker_dir, delay_s, block):
    """Mark the block (its label), sleep ``delay_s``, then ``function(block)``."""
    _mark(marker_dir, describe_block(block))
    time.sleep(delay_s)
    return function(block)


class Slowed:
    """An executor session whose blocks each leave a marker and wait ``delay_s`` first (so that
    a test can act while a block is running); otherwise the session's own ``map``."""

    def __init__(self, session, marker_dir, delay_s: float) -> None:
        self.session, self.marker_dir, self.delay_s = session, str(marker_dir), delay_s

    @property
    def kind(self) -> str:
        return self.session.kind

    def map(self, function, blocks, *, desc="", progress=None):
        slowed = functools.partial(record_then, function, self.marker_dir, self.delay_s)
        return self.session.map(slowed, blocks, desc=desc, progress=progress)


def pid_and_square(delay_s, x):
    """``(pid, x * x)`` after sleeping ``delay_s``: which process ran block ``x``."""
    time.sleep(delay_s)
    return os.getpid(), x * x


def die_in_a_worker(parent_pid, marker_dir, x):
    """``x * x``; the first attempt at ``x`` that runs in a worker process (not ``parent_pid``)
    kills that process, as the out-of-memory killer would."""
    _mark(marker_dir, str(x))
    time.sleep(0.05)
    if os.getpid() != parent_pid:
        try:
            (Path(marker_dir) / f".died-{x}").open("x").close()
        except FileExistsError:
            return x * x
        os.kill(os.getpid(), 9)
    return x * x


def pid_and_map_block(block):
    """``(pid, cmrobot.dynamics.maps._map_block(block))``: which process ran a dynamics-map block."""
    from cmrobot.dynamics.maps import _map_block

    return os.getpid(), _map_block(block)


def worker_settings() -> tuple:
    """The worker's allocator, thread and Dask housekeeping settings (what a local cluster sets)."""
    import dask

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS"),
            dask.config.get("distributed.worker.profile.enabled"), dask.config.get("distributed.admin.tick.interval"),
            dask.config.get("distributed.worker.memory.monitor-interval"))


def pid_under_a_progress_bar(delay_s, item):
    """(pid, item) after ``delay_s`` inside a (quiet) progress bar: tqdm makes a multiprocessing lock,
    a semaphore, in the process that runs the block."""
    from cmrobot.progress import progress_bar

    with progress_bar(total=1, desc="block", enabled=False):
        time.sleep(delay_s)
    return os.getpid(), item


def fail_here_or_sleep_under_a_progress_bar(parent_pid, delay_s, item):
    """Raise in the process ``parent_pid``; elsewhere (a worker) sleep ``delay_s`` inside a quiet
    progress bar and return (pid, item): a sweep that fails while a worker is busy."""
    if os.getpid() == parent_pid:
        raise ValueError(f"block {item} fails in the parent")
    return pid_under_a_progress_bar(delay_s, item)
