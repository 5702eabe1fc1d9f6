"""Where the blocks of a sweep run: in this process, in worker processes, or on a Dask cluster.

A sweep (an inertia or dynamics map, the evaluations of a fit) is split into *blocks*
(e.g. a few grid rows each); :meth:`Executor.map` runs ``function(block)`` for every block
and returns the results in the order of the blocks, whatever order they finish in, so the
numbers do not depend on the executor. ``function`` and the blocks must be picklable for
``processes`` and ``dask`` (a module-level function; blocks of plain data: configuration
names, parameter dicts, angle arrays -- workers rebuild and cache their own robots, see
:func:`cmrobot.rigid.cache.robot_for`).

Blocks name themselves: a block with a ``label`` attribute (str) is quoted by that label
when it fails (say what it covers, e.g. ``"D: grid rows 40-79 of 101, theta2 10.5 to
27.9 deg"``); other blocks by a short ``repr``. A block that raises is run again up to
``retries`` times, then the sweep stops with a :class:`~cmrobot.errors.SweepError` naming
it (nothing is returned, so a caller writing through :class:`cmrobot.io.OutputDir`
commits nothing).

``auto`` (the command line's default for the dynamics maps, the pallet cycles and the design
search) runs the blocks in this process *and* in worker processes started in the background
at the first sweep: this process begins with the first block at once, and each worker takes
blocks as soon as it is up (it says so with its pid on a queue; imports done about a second or
two later), so the start-up of the workers is hidden behind the work instead of waited for; a
sweep that ends before any worker is up ran here alone. When the session ends, a worker still
starting is stopped (not waited for) and one that is up leaves on its own (milliseconds; its
exit handlers run). ``workers`` counts this process: on 2 CPUs, one worker process beside it.

``processes`` starts worker processes with *spawn*, not fork: a fork of a parent that
holds OpenBLAS / OpenMP thread pools (numpy, Pinocchio), a tqdm monitor thread or a Dask
client can deadlock in the child; spawned workers start clean and import cmrobot
themselves (about a second each, once per :meth:`Executor.session`). Each worker is
limited to one BLAS / OpenMP thread (threadpoolctl for the libraries already loaded,
environment variables for those loaded later): the parallelism is the processes. Dask
workers started by a nanny (``dask worker``, ``LocalCluster``) get the same limits from
Dask's ``distributed.nanny.pre-spawn-environ``.
"""

from __future__ import annotations

import logging
import os
import pickle
import reprlib
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from cmrobot.errors import CMRobotError, InputError, SweepError, no_workers_error
from cmrobot.progress import progress_bar

__all__ = ["CONNECT_TIMEOUT_S", "EXECUTORS", "LOCAL_DASK_CONFIG", "WORKERS_TIMEOUT_S", "Executor", "Session", "describe_block"]

#: The executor kinds.
EXECUTORS = ("serial", "auto", "processes", "dask")

#: How long to try to reach a Dask scheduler before giving up [s].
CONNECT_TIMEOUT_S = 5.0

#: How long a Dask cluster may have no worker (at the start or during a sweep) [s].
WORKERS_TIMEOUT_S = 10.0

#: Interval at which completed Dask futures are collected [s].
POLL_S = 0.01

#: Environment of a worker process: one BLAS / OpenMP thread each.
ONE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: Dask settings of a local cluster's workers. No statistical profiler (it samples the running
#: block's stack every 10 ms under the GIL: nothing here reads it). glibc's own malloc trim
#: threshold rather than the nanny's 64 KiB ``MALLOC_TRIM_THRESHOLD_``: a fixed threshold
#: also fixes glibc's mmap threshold, so every numpy temporary above 128 KiB is mapped and
#: unmapped afresh and page-faults -- a design evaluation in a process with that setting
#: took 7x the page faults and 3x the system time (18 000 against 2 600 per evaluation,
#: 0.046 s against 0.012 s). ``None`` unsets a variable of ``pre-spawn-environ``. And slower
#: housekeeping -- the event-loop tick monitor every 1 s (not 20 ms), the system monitor
#: every 5 s (not 0.5 s), the workers' memory monitor every 1 s (not 0.1 s): an idle 2-worker
#: cluster cost 3.4 % of a core in this process (its scheduler) and 3.1 % in the workers,
#: 0.7 % and 0.5 % with these (blocks of a second or more never notice the later look).
LOCAL_DASK_CONFIG = {"distributed.worker.profile.enabled": False,
                     "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                     "distributed.admin.tick.interval": "1s", "distributed.admin.system-monitor.interval": "5s",
                     "distributed.worker.memory.monitor-interval": "1s"}


def describe_block(block: Any) -> str:
    """What a block covers: its ``label`` attribute, else a short ``repr``."""
    label = getattr(block, "label", None)
    return str(label) if label else reprlib.repr(block)


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class Executor:
    """How to run the blocks of a sweep.

    Attributes:
        kind: ``"serial"`` (this process), ``"auto"`` (this process and worker processes
            that join as soon as they are up), ``"processes"`` (a local process pool) or
            ``"dask"`` (Dask distributed).
        workers: Worker processes for ``processes`` and a local Dask cluster; for
            ``auto``, this process and its worker processes together (default: the
            number of CPUs).
        scheduler: Dask scheduler address ``tcp://HOST:PORT``; None: a ``LocalCluster``
            is started on 127.0.0.1 for the run.
        retries: How many times a failed block is run again before the sweep fails.
    """

    kind: str = "serial"
    workers: int | None = None
    scheduler: str | None = None
    retries: int = 2

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise InputError(f"executor {self.kind!r} must be one of {', '.join(EXECUTORS)}")
        if self.workers is not None and not (isinstance(self.workers, int) and 1 <= self.workers <= 256):
            raise InputError(f"workers = {self.workers!r} must be an integer in [1, 256]")
        if self.scheduler is not None and self.kind != "dask":
            raise InputError(f"a scheduler address ({self.scheduler!r}) needs executor 'dask', not {self.kind!r}")
        if self.scheduler is not None:
            _check_address(self.scheduler)
        if self.scheduler is not None and self.workers is not None:
            raise InputError(f"workers = {self.workers} applies to a local cluster; the workers of the scheduler "
                             f"{self.scheduler} are the ones started there with `dask worker`")
        if not (isinstance(self.retries, int) and 0 <= self.retries <= 10):
            raise InputError(f"retries = {self.retries!r} must be an integer in [0, 10]")

    @property
    def parallelism(self) -> int:
        """How many blocks this executor will run at once (before it is started: a remote
        Dask cluster counts as 1 unless ``workers`` is given; an open :class:`Session` knows)."""
        if self.kind == "serial":
            return 1
        if self.workers is not None:
            return self.workers
        return 1 if self.scheduler else _cpu_count()

    def map(self, function: Callable[[Any], Any], blocks: Sequence[Any], *, desc: str = "",
            progress: bool | None = None) -> list:
        """``[function(block) for block in blocks]``, run on this executor.

        Starts the workers (a process pool, a Dask client and perhaps a local cluster)
        and stops them again; use :meth:`session` to keep them for several sweeps.

        Args:
            function: Called once per block (picklable for processes / dask).
            blocks: The blocks, in order.
            desc: Label of the progress bar and of the errors.
            progress: Show a progress bar (None: only on a terminal).

        Raises:
            SweepError: a block failed on every attempt (the error names it).
        """
        with self.session() as session:
            return session.map(function, blocks, desc=desc, progress=progress)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """The executor's workers, started once for several sweeps (e.g. a fit's evaluations).

        Yields:
            A :class:`Session`: ``session.map(function, blocks, desc=, progress=)`` as
            :meth:`map`, on workers that stay up (and keep their cached robots) until the
            ``with`` block ends.

        Raises:
            InputError: the Dask scheduler cannot be reached within
                :data:`CONNECT_TIMEOUT_S`, or has no worker within :data:`WORKERS_TIMEOUT_S`.
        """
        if self.kind == "serial":
            session: Session = _SerialSession(self.retries)
        elif self.kind == "processes":
            session = _ProcessSession(self.workers or _cpu_count(), self.retries)
        elif self.kind == "auto":
            session = _AutoSession(self.workers or _cpu_count(), self.retries)
        else:
            session = _DaskSession(self.workers or _cpu_count(), self.scheduler, self.retries)
        try:
            yield session
        finally:
            session.close()


def _check_address(address: str) -> None:
    """InputError unless ``address`` is ``tcp://HOST:PORT``."""
    hint = "e.g. tcp://192.168.1.20:8786 (the address `dask scheduler` prints)"
    try:
        parts = urlsplit(str(address))
        port = parts.port
    except ValueError as exc:
        raise InputError(f"scheduler address {address!r} has a bad port; give tcp://HOST:PORT, {hint}") from exc
    if parts.scheme != "tcp" or not parts.hostname or port is None or parts.path not in ("", "/"):
        raise InputError(f"scheduler address {address!r} must be tcp://HOST:PORT, {hint}")


def _failure(desc: str, index: int, total: int, block: Any, attempts: int, exc: BaseException) -> SweepError:
    label = describe_block(block)
    return SweepError(
        f"{desc or 'sweep'}: block {index + 1} of {total} failed on every attempt ({attempts}): {label}. "
        f"Last error: {type(exc).__name__}: {exc}",
        block_index=index, block_label=label, attempts=attempts,
    )


class Session:
    """Started workers of an :class:`Executor` (from :meth:`Executor.session`).

    Attributes:
        kind: The executor kind.
        retries: Reruns of a failed block.
    """

    kind = ""

    def __init__(self, retries: int) -> None:
        self.retries = retries

    def map(self, function: Callable[[Any], Any], blocks: Sequence[Any], *, desc: str = "",
            progress: bool | None = None) -> list:
        """``[function(block) for block in blocks]`` on these workers (see :meth:`Executor.map`)."""
        raise NotImplementedError

    @property
    def parallelism(self) -> int:
        """How many blocks these workers run at once."""
        return 1

    def start(self) -> None:
        """Start the workers now rather than at the first sweep (``auto``: while the caller
        loads its models, so that they are up sooner); the other kinds start theirs when
        the session opens or when it first needs them."""

    def close(self) -> None:
        """Stop the workers (the ``with`` block of :meth:`Executor.session` does it)."""


class _SerialSession(Session):
    kind = "serial"

    def map(self, function, blocks, *, desc="", progress=None) -> list:
        blocks = list(blocks)
        out = []
        with progress_bar(total=len(blocks), desc=desc, unit="block", enabled=progress) as bar:
            for index, block in enumerate(blocks):
                for attempt in range(1, self.retries + 2):
                    try:
                        out.append(function(block))
                        break
                    except Exception as exc:
                        if attempt > self.retries:
                            raise _failure(desc, index, len(blocks), block, attempt, exc) from exc
                bar.update(1)
        return out


def _init_worker_process() -> None:
    """Start of a pool worker: Ctrl-C is the parent's, one BLAS / OpenMP thread, and tqdm's
    lock a thread lock: by default the first progress bar makes it a multiprocessing lock, a
    named semaphore that a worker stopped while it runs a block (Ctrl-C, a failed sweep) never
    unlinks -- Python's resource tracker then warns of "leaked semaphore objects" at exit. A
    worker's bars are its own (the blocks' are quiet), so a thread lock is all they need."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent cancels the pool on Ctrl-C
    os.environ.update(ONE_THREAD_ENV)  # libraries loaded later read these
    from threadpoolctl import threadpool_limits
    from tqdm import tqdm

    threadpool_limits(limits=1)  # libraries already loaded (numpy's OpenBLAS, Pinocchio's OpenMP)
    tqdm.set_lock(threading.RLock())


#: How long :meth:`_AutoSession.close` waits for the idle workers, all together, to leave on
#: their own [s] (it takes milliseconds; one still there after this is stopped).
IDLE_EXIT_S = 2.0


class WorkerLost(Exception):
    """Cause recorded for a block lost with a pool's worker process."""


class _ProcessSession(Session):
    kind = "processes"

    def __init__(self, workers: int, retries: int) -> None:
        super().__init__(retries)
        self.workers = workers
        self._pool = None

    @property
    def parallelism(self) -> int:
        return self.workers

    def _start_pool(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.close()
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_init_worker_process)
        return self._pool

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map(self, function, blocks, *, desc="", progress=None) -> list:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        blocks = list(blocks)
        try:
            pickle.dumps(function)
        except Exception as exc:
            raise InputError(f"{desc or 'sweep'}: the function {function!r} cannot be sent to worker processes ({exc}); "
                             f"use a module-level function of plain-data blocks, or executor 'serial'") from exc
        n = len(blocks)
        results: list = [None] * n
        attempts = [0] * n
        running: dict = {}
        pool = self._pool or self._start_pool()

        def submit(index: int) -> None:
            attempts[index] += 1
            running[pool.submit(function, blocks[index])] = index

        def retry_or_fail(index: int, exc: BaseException) -> None:
            if attempts[index] > self.retries:
                raise _failure(desc, index, n, blocks[index], attempts[index], exc) from exc
            submit(index)

        with progress_bar(total=n, desc=desc, unit="block", enabled=progress) as bar, _cancelling(running):
            for index in range(n):
                submit(index)
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                lost = []
                for future in done:
                    index = running.pop(future)
                    try:
                        results[index] = future.result()
                    except BrokenProcessPool:
                        lost.append(index)
                        continue
                    except Exception as exc:
                        retry_or_fail(index, exc)
                        continue
                    bar.update(1)
                if lost:  # a worker died (killed, out of memory): the pool is unusable, the unfinished blocks move to a new one
                    for future, index in running.items():
                        if future.done() and future.exception() is None:
                            results[index] = future.result()
                            bar.update(1)
                        else:
                            lost.append(index)
                    running.clear()
                    pool = self._start_pool()
                    for index in sorted(lost):
                        retry_or_fail(index, WorkerLost("a worker process died while the block was queued or running "
                                                        "(killed, or out of memory)"))
        return results


@contextmanager
def _cancelling(running: dict):
    """On leaving (a block failed, Ctrl-C), cancel the futures still queued in the pool."""
    try:
        yield
    finally:
        for future in running:
            future.cancel()


def _worker_pid() -> int:
    """A worker process's pid (a task that makes the pool start one more process)."""
    return os.getpid()


def _init_auto_worker(up) -> None:
    """Start of an auto session's worker: :func:`_init_worker_process`, then its pid on ``up``
    (a queue read by the session): the sign that this very process is up. A hello task's
    answer is not: one fast process may answer several while the others still start."""
    _init_worker_process()
    up.put(os.getpid())


def _picklable(function) -> bool:
    try:
        pickle.dumps(function)
    except Exception:
        return False
    return True


class _Shared:
    """The blocks of one sweep of an auto session, shared by this process's loop and the feeder thread."""

    def __init__(self, n: int) -> None:
        self.cv = threading.Condition()
        self.pending: deque[int] = deque(range(n))
        self.attempts = [0] * n
        self.results: list = [None] * n
        self.done = 0
        self.error: BaseException | None = None
        self.stop = False


class _AutoSession(Session):
    """This process runs blocks, and so does every worker process once it is up (module docstring).

    The worker processes are started at the first sweep of two or more blocks (``workers``
    - 1 of them, at most one fewer than the blocks); a feeder thread hands each worker that
    is up one block at a time, while this process takes the next block itself. A function
    that cannot be sent to a worker runs here alone.
    """

    kind = "auto"

    def __init__(self, workers: int, retries: int) -> None:
        super().__init__(retries)
        self.workers = workers
        self._pool = None
        self._hellos: set = set()
        self._up = None  # the queue on which each worker process says it is up (its pid)
        self._ready: set[int] = set()  # pids of the worker processes that are up
        self._inflight: set = set()  # futures of the blocks handed to the pool

    @property
    def parallelism(self) -> int:
        return self.workers

    def _start_pool(self, spawn: int):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("spawn")
        self._up = context.SimpleQueue()
        self._pool = ProcessPoolExecutor(max_workers=spawn, mp_context=context, initializer=_init_auto_worker,
                                         initargs=(self._up,))
        self._hellos = {self._pool.submit(_worker_pid) for _ in range(spawn)}  # one process started per submit
        self._ready, self._inflight = set(), set()
        return self._pool

    def _drain_up(self) -> None:
        """The pids the workers that came up since the last look have sent (:func:`_init_auto_worker`)."""
        while self._up is not None and not self._up.empty():
            self._ready.add(self._up.get())

    def start(self) -> None:
        if self._pool is None and self.workers > 1:
            self._start_pool(self.workers - 1)

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        self._drain_up()
        processes = dict(getattr(pool, "_processes", None) or {})  # pid -> process
        busy = any(not future.done() for future in self._inflight)  # a block no one waits for (a failed sweep)
        pool.shutdown(wait=False, cancel_futures=True)  # the pool's sentinels tell idle workers to leave
        # a worker that is up leaves on its sentinel and runs its exit handlers: a terminated one leaks the
        # semaphores it made (e.g. tqdm's lock of a progress bar) and the resource tracker warns at exit. The
        # pool sends no sentinel while a block still runs, so then, and for a worker still starting, every
        # worker is stopped at once; one that has not left within IDLE_EXIT_S (all of them together) too
        deadline = time.monotonic() + IDLE_EXIT_S
        for pid, process in processes.items():
            if busy or pid not in self._ready:
                process.terminate()
        for process in processes.values():
            process.join(timeout=max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.terminate()
        for process in processes.values():
            process.join(timeout=10.0)
        self._up, self._ready, self._inflight = None, set(), set()

    def map(self, function, blocks, *, desc="", progress=None) -> list:
        from threadpoolctl import threadpool_limits

        blocks = list(blocks)
        n = len(blocks)
        spawn = min(self.workers - 1, n - 1)
        if spawn < 1 or not _picklable(function):
            return _SerialSession(self.retries).map(function, blocks, desc=desc, progress=progress)
        shared = _Shared(n)
        pool = self._pool or self._start_pool(spawn)
        feeder = threading.Thread(target=self._feed, args=(pool, function, blocks, desc, shared), daemon=True,
                                  name="cmrobot-auto-feeder")
        # one BLAS / OpenMP thread here too while the workers run: the parallelism is the processes
        with progress_bar(total=n, desc=desc, unit="block", enabled=progress) as bar, threadpool_limits(limits=1):
            feeder.start()
            try:
                self._run_here(function, blocks, desc, shared, bar)
            finally:
                with shared.cv:
                    shared.stop = True
                    shared.cv.notify_all()
                feeder.join()
        return shared.results

    def _run_here(self, function, blocks, desc: str, shared: _Shared, bar) -> None:
        """Take the next block until every block is done (here or in a worker)."""
        n, shown = len(blocks), 0
        while True:
            with shared.cv:
                while not shared.pending and shared.done < n and shared.error is None:
                    shared.cv.wait(0.1)
                    bar.update(shared.done - shown)
                    shown = shared.done
                if shared.error is not None:
                    raise shared.error
                if shared.done == n:
                    bar.update(n - shown)
                    return
                index = shared.pending.popleft()
                shared.attempts[index] += 1
            try:
                result = function(blocks[index])
            except Exception as exc:
                with shared.cv:
                    if shared.attempts[index] > self.retries:
                        raise _failure(desc, index, n, blocks[index], shared.attempts[index], exc) from exc
                    shared.pending.appendleft(index)
                continue
            with shared.cv:
                shared.results[index] = result
                shared.done += 1
                shared.cv.notify_all()
            bar.update(shared.done - shown)
            shown = shared.done

    def _feed(self, pool, function, blocks, desc: str, shared: _Shared) -> None:
        """The feeder thread: one block at a time to each worker that is up, results and retries back."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        running: dict = {}
        try:
            while True:
                with shared.cv:
                    if shared.stop or shared.error is not None:
                        return
                    self._drain_up()
                    while shared.pending and len(running) < len(self._ready):
                        index = shared.pending.popleft()
                        shared.attempts[index] += 1
                        future = pool.submit(function, blocks[index])
                        running[future] = index
                        self._inflight.add(future)
                waiting = set(running) | self._hellos
                if not waiting:
                    with shared.cv:
                        shared.cv.wait(0.1)
                    continue
                done, _ = wait(waiting, timeout=0.1, return_when=FIRST_COMPLETED)
                for future in done:
                    if future in self._hellos:  # a process started (its pid comes on the up queue)
                        self._hellos.discard(future)
                        continue
                    index = running.pop(future)
                    self._inflight.discard(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:  # a worker died: the blocks it had go back, this process carries on
                        self._give_back(shared, [index, *running.values()], desc, blocks)
                        running.clear()
                        self._pool, self._hellos, self._ready, self._up = None, set(), set(), None
                        pool.shutdown(wait=False, cancel_futures=True)
                        return
                    except Exception as exc:
                        self._give_back(shared, [index], desc, blocks, exc)
                        continue
                    with shared.cv:
                        shared.results[index] = result
                        shared.done += 1
                        shared.cv.notify_all()
        finally:
            for future in running:
                future.cancel()

    def _give_back(self, shared: _Shared, indices: list, desc: str, blocks, exc: BaseException | None = None) -> None:
        """Blocks a worker failed (or lost) back to the front of the queue, or the sweep's error after the last attempt."""
        with shared.cv:
            for index in sorted(indices, reverse=True):
                if shared.attempts[index] > self.retries:
                    cause = exc or WorkerLost("a worker process died while the block was queued or running (killed, or out of memory)")
                    error = _failure(desc, index, len(blocks), blocks[index], shared.attempts[index], cause)
                    error.__cause__ = cause
                    shared.error = shared.error or error
                else:
                    shared.pending.appendleft(index)
            shared.cv.notify_all()


class _DaskSession(Session):
    kind = "dask"

    @property
    def parallelism(self) -> int:
        """The cluster's worker threads now (at least 1)."""
        workers = self.client.scheduler_info().get("workers", {})
        return max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))

    def __init__(self, workers: int, scheduler: str | None, retries: int) -> None:
        import dask
        from distributed import Client, LocalCluster
        from distributed import TimeoutError as DaskTimeout

        super().__init__(retries)
        self.cluster = None
        self.address = scheduler
        if scheduler is not None:
            try:
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            except (OSError, DaskTimeout) as exc:
                raise InputError(
                    f"cannot reach the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT_S:g} s ({exc}). Start one "
                    f"with `dask scheduler` (it prints its tcp://HOST:PORT) and workers with `dask worker tcp://HOST:PORT`, "
                    f"or leave out --scheduler to run a local cluster"
                ) from exc
        else:
            with dask.config.set(LOCAL_DASK_CONFIG):  # read by the scheduler, the client and the nannies as they start
                try:
                    self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                                dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
                except Exception as exc:
                    raise CMRobotError(f"could not start a local Dask cluster of {workers} workers on 127.0.0.1: {exc}") from exc
                try:
                    self.client = Client(self.cluster, set_as_default=False)
                except Exception:
                    self.cluster.close()
                    raise
            self.address = self.cluster.scheduler_address
        try:
            self.client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
        except DaskTimeout as exc:
            self.close()
            raise InputError(f"the Dask scheduler at {self.address} has no worker after {WORKERS_TIMEOUT_S:g} s; start some "
                             f"with `dask worker {self.address}`") from exc

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def _worker_count(self) -> int:
        try:
            return len(self.client.nthreads())
        except OSError as exc:
            raise CMRobotError(f"lost the connection to the Dask scheduler at {self.address}: {exc}") from exc

    def map(self, function, blocks, *, desc="", progress=None) -> list:
        from distributed import as_completed

        blocks = list(blocks)
        n = len(blocks)
        futures = [self.client.submit(function, block, retries=self.retries, pure=False) for block in blocks]
        position = {future.key: index for index, future in enumerate(futures)}
        results: list = [None] * n
        remaining = set(futures)
        completed = as_completed(futures, loop=self.client.loop)
        looked, workerless_since = time.monotonic(), None
        try:
            with progress_bar(total=n, desc=desc, unit="block", enabled=progress) as bar:
                while remaining:
                    done = completed.next_batch(block=False)
                    for future in done:
                        remaining.discard(future)
                        index = position[future.key]
                        if future.cancelled():
                            raise CMRobotError(f"{desc or 'sweep'}: Dask cancelled block {index + 1} of {n} "
                                               f"({describe_block(blocks[index])}); is the scheduler at {self.address} still running?")
                        try:
                            results[index] = future.result()
                        except Exception as exc:
                            raise _failure(desc, index, n, blocks[index], self.retries + 1, exc) from exc
                        bar.update(1)
                    if done:
                        workerless_since = None
                        continue
                    time.sleep(POLL_S)
                    if time.monotonic() - looked < 1.0:
                        continue
                    looked = time.monotonic()  # a look at the workers every second: none for long is an error, not a hang
                    if self._worker_count():
                        workerless_since = None
                    elif workerless_since is None:
                        workerless_since = looked
                    elif looked - workerless_since > WORKERS_TIMEOUT_S:
                        raise no_workers_error(desc, self.address, WORKERS_TIMEOUT_S, len(remaining), n)
        finally:
            if remaining:
                self.client.cancel(list(remaining))
        return results
