"""The multi-objective search: pymoo's NSGA-II or NSGA-III asks for a generation of designs,
the project's executor evaluates them (serial, worker processes or Dask distributed), and
before the algorithm is told the results the batch is logged and afterwards the algorithm is
checkpointed -- so an interrupted search resumes where it stopped and nothing computed is lost.

The *state folder* of a search holds

* ``search.json``: what the search is (the cmrobot version, the space, the pattern, algorithm,
  population, seed, evaluations); a folder of another search, or one written by another
  cmrobot version (whose evaluations may differ), is refused;
* ``evaluations.jsonl``: one JSON line per evaluation (index, configuration, parameters,
  objectives, constraint violations, error), appended one generation at a time in a single
  write and flushed to disk before the algorithm sees the generation;
* ``checkpoint.pkl``: the pymoo algorithm after its last completed generation (its random
  generator inside), written atomically.

Resuming loads the checkpoint, drops a torn last line of the log, and takes the evaluations
the log holds beyond the checkpoint (a generation logged but not yet told) instead of
computing them again; the algorithm's random generator is restored with it, so a resumed
search asks for the same designs and ends with the same result as an uninterrupted one with
the same seed.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cmrobot.design.evaluate import VALID, DesignPoint, Evaluation, evaluate_point
from cmrobot.errors import InputError

__all__ = ["ALGORITHMS", "MAX_EVALUATIONS", "SearchResult", "run_search"]

#: The algorithms of ``run_search(algorithm=...)``.
ALGORITHMS = ("nsga2", "nsga3")
#: Largest number of evaluations of one search (bounded up front).
MAX_EVALUATIONS = 100_000
#: Files of the state folder.
MANIFEST, LOG, CHECKPOINT = "search.json", "evaluations.jsonl", "checkpoint.pkl"


@dataclass(frozen=True)
class SearchResult:
    """A finished search.

    Attributes:
        space: The design space.
        pattern: The pallet pattern.
        evaluations: Every evaluation, in order (the log).
        settings: Algorithm, population, seed, evaluations asked, generations, elapsed time.
    """

    space: object
    pattern: object
    evaluations: tuple
    settings: dict = field(default_factory=dict)


def _problem(space):
    """The pymoo problem of ``space`` (its evaluation is done outside pymoo: ask / tell)."""
    from pymoo.core.problem import Problem

    return Problem(n_var=space.n_var, n_obj=len(space.objectives), n_ieq_constr=len(space.constraints) + 1,
                   xl=space.lower, xu=space.upper)


def _configuration_repair(n_configs: int):
    """pymoo's repair that makes the configuration variable (the last of a design vector, when
    the space has several configurations) an index 0..n-1: every design pymoo proposes -- the
    initial sampling, crossover and mutation children -- holds a whole index, so two vectors
    that decode to the same design are the same vector (pymoo's duplicate elimination sees
    them) and the log's ``X`` is the design evaluated."""
    from pymoo.core.repair import NoRepair, Repair

    if n_configs <= 1:
        return NoRepair()

    class ConfigurationIndex(Repair):
        def _do(self, problem, X, **kwargs):
            X = np.array(X, dtype=float, copy=True)
            X[:, -1] = np.clip(np.floor(X[:, -1]), 0, n_configs - 1)
            return X

    return ConfigurationIndex()


def _algorithm(name: str, population: int, n_obj: int, n_configs: int = 1):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.util.ref_dirs import get_reference_directions

    repair = _configuration_repair(n_configs)
    if name == "nsga2":
        return NSGA2(pop_size=population, repair=repair)
    partitions = 1
    while math.comb(partitions + 1 + n_obj - 1, n_obj - 1) <= population:
        partitions += 1
    ref_dirs = get_reference_directions("das-dennis", n_obj, n_partitions=partitions)
    return NSGA3(ref_dirs=ref_dirs, pop_size=population, repair=repair)


def _check(space, evaluations, algorithm, population, seed) -> None:
    if algorithm not in ALGORITHMS:
        raise InputError(f"algorithm {algorithm!r} must be one of {', '.join(ALGORITHMS)}")
    for name, value, low, high in (("evaluations", evaluations, 1, MAX_EVALUATIONS), ("population", population, 4, 10_000),
                                   ("seed", seed, 0, 2**32 - 1)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise InputError(f"{name} = {value!r} must be an integer in [{low}, {high}]")
    if population > evaluations:
        raise InputError(f"population = {population} exceeds evaluations = {evaluations}: a search evaluates at least one "
                         "generation; lower --population or raise --evaluations")


def _manifest(space, pattern, evaluations, algorithm, population, seed) -> dict:
    from cmrobot import __version__

    return {"cmrobot_version": __version__, "space": space.to_dict(with_source=False), "pattern": {k: v for k, v in pattern.to_dict().items() if k != "source"},
            "evaluations": evaluations, "algorithm": algorithm, "population": population, "seed": seed}


def _open_state(directory: Path, manifest: dict) -> None:
    path = directory / MANIFEST
    if path.exists():
        try:
            held = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise _damaged(path, exc) from exc
        if held.get("cmrobot_version") != manifest["cmrobot_version"]:
            written = held.get("cmrobot_version", "an unrecorded version")
            raise InputError(f"the state folder {str(directory)!r} was written by cmrobot {written}, "
                             f"this is cmrobot {manifest['cmrobot_version']}: its logged evaluations may not be what this version "
                             "computes, so it is not resumed; give a new --state folder (or resume it with the version that wrote it)")
        if held != manifest:
            changed = sorted(k for k in manifest if held.get(k) != manifest[k])
            raise InputError(f"the state folder {str(directory)!r} holds another search (it differs in {', '.join(changed)}); "
                             "give a new --state folder, or the same space, pattern and options to resume")
        return
    directory.mkdir(parents=True, exist_ok=True)
    from cmrobot.io import write_json

    write_json(path, manifest)


def _read_log(path: Path) -> tuple[list[Evaluation], list[int]]:
    """The complete lines of the log and the byte offset where each ends (a torn last line,
    from a kill mid-write, is cut off the file)."""
    if not path.exists():
        return [], []
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data):
        with open(path, "r+b") as handle:
            handle.truncate(end)
    evaluations, ends, offset = [], [], 0
    for number, line in enumerate(data[:end].splitlines(keepends=True), start=1):
        offset += len(line)
        try:
            evaluations.append(Evaluation.from_dict(json.loads(line)))
        except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
            raise _damaged(path, f"line {number}: {type(exc).__name__}: {exc}") from exc
        ends.append(offset)
    return evaluations, ends


def _damaged(path: Path, detail) -> InputError:
    """The error of a state file that cannot be read back (edited, or written by something else)."""
    return InputError(f"the state file {str(path)!r} is damaged ({detail}); it cannot be resumed: give a new --state "
                      f"folder, or remove {str(path.parent)!r} to start the search again")


def _load_checkpoint(path: Path, logged: int) -> dict:
    """The checkpoint's state; InputError when it cannot be read or claims more evaluations than the log holds."""
    try:
        state = pickle.loads(path.read_bytes())
        done = state["evaluated"]
        state["algorithm"], state["generation"]
    except Exception as exc:  # an unpickling error may be of any type
        raise _damaged(path, f"{type(exc).__name__}: {exc}") from exc
    if not isinstance(done, int) or not 0 <= done <= logged:
        raise _damaged(path, f"it counts {done!r} evaluations told, but the log holds {logged}")
    return state


def _append_log(path: Path, batch: list[Evaluation]) -> None:
    """Append a generation's evaluations in one write, on disk before returning."""
    text = "".join(json.dumps(e.to_dict(), allow_nan=False) + "\n" for e in batch)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, text.encode("utf-8"))
        os.fsync(fd)
    finally:
        os.close(fd)


def _save_checkpoint(path: Path, state: dict) -> None:
    import cloudpickle  # NSGA-III holds a local function that pickle cannot write (a Dask dependency)

    from cmrobot.io import write_bytes

    write_bytes(path, cloudpickle.dumps(state))


def _penalised(space, batch: list[Evaluation]) -> tuple[np.ndarray, np.ndarray]:
    """pymoo's F (minimised objectives) and G (violations <= 0) of a batch."""
    F = np.array([e.minimised(space.objectives) for e in batch])
    G = np.array([[e.violations[c] for c in space.constraints] + [e.violations[VALID]] for e in batch])
    return F, G


def run_search(space, pattern, *, evaluations: int, state_dir, algorithm: str = "nsga2", population: int = 40, seed: int = 0,
               executor=None, progress: bool | None = None, on_generation=None) -> SearchResult:
    """Search ``space`` on ``pattern`` with ``evaluations`` designs at most (module docstring).

    Args:
        space: The design space (:func:`cmrobot.design.load_space`).
        pattern: The pallet pattern (:func:`cmrobot.motion.pattern.load_pattern`).
        evaluations: Designs to evaluate in all (the last generation is cut to fit).
        state_dir: The state folder (created; resumed when it holds this search).
        algorithm: ``"nsga2"`` (default) or ``"nsga3"`` (reference directions: Das-Dennis,
            as many as fit in the population).
        population: Designs per generation.
        seed: The algorithm's random seed.
        executor: Where the evaluations run (:class:`cmrobot.executors.Executor` or an open
            session; default serial in this process).
        progress: A progress bar of the evaluations (None: on a terminal).
        on_generation: Called with (generation, evaluations so far) after each generation
            is logged and checkpointed.

    Raises:
        InputError: bad options, or a state folder of another search.
        SweepError: an evaluation failed on every attempt for a reason other than a bad
            design (a bad design is a penalised evaluation).
    """
    from pymoo.core.evaluator import Evaluator
    from pymoo.problems.static import StaticProblem

    from cmrobot.executors import Executor
    from cmrobot.progress import progress_bar

    _check(space, evaluations, algorithm, population, seed)
    started = time.perf_counter()
    directory = Path(state_dir)
    _open_state(directory, _manifest(space, pattern, evaluations, algorithm, population, seed))
    log_path, checkpoint_path = directory / LOG, directory / CHECKPOINT
    logged, ends = _read_log(log_path)
    problem = _problem(space)
    if checkpoint_path.exists():
        state = _load_checkpoint(checkpoint_path, len(logged))
        algo, generation, done = state["algorithm"], state["generation"], state["evaluated"]
    else:
        algo = _algorithm(algorithm, population, len(space.objectives), len(space.configs))
        algo.setup(problem, seed=seed, termination=("n_evals", evaluations))
        generation, done = 0, 0
    history = logged[:done]
    pending = {e.index: e for e in logged[done:]}  # logged but not told: reused, not recomputed
    if len(logged) > done:  # cut back to the checkpoint: the pending lines are written again as they are told
        with open(log_path, "r+b") as handle:
            handle.truncate(ends[done - 1] if done else 0)
    with ExitStack() as stack:
        executor = Executor() if executor is None else executor
        session = stack.enter_context(executor.session()) if isinstance(executor, Executor) else executor
        bar = stack.enter_context(progress_bar(total=evaluations, desc="design evaluations", unit="design", enabled=progress))
        bar.update(done)
        while done < evaluations:
            pop = algo.ask()
            if pop is None or len(pop) == 0:
                break
            pop = pop[: evaluations - done]
            points = []
            for k, x in enumerate(pop.get("X")):
                config, params = space.decode(x)
                points.append(DesignPoint(done + k, config, params, pattern, space.objectives, space.constraints,
                                          space.evaluation))
            reused = [pending.get(p.index) for p in points]
            if all(e is not None and e.config == p.config and e.params == p.params for e, p in zip(reused, points)):
                batch = reused
            else:
                batch = session.map(evaluate_point, points, desc="design evaluations", progress=False)
            _append_log(log_path, batch)
            F, G = _penalised(space, batch)
            Evaluator().eval(StaticProblem(problem, F=F, G=G), pop)
            algo.tell(infills=pop)
            history += batch
            done += len(batch)
            generation += 1
            _save_checkpoint(checkpoint_path, {"algorithm": algo, "generation": generation, "evaluated": done})
            bar.update(len(batch))
            if on_generation is not None:
                on_generation(generation, done)
    settings = {"algorithm": algorithm, "population": population, "seed": seed, "evaluations": evaluations,
                "evaluated": done, "generations": generation, "elapsed_s": time.perf_counter() - started,
                "state_dir": str(directory)}
    return SearchResult(space, pattern, tuple(history), settings)
