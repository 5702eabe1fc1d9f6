"""Design-search speed: the shipped 6-parameter space (d_sections_reducers, configuration D)
on the shipped 48-box pattern (issue 17's bars: 2000 evaluations in <= 10 min on this 2-core
machine, and >= 1.8x faster on a 2-worker Dask cluster than serial).

Both runs start warm: this process and each Dask worker first evaluate the space's centre
design once (imports, the first robot and the linkage's reach check: what a worker pays
once, printed as ``warm_up_s``), so the ratio compares evaluations, not process starts.

Runs the same search (same seed, ``--evaluations`` designs, ``--population`` per generation)
twice -- serial in this process, then on a 2-worker Dask ``LocalCluster`` -- checks that both
logged the same evaluations, and prints the wall times, the cost per evaluation, the speed-up
and the 2000-evaluation time extrapolated from each (cost per evaluation x 2000; the first
generation, which pays each process's imports and first robot, is counted), and the serial run's CPU
time per evaluation (what a core free of other jobs would take) x 2000, on one and on two cores. Prints the
machine's load average beside the numbers (the machine is shared: figures are upper bounds).

First, in the same process and before the searches, an A/B of one evaluation: ``--ab`` designs
sampled uniformly from the space (seeded) for each way, evaluated alternately the old way
(the reach check's inverse kinematics solved for every design: its per-linkage cache emptied
first; the sections meshed at the library's 400 elements per area) and the new way (the cache
kept, the space's ``section_elements_per_area``), so the machine's load falls on both alike;
prints the CPU time per evaluation of each.
Last, the serial / Dask A/B on the same kind of work under the same load: ``--executor-ab``
rounds, each a batch of ``--population`` new designs on either executor, alternating.
Run alone: ``python benchmarks/bench_design.py --evaluations 16 --population 8``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from cmrobot.design import load_space
from cmrobot.design.search import run_search
from cmrobot.executors import Executor
from cmrobot.fem.section_solver import DEFAULT_ELEMENTS_PER_AREA
from cmrobot.motion.pattern import load_pattern


def _run(space, pattern, executor, evaluations: int, population: int, folder: Path) -> tuple[float, float, object]:
    """Wall time [s], this process's CPU time [s] and the result of one search."""
    start, cpu = time.perf_counter(), time.process_time()
    result = run_search(space, pattern, evaluations=evaluations, population=population, seed=0, state_dir=folder,
                        executor=executor, progress=False)
    return time.perf_counter() - start, time.process_time() - cpu, result


def _warm(space, pattern) -> float:
    """Evaluate the space's centre design once (imports, the first robot, the linkage's reach):
    what a worker pays once before its first design. Returns the wall time [s]."""
    from cmrobot.design import evaluate

    start = time.perf_counter()
    config, params = space.decode(0.5 * (space.lower + space.upper))
    evaluate.evaluate_design(config, params, pattern, objectives=space.objectives, constraints=space.constraints,
                             evaluation=space.evaluation)
    return time.perf_counter() - start


def _ab(space, pattern, n: int) -> dict:
    """CPU time per evaluation [s], old (no reach cache) and new, on ``n`` new designs each,
    alternately (design 2k one way, 2k+1 the other, the order swapped from pair to pair): every
    design is new to the process, as in a search (its robot, beam model and sections built)."""
    import numpy as np

    from cmrobot.design import evaluate

    rng = np.random.default_rng(1)
    designs = [space.decode(space.lower + rng.random(space.n_var) * (space.upper - space.lower)) for _ in range(2 * n)]
    options = {"objectives": space.objectives, "constraints": space.constraints}
    settings = {"new": space.evaluation, "old": {**space.evaluation, "section_elements_per_area": DEFAULT_ELEMENTS_PER_AREA}}
    _warm(space, pattern)  # imports, the first robot and the linkage: paid by neither
    cpu = {"old": [], "new": []}
    for k in range(n):
        for way, (config, params) in zip(("old", "new") if k % 2 == 0 else ("new", "old"), designs[2 * k : 2 * k + 2]):
            if way == "old":
                evaluate._REACH.clear()
            start = time.process_time()
            evaluate.evaluate_design(config, params, pattern, evaluation=settings[way], **options)
            cpu[way].append(time.process_time() - start)
    old, new = float(np.mean(cpu["old"])), float(np.mean(cpu["new"]))
    return {"ab_designs_each": n, "ab_old_cpu_s_per_evaluation": old, "ab_new_cpu_s_per_evaluation": new,
            "ab_speedup": old / new, "ab_old_cpu_s": cpu["old"], "ab_new_cpu_s": cpu["new"]}


def _executor_ab(space, pattern, session, rounds: int, size: int) -> dict:
    """Wall time [s] of batches of ``size`` new designs on the serial executor and on the Dask
    ``session``, alternately (serial first in even rounds, Dask first in odd ones), so both
    meet the machine's other jobs alike; the ratio is of the summed times."""
    import numpy as np

    from cmrobot.design.evaluate import DesignPoint, evaluate_point

    rng = np.random.default_rng(2)
    serial = Executor("serial")
    times = {"serial": [], "dask": []}
    with serial.session() as here:
        for k in range(rounds):
            for way in (("serial", "dask") if k % 2 == 0 else ("dask", "serial")):
                points = [DesignPoint(i, *space.decode(space.lower + rng.random(space.n_var) * (space.upper - space.lower)),
                                      pattern, space.objectives, space.constraints, space.evaluation) for i in range(size)]
                start = time.perf_counter()
                (here if way == "serial" else session).map(evaluate_point, points, progress=False)
                times[way].append(time.perf_counter() - start)
    return {"executor_ab_rounds": rounds, "executor_ab_batch": size, "executor_ab_serial_s": times["serial"],
            "executor_ab_dask_s": times["dask"], "executor_ab_speedup": sum(times["serial"]) / sum(times["dask"])}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=16, help="designs per run (default 16; 0: the A/B only)")
    parser.add_argument("--population", type=int, default=8, help="designs per generation (default 8)")
    parser.add_argument("--executor-ab", type=int, default=2, help="rounds of the serial / Dask A/B on batches of "
                        "--population new designs, alternating (default 2; 0: none)")
    parser.add_argument("--ab", type=int, default=8, help="designs of the old/new A/B of one evaluation (default 8; 0: none)")
    args = parser.parse_args(argv)
    space, pattern = load_space("d_sections_reducers"), load_pattern("pallet_4x3x4")
    load_before = os.getloadavg()
    ab = _ab(space, pattern, args.ab) if args.ab else {}
    if args.evaluations == 0:
        out = {**ab, "load_average_before": load_before, "load_average_after": os.getloadavg()}
        print(json.dumps(out, indent=1))
        return out
    serial_warm_s = _warm(space, pattern)
    with tempfile.TemporaryDirectory() as tmp:
        serial_s, serial_cpu_s, serial = _run(space, pattern, Executor("serial"), args.evaluations, args.population, Path(tmp) / "serial")
        with Executor("dask", workers=2).session() as session:  # the cluster's start is not the search's
            warm_s = session.client.run(_warm, space, pattern)  # each worker once, as the serial process was by the A/B
            dask_s, _, dask = _run(space, pattern, session, args.evaluations, args.population, Path(tmp) / "dask")
            executor_ab = _executor_ab(space, pattern, session, args.executor_ab, args.population) if args.executor_ab else {}
    same = [e.to_dict() | {"elapsed_s": 0} for e in serial.evaluations] == [e.to_dict() | {"elapsed_s": 0} for e in dask.evaluations]
    n = len(serial.evaluations)
    out = {"evaluations": n, "population": args.population, "serial_s": serial_s, "dask_2_workers_s": dask_s,
           "speedup": serial_s / dask_s, "serial_s_per_evaluation": serial_s / n, "dask_s_per_evaluation": dask_s / n,
           "serial_cpu_s_per_evaluation": serial_cpu_s / n,
           "extrapolated_2000_one_free_core_min": 2000 * serial_cpu_s / n / 60,
           "extrapolated_2000_two_free_cores_min": 2000 * serial_cpu_s / n / 60 / 2,
           "extrapolated_2000_serial_min": 2000 * serial_s / n / 60, "extrapolated_2000_dask_min": 2000 * dask_s / n / 60,
           "feasible": sum(e.feasible for e in serial.evaluations), "same_evaluations_on_both": same,
           "warm_up_s": {"serial": serial_warm_s, "dask_workers": sorted(warm_s.values())},
           **executor_ab, **ab, "load_average_before": load_before, "load_average_after": os.getloadavg()}
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
