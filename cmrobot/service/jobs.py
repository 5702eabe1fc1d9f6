"""Long computations as jobs: a bounded queue shared by the worker processes.

``POST /v1/maps`` answers at once with a job id; the job runs in a thread of the worker
process that accepted it (one job at a time per process), and any worker answers
``GET /v1/jobs/{id}``: the job table is a small SQLite database in a folder private to the
server (never a path a client names), so that ``cmrobot serve --workers N`` shares it.
A job's state goes ``queued`` -> ``running`` (with ``progress`` in [0, 1]) -> ``done``
(with its result), ``failed`` (with the error's message) or ``cancelled`` (asked with
``POST /v1/jobs/{id}/cancel``; the job is kept); ``DELETE /v1/jobs/{id}`` removes a job
(cancelling it first when it is queued or running). The job does not
depend on the connection that made it: a client that goes away leaves it running to its
end. A job whose worker process died is reported ``failed``.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import re
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable
from contextlib import closing

from cmrobot.errors import CMRobotError
from cmrobot.service.jsonout import encode_json

__all__ = ["JobCancelled", "JobQueueFull", "JobRunner", "JobStore"]

_LOG = logging.getLogger("cmrobot.service")
#: Job ids are 16 lowercase hex digits; anything else is unknown without a look-up.
JOB_ID = re.compile(r"^[0-9a-f]{16}$")
ACTIVE = ("queued", "running")
FINISHED = ("done", "failed", "cancelled")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY, kind TEXT NOT NULL, state TEXT NOT NULL, progress REAL NOT NULL,
    message TEXT, request TEXT NOT NULL, result TEXT, pid INTEGER NOT NULL,
    created_s REAL NOT NULL, updated_s REAL NOT NULL, cancel INTEGER NOT NULL DEFAULT 0
)
"""


class JobQueueFull(CMRobotError):
    """As many jobs as allowed are queued or running."""


class JobCancelled(Exception):
    """Raised inside a job when its cancellation was asked for."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _orphan_message(pid: int) -> str:
    return f"the worker process (pid {pid}) that ran this job exited"


class JobStore:
    """The job table.

    Args:
        path: SQLite file (created if missing).
        max_active: Jobs queued or running at once, over every process using ``path``.
        max_kept: Finished jobs kept; the oldest are dropped when a job is submitted.
    """

    def __init__(self, path, *, max_active: int, max_kept: int) -> None:
        self.path = str(path)
        self.max_active = max_active
        self.max_kept = max_kept
        with closing(self._connect()) as db:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute(_SCHEMA)

    def _connect(self) -> sqlite3.Connection:
        db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        db.row_factory = sqlite3.Row
        return db

    def _active_count(self, db) -> int:
        """Jobs queued or running in a live process; those of a dead process are marked failed."""
        active = 0
        for row in db.execute("SELECT id, pid FROM jobs WHERE state IN (?, ?)", ACTIVE).fetchall():
            if _alive(row["pid"]):
                active += 1
            else:
                db.execute("UPDATE jobs SET state = 'failed', message = ?, updated_s = ? WHERE id = ?",
                           (_orphan_message(row["pid"]), time.time(), row["id"]))
        return active

    def submit(self, kind: str, request: dict) -> str:
        """Record a new queued job of this process and return its id.

        Raises:
            JobQueueFull: ``max_active`` jobs are queued or running already.
        """
        now = time.time()
        with closing(self._connect()) as db:
            db.execute("BEGIN IMMEDIATE")
            try:
                active = self._active_count(db)
                if active >= self.max_active:
                    raise JobQueueFull(f"{active} jobs are queued or running, the most this server accepts "
                                       f"({self.max_active}); retry when one has finished (GET /v1/jobs)")
                job_id = secrets.token_hex(8)
                db.execute("INSERT INTO jobs (id, kind, state, progress, request, pid, created_s, updated_s) "
                           "VALUES (?, ?, 'queued', 0.0, ?, ?, ?, ?)", (job_id, kind, json.dumps(request), os.getpid(), now, now))
                finished = db.execute(f"SELECT id FROM jobs WHERE state IN ({','.join('?' * len(FINISHED))}) "
                                      "ORDER BY updated_s DESC", FINISHED).fetchall()
                for row in finished[self.max_kept:]:
                    db.execute("DELETE FROM jobs WHERE id = ?", (row["id"],))
                db.execute("COMMIT")
            except BaseException:
                db.execute("ROLLBACK")
                raise
        return job_id

    def update(self, job_id: str, **fields) -> None:
        """Set columns of a job (``result`` is given as a JSON-ready object)."""
        if "result" in fields:
            fields["result"] = encode_json(fields["result"]).decode("utf-8")
        fields["updated_s"] = time.time()
        columns = ", ".join(f"{name} = ?" for name in fields)
        with closing(self._connect()) as db:
            db.execute(f"UPDATE jobs SET {columns} WHERE id = ?", (*fields.values(), job_id))

    def get(self, job_id: str, *, with_result: bool = True) -> dict | None:
        """The job's state document, or None for an unknown id."""
        if not JOB_ID.match(job_id):
            return None
        with closing(self._connect()) as db:
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else self._document(row, with_result)

    def counts(self) -> dict[str, int]:
        """Jobs per active state, ``{"queued": n, "running": m}``, of live processes only
        (read-only: a dead process's jobs are marked failed by the next submission)."""
        counts = dict.fromkeys(ACTIVE, 0)
        with closing(self._connect()) as db:
            for row in db.execute("SELECT state, pid FROM jobs WHERE state IN (?, ?)", ACTIVE).fetchall():
                if _alive(row["pid"]):
                    counts[row["state"]] += 1
        return counts

    def list(self) -> list[dict]:
        """Every job kept, newest first, without results."""
        with closing(self._connect()) as db:
            rows = db.execute("SELECT * FROM jobs ORDER BY created_s DESC").fetchall()
        return [self._document(row, False) for row in rows]

    def cancel(self, job_id: str) -> dict | None:
        """Ask for a job to stop: a queued job is cancelled at once, a running one at its
        next block; a finished one is left as it is. Returns its state (None: unknown id)."""
        if not JOB_ID.match(job_id):
            return None
        with closing(self._connect()) as db:
            db.execute("UPDATE jobs SET cancel = 1 WHERE id = ? AND state IN (?, ?)", (job_id, *ACTIVE))
            db.execute("UPDATE jobs SET state = 'cancelled', message = 'cancelled before it started', updated_s = ? "
                       "WHERE id = ? AND state = 'queued'", (time.time(), job_id))
        return self.get(job_id, with_result=False)

    def delete(self, job_id: str) -> bool:
        """Remove a job from the table (a queued or running one is cancelled: it stops at its
        next block and its result is not kept). False: unknown id."""
        if not JOB_ID.match(job_id):
            return False
        with closing(self._connect()) as db:
            return db.execute("DELETE FROM jobs WHERE id = ?", (job_id,)).rowcount > 0

    def cancel_requested(self, job_id: str) -> bool:
        """Whether job ``job_id`` is to stop: its cancellation was asked for, or it was removed."""
        with closing(self._connect()) as db:
            row = db.execute("SELECT cancel FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return row is None or bool(row["cancel"])

    @staticmethod
    def _document(row, with_result: bool) -> dict:
        state, message = row["state"], row["message"]
        if state in ACTIVE and not _alive(row["pid"]):
            state, message = "failed", _orphan_message(row["pid"])
        doc = {
            "id": row["id"], "kind": row["kind"], "state": state, "progress": row["progress"], "message": message,
            "cancel_requested": bool(row["cancel"]), "created_s": row["created_s"], "updated_s": row["updated_s"], "request": json.loads(row["request"]),
        }
        if with_result and state == "done":
            doc["result"] = json.loads(row["result"])
        return doc


class JobRunner:
    """Runs this process's jobs one after the other in a background thread.

    Args:
        store: The job table.
        run: ``run(request, progress, cancelled) -> result``: computes a job;
            ``progress(fraction)`` records progress, ``cancelled()`` tells whether to stop
            (then raise :class:`JobCancelled`).
    """

    def __init__(self, store: JobStore, run: Callable) -> None:
        self.store = store
        self._run = run
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._loop, name="cmrobot-jobs", daemon=True)
        self._stopping = threading.Event()
        self._thread.start()

    def submit(self, job_id: str, request, *, run: Callable | None = None) -> None:
        """Queue job ``job_id`` (already in the store) with its validated request, computed
        by ``run`` (same signature as the runner's; default: the runner's own)."""
        self._queue.put((job_id, request, run or self._run))

    def stop(self, timeout_s: float = 10.0) -> None:
        """Stop after the current job's next block; jobs still queued stay queued (and are
        reported failed once this process has exited)."""
        self._stopping.set()
        self._queue.put(None)
        self._thread.join(timeout_s)

    def _loop(self) -> None:
        while True:
            item = self._queue.get()
            if item is None or self._stopping.is_set():
                return
            self._execute(*item)

    def _execute(self, job_id: str, request, run: Callable) -> None:
        store = self.store
        if store.cancel_requested(job_id):
            store.update(job_id, state="cancelled", message="cancelled before it started")
            return
        store.update(job_id, state="running")

        def cancelled() -> bool:
            return self._stopping.is_set() or store.cancel_requested(job_id)

        try:
            result = run(request, lambda fraction: store.update(job_id, progress=float(fraction)), cancelled)
        except JobCancelled:
            store.update(job_id, state="cancelled", message="cancelled while running")
        except CMRobotError as exc:
            store.update(job_id, state="failed", message=str(exc))
        except Exception:  # the job fails, the server keeps serving; the traceback goes to the log only
            _LOG.exception("job %s failed", job_id)
            store.update(job_id, state="failed", message="internal error while computing the job (see the server log)")
        else:
            store.update(job_id, state="done", progress=1.0, result=result)
