"""Sweep memory: peak memory of a map on a 201 x 201 grid against a 41 x 41 one (bar <= 1.5 x).

Each case runs in a fresh Python process (serial executor), after a warm-up (the robot, its
beam model and section solutions, one tiny map), so that what is measured is the map:

* ``peak_rss_mb``: the process's peak resident memory during the map (Linux: the peak is
  reset through ``/proc/self/clear_refs`` after the warm-up, then read as ``VmHWM``) -- the
  memory a user's machine must have;
* ``map_rss_mb``: that peak minus the resident memory before the map;
* with ``--tracemalloc`` (a second process per case, slower): the peak of the Python and
  NumPy allocations made during the map, the part of it still held by the returned map
  (its arrays: they are the result and grow with the grid by necessity) and the difference,
  the sweep's transient memory (blocks in flight, their results before they are folded in).

Cases: ``inertia`` (the real inertia map), ``dynamics`` (the real dynamics map),
``dynamics-closure`` (the dynamics map's engine, blocks and closure at every pose, with the
beam model's per-pose work replaced by a constant-time function: the memory shape of the
engine at sizes whose real map would take too long here -- say so when quoting it).

Run: ``python benchmarks/bench_sweep_memory.py [--cases inertia,dynamics-closure,dynamics]
[--grids 41,201] [--dynamics-grids 41,81] [--tracemalloc] [--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time

CASES = ("inertia", "dynamics-closure", "dynamics")


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as handle:
        return int(re.search(rf"{field}:\s+(\d+)", handle.read()).group(1))


def _cheap_pose(worker, q, theta1_rad, options, guess=None) -> dict:
    """Constant-time stand-in for the beam model's work at one pose (the closure stays real):
    the shape of ``maps._pose``'s answer, a 1 x 1 "Ritz block" for the row's warm starts."""
    import numpy as np

    return {"value": float(q[1]), "modes": np.ones((1, 1))}


def _cheap_row(worker, poses, values, options) -> None:
    """Constant-time stand-in for ``maps._pulse_row``: every quantity of a pose is its value."""
    for i, pose in poses.items():
        for name in values:
            values[name][i] = pose["value"]


def _child(case: str, grid: int, trace: bool) -> dict:
    """One measurement in this (fresh) process."""
    import tracemalloc

    import numpy as np

    import cmrobot
    from cmrobot.dynamics import maps as dynamics_maps
    from cmrobot.inertia.maps import inertia_map

    robot = cmrobot.load("D")
    if case == "dynamics-closure":
        dynamics_maps._pose, dynamics_maps._pulse_row = _cheap_pose, _cheap_row
    run = (lambda n: inertia_map(robot, n)) if case == "inertia" else (lambda n: dynamics_maps.dynamics_map(robot, n, progress=False))
    run(3)  # warm-up: models, sections, the worker
    out = {"case": case, "grid": grid}
    if trace:
        tracemalloc.start()
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
    rss_before = _status_kb("VmRSS")
    with open("/proc/self/clear_refs", "w") as handle:
        handle.write("5")  # reset the peak resident memory (VmHWM) to the current one
    start = time.perf_counter()
    result = run(grid)
    out["seconds"] = time.perf_counter() - start
    peak_kb = _status_kb("VmHWM")
    out |= {"poses": int(result.grid.inside.sum()), "peak_rss_mb": peak_kb / 1024, "map_rss_mb": (peak_kb - rss_before) / 1024}
    if trace:
        current, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out |= {"traced_peak_mb": (peak - before) / 2**20, "traced_retained_mb": (current - before) / 2**20,
                "traced_transient_mb": (peak - current) / 2**20}
    arrays = [v for v in vars(result).values() if isinstance(v, np.ndarray)]
    out["result_arrays_mb"] = sum(a.nbytes for a in arrays) / 2**20
    return out


def _measure(case: str, grid: int, trace: bool) -> dict:
    command = [sys.executable, __file__, "--child", case, str(grid), *(["--tracemalloc"] if trace else [])]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{case} {grid}: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", default="inertia,dynamics-closure,dynamics", help="comma-separated, of " + ", ".join(CASES))
    parser.add_argument("--grids", default="41,201", help="points per axis of the inertia and dynamics-closure cases")
    parser.add_argument("--dynamics-grids", default="41,81", help="points per axis of the real dynamics map (201: ~20 min here)")
    parser.add_argument("--tracemalloc", action="store_true", help="also trace the allocations (a second process per case)")
    parser.add_argument("--json", help="write the rows to this file")
    parser.add_argument("--child", nargs=2, metavar=("CASE", "GRID"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(_child(args.child[0], int(args.child[1]), args.tracemalloc)))
        return 0
    rows = []
    for case in args.cases.split(","):
        if case not in CASES:
            raise SystemExit(f"case {case!r} must be one of {', '.join(CASES)}")
        grids = [int(g) for g in (args.dynamics_grids if case == "dynamics" else args.grids).split(",")]
        for grid in grids:
            row = _measure(case, grid, False)
            if args.tracemalloc:
                row |= {k: v for k, v in _measure(case, grid, True).items() if k.startswith("traced_")}
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(f"\n{'case':18s} {'grid':>5s} {'poses':>6s} {'time [s]':>9s} {'peak RSS [MB]':>14s} {'map RSS [MB]':>13s} "
          f"{'result [MB]':>12s} {'traced transient [MB]':>22s}")
    for row in rows:
        transient = f"{row['traced_transient_mb']:.2f}" if "traced_transient_mb" in row else "-"
        print(f"{row['case']:18s} {row['grid']:5d} {row['poses']:6d} {row['seconds']:9.1f} {row['peak_rss_mb']:14.1f} "
              f"{row['map_rss_mb']:13.1f} {row['result_arrays_mb']:12.2f} {transient:>22s}")
    for case in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == case]
        if len(mine) >= 2:
            small, big = mine[0], mine[-1]
            print(f"{case}: peak RSS {big['grid']}^2 / {small['grid']}^2 = {big['peak_rss_mb'] / small['peak_rss_mb']:.3f} (bar <= 1.5)")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
