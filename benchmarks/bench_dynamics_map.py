"""Dynamics-map speed: D's 41 x 41 map, all four configurations, and the naive path per pose.

In one run: (1) configuration D's 41 x 41 host-grid dynamics map (closure, beam model,
modes, compliance, the exact pulse response and its metrics at every node), target
<= 20 s wall; (2) the maps of A-D, target <= 60 s together; (3) the naive path on a sample
of D's poses -- ``natural_frequencies`` + ``simulate_vibration`` (defaults: every mode,
2 s at 0.1 ms) per pose -- against the map's time per pose, target >= 30 x. The models are
loaded and their section solutions computed before the clock starts (both paths reuse them).
Run: ``python benchmarks/bench_dynamics_map.py [--grid 41] [--sample 8] [--executor serial] [--configs D]``
(``--configs D``: D's map alone, the warm kernel of issue 14 -- target <= 2 s on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot.dynamics.maps import dynamics_map
from cmrobot.dynamics.vibration import natural_frequencies, simulate_vibration
from cmrobot.executors import EXECUTORS, Executor


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grid", type=int, default=41, help="points per axis (default 41)")
    parser.add_argument("--sample", type=int, default=8, help="poses of the naive path (default 8)")
    parser.add_argument("--executor", choices=EXECUTORS, default="serial")
    parser.add_argument("--workers", type=int)
    parser.add_argument("--seed", type=int, default=7, help="seed of the sampled poses")
    parser.add_argument("--configs", default="".join(cmrobot.CONFIGURATIONS),
                        help="configurations mapped, e.g. D for the kernel alone (default all; D is always among them)")
    args = parser.parse_args(argv)
    executor = Executor(args.executor, workers=args.workers)
    robots = {c: cmrobot.load(c) for c in cmrobot.CONFIGURATIONS if c in args.configs.upper() or c == "D"}
    rows = {}
    with executor.session() as session:  # the workers stay up for every map, as in `cmrobot dynamics-map`
        for robot in robots.values():  # warm: section solutions, worker state (every worker)
            dynamics_map(robot, 2 * session.parallelism, executor=session, progress=False)
        for config, robot in robots.items():
            start = time.perf_counter()
            dmap = dynamics_map(robot, args.grid, executor=session, progress=False)
            seconds = time.perf_counter() - start
            poses = int(dmap.grid.inside.sum())
            rows[config] = {"poses": poses, "seconds": seconds, "ms_per_pose": 1e3 * seconds / poses, "n_dof": dmap.settings["n_dof"],
                            "truncation_ratio_max": dmap.truncation_ratio().to_dict()}
    robot = robots["D"]
    grid = robot.workspace.grid(args.grid)
    rng = np.random.default_rng(args.seed)
    picks = rng.choice(grid.inside.size, size=args.sample, replace=False)
    start = time.perf_counter()
    for k in picks:
        pose = robot.solve(grid.host_theta_rad.reshape(-1, 4)[k], host=True)
        natural_frequencies(robot, pose)
        simulate_vibration(robot, pose, extend_record=False)  # 2 s at 0.1 ms, as the README's speed table states
    naive_ms = 1e3 * (time.perf_counter() - start) / args.sample
    total = sum(r["seconds"] for r in rows.values())
    speedup = naive_ms / rows["D"]["ms_per_pose"]
    print(f"dynamics maps, {args.grid} x {args.grid} host grid, executor {executor.kind}; the naive path on {args.sample} of D's poses")
    print("config  poses  n_dof   map [s]  per pose [ms]  truncation (Y, Z peaks)")
    for config, r in rows.items():
        t = r["truncation_ratio_max"]
        print(f"     {config}  {r['poses']:5d}  {r['n_dof']:5d}  {r['seconds']:8.2f}  {r['ms_per_pose']:13.2f}  {100 * t['y']:.2g} %, {100 * t['z']:.2g} %")
    print(f"D: {rows['D']['seconds']:.1f} s (target <= 20 s; the warm kernel, issue 14: <= 2 s on 2 cores); "
          f"{'-'.join(sorted({next(iter(rows)), list(rows)[-1]}))}: {total:.1f} s (target for A-D <= 60 s); naive path {naive_ms:.0f} ms per pose, "
          f"{speedup:.0f} x slower than the map (target >= 30 x)")
    print(json.dumps({"grid": args.grid, "executor": executor.kind, "maps": rows, "total_s": total, "naive_ms_per_pose": naive_ms,
                      "speedup_per_pose": speedup}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
