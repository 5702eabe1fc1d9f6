"""Where the blocks of a sweep run: in this process, in worker processes, or on a Dask cluster.

A sweep (an inertia or dynamics map, the evaluations of a fit) is split into *blocks*
(e.g. a few grid rows each); :meth:`Executor.map` runs ``function(block)`` for every block
and returns the results in the order of the blocks, whatever order they finish in, so the
numbers do not depend on the executor. ``function`` and the blocks must be picklable for
``processes`` and ``dask`` (a module-level function; blocks of plain data: configuration
names, parameter dicts, angle arrays -- workers rebuild and cache their own robots).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from cmrobot.errors import InputError
from cmrobot.progress import progress_bar

__all__ = ["EXECUTORS", "Executor"]

#: The executor kinds.
EXECUTORS = ("serial", "processes", "dask")


@dataclass(frozen=True)
class Executor:
    """How to run the blocks of a sweep.

    Attributes:
        kind: ``"serial"`` (this process), ``"processes"`` (a local process pool) or
            ``"dask"`` (Dask distributed).
        workers: Worker processes for ``processes`` and a local Dask cluster (default:
            the number of CPUs).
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
        if not (isinstance(self.retries, int) and 0 <= self.retries <= 10):
            raise InputError(f"retries = {self.retries!r} must be an integer in [0, 10]")

    def map(self, function: Callable[[Any], Any], blocks: Sequence[Any], *, desc: str = "",
            progress: bool | None = None) -> list:
        """``[function(block) for block in blocks]``, run on this executor.

        Args:
            function: Called once per block (picklable for processes / dask).
            blocks: The blocks, in order.
            desc: Label of the progress bar.
            progress: Show a progress bar (None: only on a terminal).
        """
        blocks = list(blocks)
        if self.kind == "serial":
            return _serial(function, blocks, desc, progress, self.retries)
        raise InputError(f"executor {self.kind!r} is not available yet")


def _serial(function, blocks: list, desc: str, progress: bool | None, retries: int) -> list:
    out = []
    with progress_bar(total=len(blocks), desc=desc, unit="block", enabled=progress) as bar:
        for block in blocks:
            out.append(function(block))
            bar.update(1)
    return out
