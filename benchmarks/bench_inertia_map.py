"""Inertia-map speed: a 101 x 101 host-angle map per configuration, closure included.

Baseline, measured in the same run over the same (closed) configurations: a bare
``pin.forwardKinematics`` + ``pin.crba`` loop. Also runs one 1001 x 1001 map (``--big``)
and reports its peak memory (tracemalloc) to show the map is computed in bounded memory.
Run: ``python benchmarks/bench_inertia_map.py [--grid 101] [--big]``.
"""

from __future__ import annotations

import argparse
import json
import time
import tracemalloc

import numpy as np
import pinocchio as pin

import cmrobot
from cmrobot.inertia.maps import inertia_map


def closed_configurations(robot, grid) -> np.ndarray:
    qs, pose = [], None
    for i, j in grid.serpentine():  # each pose continues from the last
        pose = robot.solve(grid.theta_rad[i, j], check_workspace=False, guess=pose)
        qs.append(pose.q)
    return np.array(qs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grid", type=int, default=101)
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs")
    parser.add_argument("--big", action="store_true", help="also time a 1001 x 1001 map of D and measure its peak memory (a second, traced run)")
    args = parser.parse_args(argv)
    rows = []
    for config in cmrobot.CONFIGURATIONS:
        robot = cmrobot.load(config)
        grid = robot.workspace.grid(args.grid)
        map_s = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            inertia_map(robot, grid)
            map_s.append(time.perf_counter() - start)
        qs = closed_configurations(robot, grid)
        data = robot.model.createData()
        base_s = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            for q in qs:
                pin.forwardKinematics(robot.model, data, q)
                pin.crba(robot.model, data, q)
            base_s.append(time.perf_counter() - start)
        rows.append({"config": config, "poses": len(qs), "map_s": min(map_s), "baseline_fk_crba_s": min(base_s),
                     "ratio": min(map_s) / min(base_s)})
    print(f"{'config':>6} {'poses':>6} {'map [s]':>9} {'FK+crba [s]':>12} {'ratio':>7}")
    for r in rows:
        print(f"{r['config']:>6} {r['poses']:>6} {r['map_s']:9.3f} {r['baseline_fk_crba_s']:12.4f} {r['ratio']:7.1f}")
    result = {"maps": rows}
    if args.big:
        robot = cmrobot.load("D")
        grid = robot.workspace.grid(1001)
        start = time.perf_counter()
        imap = inertia_map(robot, grid)
        seconds = time.perf_counter() - start
        tracemalloc.start()  # a second run for the memory (tracemalloc slows numpy down)
        inertia_map(robot, grid)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        grid_mb = (grid.theta_rad.nbytes + grid.host_theta_rad.nbytes + imap.Jx_kgm2.nbytes + imap.Jz_kgm2.nbytes) / 1e6
        result["big"] = {"grid": 1001, "seconds": seconds, "peak_traced_mb": peak / 1e6, "grid_and_output_arrays_mb": grid_mb}
        print(f"1001 x 1001 map of D: {seconds:.1f} s, peak traced memory {peak / 1e6:.1f} MB "
              f"(grid + output arrays {grid_mb:.1f} MB)")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
