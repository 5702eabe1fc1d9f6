"""The limits a service instance runs with (one frozen dataclass, passed to every worker)."""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass

from cmrobot.errors import InputError

__all__ = ["ENV_SETTINGS", "ServiceSettings"]

#: Environment variable through which ``cmrobot serve`` hands the settings (JSON) to the
#: uvicorn worker processes it starts.
ENV_SETTINGS = "CMROBOT_SERVICE_SETTINGS"


@dataclass(frozen=True)
class ServiceSettings:
    """Limits of one service instance.

    Attributes:
        time_limit_s: Per-request time limit of the computing endpoints [s]; a request
            still running then is answered 503 (its result is discarded). Poses, their
            inertia and slider limits on an already loaded robot are computed at once
            (well under a millisecond of bounded work) and not timed.
        max_body_bytes: Largest request body accepted [bytes]; larger: 413.
        compute_threads: Threads per worker process that run the computations (each
            has its own copy of a robot's Pinocchio data and closure solver).
        robot_cache_size: Robots (configuration, parameter set) kept per process.
        max_active_jobs: Map jobs queued or running at once, over all worker processes;
            one more: 429.
        max_kept_jobs: Finished jobs kept for ``GET /v1/jobs/{id}`` (oldest dropped first).
        jobs_db: SQLite file of the job table, shared by the worker processes; None:
            a private temporary folder is made when the app starts and removed at shutdown.
        warm_up: At start, load configurations A-D and build their beam sections in a
            background thread, so that the first requests do not pay for it (~2 s).
    """

    time_limit_s: float = 30.0
    max_body_bytes: int = 2 * 1024 * 1024
    compute_threads: int = 4
    robot_cache_size: int = 8
    max_active_jobs: int = 4
    max_kept_jobs: int = 32
    jobs_db: str | None = None
    warm_up: bool = False

    def __post_init__(self) -> None:
        checks = (
            ("time_limit_s", 1e-3, 3600.0),
            ("max_body_bytes", 1024, 64 * 1024 * 1024),
            ("compute_threads", 1, 64),
            ("robot_cache_size", 1, 256),
            ("max_active_jobs", 1, 1024),
            ("max_kept_jobs", 1, 10_000),
        )
        for name, lower, upper in checks:
            value = getattr(self, name)
            kind = float if name == "time_limit_s" else int
            if isinstance(value, bool) or not isinstance(value, (int, float) if kind is float else int) or not lower <= value <= upper:
                raise InputError(f"service setting {name} = {value!r} must be {'a number' if kind is float else 'an integer'} "
                                 f"in [{lower:g}, {upper:g}]")

    def to_env(self) -> str:
        """JSON text for :data:`ENV_SETTINGS`."""
        return json.dumps(dataclasses.asdict(self))

    @classmethod
    def from_env(cls) -> ServiceSettings:
        """The settings in :data:`ENV_SETTINGS`, or the defaults when it is not set."""
        text = os.environ.get(ENV_SETTINGS)
        if not text:
            return cls()
        try:
            values = json.loads(text)
            return cls(**values)
        except (ValueError, TypeError) as exc:
            raise InputError(f"environment variable {ENV_SETTINGS} = {text!r} is not valid service settings: {exc}") from exc
