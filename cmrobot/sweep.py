"""One sweep engine: a sweep is a function of one block of points; the engine runs the
blocks on an executor and does the rest -- progress, cancellation, resume, and results
streamed to disk.

:func:`run_sweep` yields ``(index, result)`` for every block, in block order, whatever
executor ran it (:class:`cmrobot.executors.Executor` or an open
:class:`~cmrobot.executors.Session`): the numbers depend on the blocks only. With no
progress callback, cancellation or store it is one ``Session.map`` over the blocks (the
executor's own scheduling, retries and errors). With any of them the blocks run in batches
of the executor's parallelism, and between two batches the engine

* reports the fraction of blocks done (``on_progress``),
* stops if ``cancelled()`` is true (:class:`~cmrobot.errors.SweepCancelled`), and
* has written each finished block's result to its :class:`BlockStore` (a directory, one
  file per block, each written atomically) before the caller sees it: a sweep that stops
  -- cancelled, killed, a block that fails -- is resumed with the same store and computes
  only the blocks that are missing there, and a caller that folds the results into its own
  arrays as they come holds one batch of results at a time, not the whole sweep.

A block that fails is named by its position in the whole sweep (``block 5 of 7``), as
:meth:`Executor.map` names it.
"""

from __future__ import annotations

import json
import os
import pickle
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from cmrobot.errors import InputError, SweepCancelled, SweepError
from cmrobot.executors import Executor, Session, describe_block
from cmrobot.progress import progress_bar

__all__ = ["BlockStore", "run_sweep"]

#: Name of the file that says which sweep a store holds.
MANIFEST = "sweep.json"


class BlockStore:
    """The results of one sweep's blocks in a directory: ``block-NNNNNN.pkl`` per finished
    block and ``sweep.json`` naming the sweep, so that another sweep's results are never
    taken for this one's.

    Args:
        directory: Where the results go (created if missing).
        identity: What the sweep is, e.g. a digest of its model, grid and options; a
            directory that holds another identity is refused.

    The files are Python pickles written by this engine: resume only from a directory you
    trust (your own earlier run).
    """

    def __init__(self, directory, identity: str) -> None:
        self.directory = Path(directory)
        self.identity = str(identity)

    def open(self, n_blocks: int) -> set[int]:
        """Create or check the store for a sweep of ``n_blocks`` blocks; the indices of the
        blocks already stored.

        Raises:
            InputError: the directory cannot be made, or holds another sweep.
        """
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the sweep's block store {str(self.directory)!r}: {exc}") from exc
        manifest = self.directory / MANIFEST
        want = {"identity": self.identity, "blocks": int(n_blocks)}
        if manifest.exists():
            try:
                have = json.loads(manifest.read_text())
            except (OSError, ValueError) as exc:
                raise InputError(f"block store {str(self.directory)!r}: unreadable {MANIFEST} ({exc}); remove the directory") from exc
            if have != want:
                raise InputError(
                    f"block store {str(self.directory)!r} holds another sweep ({have.get('blocks')} blocks, identity "
                    f"{str(have.get('identity'))[:16]}...) than this one ({n_blocks} blocks, identity {self.identity[:16]}...): "
                    "give an empty directory or the one of this sweep's earlier run"
                )
        else:
            self._write(manifest, json.dumps(want).encode("utf-8"))
        return {k for k in range(n_blocks) if self._path(k).exists()}

    def _path(self, index: int) -> Path:
        return self.directory / f"block-{index:06d}.pkl"

    def _write(self, path: Path, payload: bytes) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(payload)
            os.replace(tmp, path)  # a block is there whole or not at all
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def save(self, index: int, result: Any) -> None:
        """Store block ``index``'s result (atomically)."""
        self._write(self._path(index), pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))

    def load(self, index: int) -> Any:
        """Block ``index``'s stored result."""
        return pickle.loads(self._path(index).read_bytes())


def _renumbered(exc: SweepError, index: int, total: int, desc: str, block: Any) -> SweepError:
    """``exc`` of a block run in a batch, naming the block by its place in the whole sweep."""
    cause = exc.__cause__
    last = f"{type(cause).__name__}: {cause}" if cause is not None else str(exc)
    label = describe_block(block)
    return SweepError(f"{desc or 'sweep'}: block {index + 1} of {total} failed on every attempt ({exc.attempts}): {label}. "
                      f"Last error: {last}", block_index=index, block_label=label, attempts=exc.attempts)


def run_sweep(function: Callable[[Any], Any], blocks: Sequence[Any], *, executor: Executor | Session | None = None,
              desc: str = "", progress: bool | None = None, on_progress: Callable[[float], None] | None = None,
              cancelled: Callable[[], bool] | None = None, store: BlockStore | None = None) -> Iterator[tuple[int, Any]]:
    """``(index, function(block))`` for every block, in block order (module docstring).

    Args:
        function: The sweep: called once per block (module-level and picklable for
            ``processes`` and ``dask``; blocks of plain data).
        blocks: The blocks, in order.
        executor: Where they run (default serial, in this process); an :class:`Executor`
            is started for the sweep and stopped after it.
        desc: Label of the progress bar and of the errors.
        progress: Show a progress bar of the blocks (None: only on a terminal).
        on_progress: Called with the fraction of blocks done (0-1] after each batch.
        cancelled: Asked before each batch; True stops the sweep with SweepCancelled.
        store: Where finished blocks' results are written, and read back instead of
            computed (resume).

    Raises:
        SweepError: a block failed on every attempt (named by its place in the sweep).
        SweepCancelled: ``cancelled()`` was true before a batch.
        InputError: ``store`` holds another sweep.
    """
    blocks = list(blocks)
    n = len(blocks)
    if executor is None:
        executor = Executor()
    if not isinstance(executor, (Executor, Session)) and not callable(getattr(executor, "map", None)):
        raise InputError(f"executor {executor!r} must be a cmrobot.executors.Executor or an open Session")
    stored = store.open(n) if store is not None else set()
    with ExitStack() as stack:  # an Executor is started for the sweep; anything else is an open session
        session = stack.enter_context(executor.session()) if isinstance(executor, Executor) else executor
        if on_progress is None and cancelled is None and store is None:
            yield from enumerate(session.map(function, blocks, desc=desc, progress=progress))
            return
        size = max(1, int(getattr(session, "parallelism", 1)))
        bar = stack.enter_context(progress_bar(total=n, desc=desc, unit="block", enabled=progress))
        done, index = 0, 0
        while index < n:
            if index in stored:  # resume: this block's result is on disk already
                result = store.load(index)
                done += 1
                bar.update(1)
                if on_progress is not None:
                    on_progress(done / n)
                yield index, result
                index += 1
                continue
            batch = []
            while index < n and index not in stored and len(batch) < size:
                batch.append(index)
                index += 1
            if cancelled is not None and cancelled():
                raise SweepCancelled(f"{desc or 'sweep'} cancelled after {done} of {n} blocks"
                                     + (f" (they are stored in {str(store.directory)!r}: the same call resumes there)"
                                        if store is not None else ""), blocks_done=done, blocks_total=n)
            try:
                results = session.map(function, [blocks[k] for k in batch], desc=desc, progress=False)
            except SweepError as exc:
                k = batch[exc.block_index]
                raise _renumbered(exc, k, n, desc, blocks[k]) from exc.__cause__
            if store is not None:
                for k, result in zip(batch, results):
                    store.save(k, result)
            done += len(batch)
            bar.update(len(batch))
            if on_progress is not None:
                on_progress(done / n)
            yield from zip(batch, results)
