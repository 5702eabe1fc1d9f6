"""Inertia maps of A-D on each executor: serial, a process pool, a Dask LocalCluster.

For each grid, one session per executor: the start of its workers, a first pass over the
four configurations (workers import cmrobot and build their robots) and a second, warm pass;
the maps are checked identical to the serial ones. Baseline: the serial executor in the
same run. An inertia map is cheap (~0.05 s per 101 x 101 configuration), so the pools'
start-up dominates here; they pay off on sweeps whose blocks take seconds (dynamics maps,
a fit's evaluations).
Run: ``python benchmarks/bench_executors.py [--grids 41 101] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot.executors import Executor
from cmrobot.inertia.maps import inertia_map


def timed_session(executor: Executor, robots: dict, grid: int) -> dict:
    start = time.perf_counter()
    with executor.session() as session:
        started = time.perf_counter()
        first = {c: inertia_map(r, grid, executor=session) for c, r in robots.items()}
        cold = time.perf_counter()
        for r in robots.values():
            inertia_map(r, grid, executor=session)
        warm = time.perf_counter()
    return {"start_s": started - start, "first_pass_s": cold - started, "warm_pass_s": warm - cold,
            "total_s": time.perf_counter() - start, "maps": first}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grids", type=int, nargs="+", default=[41, 101])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    robots = {c: cmrobot.load(c) for c in cmrobot.CONFIGURATIONS}
    rows = []
    for grid in args.grids:
        serial = None
        for executor in (Executor("serial"), Executor("processes", workers=args.workers), Executor("dask", workers=args.workers)):
            result = timed_session(executor, robots, grid)
            if serial is None:
                serial = result["maps"]
            diff = max(float(np.nanmax(np.abs(result["maps"][c].Jx_kgm2 - serial[c].Jx_kgm2))) for c in robots)
            rows.append({"grid": grid, "executor": executor.kind, **{k: v for k, v in result.items() if k != "maps"},
                         "max_abs_diff_vs_serial_kgm2": diff})
    print(f"{'grid':>5} {'executor':>10} {'start [s]':>10} {'1st pass [s]':>13} {'warm pass [s]':>14} {'total [s]':>10} {'max |dJx|':>10}")
    for r in rows:
        print(f"{r['grid']:>5} {r['executor']:>10} {r['start_s']:10.2f} {r['first_pass_s']:13.2f} {r['warm_pass_s']:14.3f} "
              f"{r['total_s']:10.2f} {r['max_abs_diff_vs_serial_kgm2']:10.1e}")
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
