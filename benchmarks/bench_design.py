"""Design-search speed: the shipped 6-parameter space (d_sections_reducers, configuration D)
on the shipped 48-box pattern (issue 17's bars: 2000 evaluations in <= 10 min on this 2-core
machine, and >= 1.8x faster on a 2-worker Dask cluster than serial).

Every figure is a CPU time (``time.process_time``; the Dask workers' own, read on each
worker before and after) beside the wall time, with the machine's load average before and
after: the machine is shared, so wall times are upper bounds and the CPU times and same-run
ratios are the honest figures. The section disk cache is off for the whole run
(``CMROBOT_CACHE_DIR=off``, the workers inherit it): a design evaluated on both executors
is computed on both, never read back from the other's files.

1. ``--ab`` (old / new, one evaluation): ``--ab`` designs sampled uniformly from the space
   (seeded) for each way, evaluated alternately (the order swapped from pair to pair, so the
   machine's load falls on both alike) the old way -- the code before the per-linkage pattern
   solve and the shared pick legs: ``pallet_cycle`` solving the pattern and planning the pick
   legs for each of the two extreme boxes -- and the new way. Every design is new to the
   process (its robots, beam model and sections built), as in a search.
2. The same search (seed 0, ``--evaluations`` designs, ``--population`` per generation)
   serial in this process and on a 2-worker Dask ``LocalCluster``, both warm (this process
   and each worker first evaluate the space's centre design once: printed as ``warm_up_s``);
   checks that both logged the same evaluations. A generation is a barrier: its last design
   leaves a worker idle, about half an evaluation per generation (why ``--population`` is 24).
3. ``--executor-ab`` rounds: a batch of ``--population`` new designs evaluated on both
   executors -- the same designs -- serial first in even rounds, Dask first in odd ones.
4. ``--baseline REV`` (REV's package / this code, one evaluation): ``--ab`` designs sampled
   from the space (seeded), each evaluated by the package at git revision ``REV`` (copied as
   ``bench_map_kernel.baseline_package`` does, its own caches) and by this code, alternately
   (the order swapped from design to design), each new to its package: CPU per evaluation,
   the ratio, and the largest relative difference of each objective between the two.

Prints the CPU time per evaluation serial and in the workers, the speed-ups (wall, summed
over the rounds, and the median round), and 2000 evaluations extrapolated from the serial CPU
time per evaluation on one and on two free cores. Run alone:
``python benchmarks/bench_design.py --evaluations 48 --population 24 --ab 8 --executor-ab 4 [--baseline main]``.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ["CMROBOT_CACHE_DIR"] = "off"  # before any section is solved or any worker started

from cmrobot.design import load_space  # noqa: E402
from cmrobot.design.search import run_search  # noqa: E402
from cmrobot.executors import Executor  # noqa: E402
from cmrobot.motion.pattern import load_pattern  # noqa: E402


def _warm(space, pattern) -> float:
    """Evaluate the space's centre design once (imports, the first robot, the linkage's reach
    and pattern solve): what a worker pays once before its first design. Wall time [s]."""
    from cmrobot.design import evaluate

    start = time.perf_counter()
    config, params = space.decode(0.5 * (space.lower + space.upper))
    evaluate.evaluate_design(config, params, pattern, objectives=space.objectives, constraints=space.constraints,
                             evaluation=space.evaluation)
    return time.perf_counter() - start


def _designs(space, rng, n: int) -> list:
    """``n`` designs (config, params) sampled uniformly from the space."""
    return [space.decode(space.lower + rng.random(space.n_var) * (space.upper - space.lower)) for _ in range(n)]


@contextlib.contextmanager
def _old_code():
    """The pallet cycle as it was: the pattern solved and the pick legs planned in every call."""
    from cmrobot.motion import cycle

    saved = cycle.solve_pattern_once, cycle._pick_legs_once
    cycle.solve_pattern_once, cycle._pick_legs_once = cycle.solve_pattern, cycle._pick_legs
    try:
        yield
    finally:
        cycle.solve_pattern_once, cycle._pick_legs_once = saved


def _ab(space, pattern, n: int) -> dict:
    """CPU time per evaluation [s], old and new, on ``n`` new designs each, alternately."""
    import numpy as np

    from cmrobot.design import evaluate

    designs = _designs(space, np.random.default_rng(1), 2 * n)
    options = {"objectives": space.objectives, "constraints": space.constraints, "evaluation": space.evaluation}
    cpu: dict = {"old": [], "new": []}
    for k in range(n):
        for way, (config, params) in zip(("old", "new") if k % 2 == 0 else ("new", "old"), designs[2 * k : 2 * k + 2]):
            with _old_code() if way == "old" else contextlib.nullcontext():
                start = time.process_time()
                evaluate.evaluate_design(config, params, pattern, **options)
                cpu[way].append(time.process_time() - start)
    old, new = float(np.mean(cpu["old"])), float(np.mean(cpu["new"]))
    return {"ab_designs_each": n, "ab_old_cpu_s_per_evaluation": old, "ab_new_cpu_s_per_evaluation": new,
            "ab_speedup": old / new, "ab_old_median_cpu_s": float(np.median(cpu["old"])),
            "ab_new_median_cpu_s": float(np.median(cpu["new"])), "ab_old_cpu_s": cpu["old"], "ab_new_cpu_s": cpu["new"]}


def _against_baseline(space, pattern, n: int, revision: str) -> dict:
    """CPU time per evaluation [s] of ``revision``'s package and of this code on the same ``n``
    new designs, alternately, and the largest relative difference of each objective."""
    import numpy as np
    from bench_map_kernel import NAME, baseline_package  # the one helper that copies an old package

    from cmrobot.design import evaluate

    with tempfile.TemporaryDirectory(prefix="bench-design-") as folder:
        baseline_package(revision, Path(folder))
        sys.path.insert(0, folder)
        old_evaluate = importlib.import_module(f"{NAME}.design.evaluate")
        old_space = importlib.import_module(f"{NAME}.design").load_space("d_sections_reducers")
        old_pattern = importlib.import_module(f"{NAME}.motion.pattern").load_pattern("pallet_4x3x4")
        centre = space.decode(0.5 * (space.lower + space.upper))
        old_evaluate.evaluate_design(*centre, old_pattern, objectives=old_space.objectives, constraints=old_space.constraints,
                                     evaluation=old_space.evaluation)  # warm, as _warm for this code
        ways = {"baseline": (old_evaluate, old_pattern), "this": (evaluate, pattern)}
        options = {"objectives": space.objectives, "constraints": space.constraints, "evaluation": space.evaluation}
        cpu: dict = {"baseline": [], "this": []}
        diff = dict.fromkeys(space.objectives, 0.0)
        for k, (config, params) in enumerate(_designs(space, np.random.default_rng(3), n)):
            values = {}
            for way in ("baseline", "this") if k % 2 == 0 else ("this", "baseline"):
                module, its_pattern = ways[way]
                start = time.process_time()
                values[way] = module.evaluate_design(config, params, its_pattern, **options).objectives
                cpu[way].append(time.process_time() - start)
            for name in space.objectives:
                a, b = values["baseline"][name], values["this"][name]
                diff[name] = max(diff[name], abs(b - a) / abs(a) if a else abs(b - a))
    old, new = float(np.mean(cpu["baseline"])), float(np.mean(cpu["this"]))
    return {"baseline": revision, "baseline_designs": n, "baseline_cpu_s_per_evaluation": old, "this_cpu_s_per_evaluation": new,
            "baseline_speedup": old / new, "baseline_cpu_s": cpu["baseline"], "this_cpu_s": cpu["this"],
            "baseline_objective_max_rel_diff": diff}


def _workers_cpu_s(session) -> float:
    """The Dask workers' CPU time so far [s], summed."""
    return sum(session.client.run(time.process_time).values())


def _timed(run, session=None) -> tuple[float, float, float, object]:
    """Wall [s], this process's CPU [s], the workers' CPU [s] (0 without ``session``) and the result of ``run()``."""
    workers = _workers_cpu_s(session) if session is not None else 0.0
    start, cpu = time.perf_counter(), time.process_time()
    result = run()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return wall, cpu, (_workers_cpu_s(session) - workers) if session is not None else 0.0, result


def _search(space, pattern, executor, evaluations: int, population: int, folder: Path):
    return run_search(space, pattern, evaluations=evaluations, population=population, seed=0, state_dir=folder,
                      executor=executor, progress=False)


def _executor_ab(space, pattern, here, session, rounds: int, size: int) -> dict:
    """Rounds of one batch of ``size`` new designs on both executors (the same designs),
    serial first in even rounds, Dask first in odd ones: wall and CPU per evaluation."""
    import numpy as np

    from cmrobot.design.evaluate import DesignPoint, evaluate_point

    rng = np.random.default_rng(2)
    out: dict = {"serial_s": [], "dask_s": [], "serial_cpu_s": [], "dask_workers_cpu_s": [], "dask_client_cpu_s": []}
    for k in range(rounds):
        points = [DesignPoint(i, config, params, pattern, space.objectives, space.constraints, space.evaluation)
                  for i, (config, params) in enumerate(_designs(space, rng, size))]
        results = {}
        for way in ("serial", "dask") if k % 2 == 0 else ("dask", "serial"):
            where = here if way == "serial" else session
            wall, cpu, workers, results[way] = _timed(functools.partial(where.map, evaluate_point, points, progress=False),
                                                      None if way == "serial" else session)
            out[f"{way}_s"].append(wall)
            if way == "serial":
                out["serial_cpu_s"].append(cpu)
            else:
                out["dask_workers_cpu_s"].append(workers)
                out["dask_client_cpu_s"].append(cpu)
        assert [e.to_dict() | {"elapsed_s": 0} for e in results["serial"]] == [e.to_dict() | {"elapsed_s": 0} for e in results["dask"]]
    n = rounds * size
    ratios = [s / d for s, d in zip(out["serial_s"], out["dask_s"])]
    return {"executor_ab_rounds": rounds, "executor_ab_batch": size, "executor_ab_serial_s": out["serial_s"],
            "executor_ab_dask_s": out["dask_s"], "executor_ab_speedup": sum(out["serial_s"]) / sum(out["dask_s"]),
            "executor_ab_median_round_speedup": statistics.median(ratios),
            "executor_ab_serial_cpu_s_per_evaluation": sum(out["serial_cpu_s"]) / n,
            "executor_ab_dask_workers_cpu_s_per_evaluation": sum(out["dask_workers_cpu_s"]) / n,
            "executor_ab_dask_client_cpu_s_per_evaluation": sum(out["dask_client_cpu_s"]) / n}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=48, help="designs per search (default 48; 0: the A/B only)")
    parser.add_argument("--population", type=int, default=24, help="designs per generation and per A/B batch (default 24)")
    parser.add_argument("--executor-ab", type=int, default=4, help="rounds of the serial / Dask A/B (default 4; 0: none)")
    parser.add_argument("--ab", type=int, default=8, help="designs each way of the old/new A/B (default 8; 0: none)")
    parser.add_argument("--baseline", help="git revision whose evaluation is timed against this code's on --ab designs")
    args = parser.parse_args(argv)
    space, pattern = load_space("d_sections_reducers"), load_pattern("pallet_4x3x4")
    out: dict = {"load_average_before": os.getloadavg()}
    out["warm_up_s"] = {"serial": _warm(space, pattern)}  # imports, the first robot and the linkage: paid by neither way
    if args.ab:
        out.update(_ab(space, pattern, args.ab))
    if args.baseline and args.ab:
        out.update(_against_baseline(space, pattern, args.ab, args.baseline))
    if args.evaluations or args.executor_ab:
        with tempfile.TemporaryDirectory() as tmp, Executor("serial").session() as here, \
                Executor("dask", workers=2).session() as session:  # the cluster's start is not the search's
            out["warm_up_s"]["dask_workers"] = sorted(session.client.run(_warm, space, pattern).values())
            if args.evaluations:
                serial = _timed(lambda: _search(space, pattern, here, args.evaluations, args.population, Path(tmp) / "s"))
                dask = _timed(lambda: _search(space, pattern, session, args.evaluations, args.population, Path(tmp) / "d"),
                              session)
                n = len(serial[3].evaluations)
                same = ([e.to_dict() | {"elapsed_s": 0} for e in serial[3].evaluations]
                        == [e.to_dict() | {"elapsed_s": 0} for e in dask[3].evaluations])
                cpu = serial[1] / n
                out.update({"evaluations": n, "population": args.population, "serial_s": serial[0], "dask_2_workers_s": dask[0],
                            "search_speedup": serial[0] / dask[0], "serial_cpu_s_per_evaluation": cpu,
                            "dask_workers_cpu_s_per_evaluation": dask[2] / n, "dask_client_cpu_s_per_evaluation": dask[1] / n,
                            "extrapolated_2000_one_free_core_min": 2000 * cpu / 60,
                            "extrapolated_2000_two_free_cores_min": 2000 * cpu / 60 / 2,
                            "feasible": sum(e.feasible for e in serial[3].evaluations), "same_evaluations_on_both": same})
            if args.executor_ab:
                out.update(_executor_ab(space, pattern, here, session, args.executor_ab, args.population))
    out["load_average_after"] = os.getloadavg()
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
