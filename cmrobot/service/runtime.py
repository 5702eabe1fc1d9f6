"""What one worker process of the service holds: the robot cache, the computing threads
with the per-request time limit, and the job queue."""

from __future__ import annotations

import asyncio
import functools
import logging
import shutil
import tempfile
import threading
import time
from pathlib import Path

from cmrobot.service.errors import TimeLimitExceeded
from cmrobot.service.jobs import JobRunner, JobStore
from cmrobot.service.maps import run_map
from cmrobot.service.robots import RobotCache
from cmrobot.service.settings import ServiceSettings

__all__ = ["Runtime"]

_LOG = logging.getLogger("cmrobot.service")


class Runtime:
    """The state of one app instance (one per worker process).

    Args:
        settings: The limits.
    """

    def __init__(self, settings: ServiceSettings) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.settings = settings
        self.robots = RobotCache(settings.robot_cache_size)
        self._pool = ThreadPoolExecutor(max_workers=settings.compute_threads, thread_name_prefix="cmrobot-compute")
        self._private_dir: str | None = None
        self._stopping = threading.Event()
        self._warm_thread: threading.Thread | None = None
        self.jobs: JobStore | None = None
        self.runner: JobRunner | None = None
        self._started_s: float | None = None  # time.monotonic() at start()

    def start(self) -> None:
        """Open the job table (a private temporary one unless ``settings.jobs_db``) and
        start this process's job thread."""
        self._started_s = time.monotonic()
        path = self.settings.jobs_db
        if path is None:
            self._private_dir = tempfile.mkdtemp(prefix="cmrobot-service-")
            path = str(Path(self._private_dir) / "jobs.sqlite")
        self.jobs = JobStore(path, max_active=self.settings.max_active_jobs, max_kept=self.settings.max_kept_jobs)
        self.runner = JobRunner(self.jobs, run_map)
        if self.settings.warm_up:
            self._warm_thread = threading.Thread(target=self._warm_up, name="cmrobot-warm-up", daemon=True)
            self._warm_thread.start()

    @property
    def uptime_s(self) -> float:
        """Time since :meth:`start` [s] (0 before it)."""
        return 0.0 if self._started_s is None else time.monotonic() - self._started_s

    def _warm_up(self) -> None:
        """Load A-D into the cache and run one modal analysis of each (the beam sections are
        computed once per process); a failure here only costs the first requests time."""
        from cmrobot.dynamics.vibration import natural_frequencies
        from cmrobot.rigid.build import CONFIGURATIONS
        from cmrobot.service.robots import solve_fresh

        try:
            for config in CONFIGURATIONS:  # the robots first (fast), then their beam sections
                self.robots.workspace(config)
            for config in CONFIGURATIONS:
                if self._stopping.is_set():
                    return
                with self.robots.robot(config, {}) as robot:
                    middle = 0.5 * (robot.workspace.host_lower_rad + robot.workspace.host_upper_rad)
                    natural_frequencies(robot, solve_fresh(robot, middle, host=True), n_modes=1)
        except Exception:
            _LOG.exception("warm-up failed")

    def stop(self) -> None:
        """Stop the warm-up (after its current configuration), the job thread and the
        computing threads; remove the private job table."""
        self._stopping.set()
        if self._warm_thread is not None:
            self._warm_thread.join(timeout=60)
        if self.runner is not None:
            self.runner.stop()
        self._pool.shutdown(wait=False, cancel_futures=True)
        if self._private_dir is not None:
            shutil.rmtree(self._private_dir, ignore_errors=True)

    async def quick(self, function, robots, body):
        """``function(robots, body)`` of a light endpoint (a pose, its inertia, slider limits:
        well under a millisecond of work on a cached robot): computed at once on the event
        loop when the robot of ``body`` is loaded, else on a computing thread (loading takes
        0.1-2 s), within the time limit."""
        if robots.loaded(body.config, body.params, **body.robot_options()):
            return function(robots, body)
        return await self.compute(function, robots, body)

    async def compute(self, function, *args, **kwargs):
        """``function(*args, **kwargs)`` on a computing thread, within the time limit.

        Raises:
            TimeLimitExceeded: it did not finish within ``settings.time_limit_s`` (it is
                left to finish on its thread; its result is discarded).
        """
        loop = asyncio.get_running_loop()
        future = loop.run_in_executor(self._pool, functools.partial(function, *args, **kwargs))
        try:
            return await asyncio.wait_for(future, self.settings.time_limit_s)
        except asyncio.TimeoutError:
            raise TimeLimitExceeded(
                f"the computation took longer than this server's per-request limit of {self.settings.time_limit_s:g} s; "
                "ask for less work (fewer modes, time steps or a coarser grid) or run it in-process"
            ) from None
