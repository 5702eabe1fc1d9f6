"""``cmrobot serve``: the JSON HTTP API and the interactive page (FastAPI on uvicorn)."""

from __future__ import annotations

import argparse
import ipaddress
import os
import sys
import tempfile
from pathlib import Path

from cmrobot.errors import InputError

__all__ = ["add_commands", "is_loopback"]

DESCRIPTION = """\
Serve the cmrobot JSON API (/v1, OpenAPI docs at /docs) and the interactive page (/) with a
live Meshcat viewer. The API speaks SI units and radians (not the CLI's degrees): e.g.
  curl -s -X POST http://127.0.0.1:8000/v1/inertia -H 'content-type: application/json' \\
       -d '{"config": "D", "theta_rad": [0, 0.1745, 0.6981, 0], "host": true}'
Robots are cached per (configuration, parameters) in each worker process (each worker loads
A-D and builds their beam sections in the background when it starts); map jobs
(POST /v1/maps) are shared by all workers. Stop with Ctrl-C.
"""


def is_loopback(host: str) -> bool:
    """True for an address of this machine only (127.0.0.0/8, ::1, ``localhost``)."""
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return host.lower() == "localhost"


def _cmd_serve(args) -> int:
    try:
        import uvicorn

        import cmrobot.service  # noqa: F401  (fastapi, pydantic)
    except ImportError as exc:
        raise InputError(f"cmrobot serve cannot import {exc.name}, one of cmrobot's own dependencies: this environment's "
                         "install of cmrobot is incomplete; reinstall it here (from the repository: pip install .)") from exc
    from cmrobot.service.settings import ENV_SETTINGS, ServiceSettings

    if not 1 <= args.port <= 65535:
        raise InputError(f"--port {args.port} must be in 1..65535")
    if not 1 <= args.workers <= 64:
        raise InputError(f"--workers {args.workers} must be in 1..64")
    if not is_loopback(args.host):
        print(f"cmrobot serve: warning: --host {args.host} is not a loopback address: the API and the page are reachable "
              "from other machines, without authentication or encryption", file=sys.stderr)
    from threadpoolctl import threadpool_limits

    from cmrobot.executors import ONE_THREAD_ENV

    previous = {name: os.environ.get(name) for name in (ENV_SETTINGS, *ONE_THREAD_ENV)}
    # one BLAS / OpenMP thread per worker process, as the executors' workers have: the parallelism
    # is the worker processes and their computing threads (two BLAS threads each on top of them
    # oversubscribe the cores: the 10 000-pose /v1/inertia/batch took twice as long under load)
    os.environ.update(ONE_THREAD_ENV)  # read by the worker processes uvicorn starts
    with tempfile.TemporaryDirectory(prefix="cmrobot-serve-") as private, threadpool_limits(limits=1):
        settings = ServiceSettings(time_limit_s=args.time_limit_s, max_active_jobs=args.max_jobs,
                                   jobs_db=str(Path(private) / "jobs.sqlite"), warm_up=True)
        os.environ[ENV_SETTINGS] = settings.to_env()  # read by every worker's create_app()
        shown = f"[{args.host}]" if ":" in args.host else args.host
        print(f"cmrobot serve: http://{shown}:{args.port}/ (API /v1, docs /docs), {args.workers} worker process(es); "
              "Ctrl-C stops", file=sys.stderr)
        try:
            uvicorn.run("cmrobot.service.app:create_app", factory=True, host=args.host, port=args.port,
                        workers=args.workers, log_level="info", access_log=False)
        finally:  # main() may be called in-process again: leave the environment as it was
            for name, value in previous.items():
                if value is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = value
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register ``serve``."""
    p = sub.add_parser("serve", help="serve the JSON API and the interactive page (127.0.0.1 unless --host)",
                       description=DESCRIPTION, epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to listen on (default 127.0.0.1: this machine only; any other address prints a warning)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    p.add_argument("--workers", type=int, default=1,
                   help="uvicorn worker processes (default 1); each computes on its own core, with its own robot cache")
    p.add_argument("--time-limit-s", type=float, default=30.0,
                   help="per-request time limit of the computing endpoints [s] (default 30; over it: 503)")
    p.add_argument("--max-jobs", type=int, default=4, help="map jobs queued or running at once (default 4; one more: 429)")
    p.set_defaults(handler=_cmd_serve)
