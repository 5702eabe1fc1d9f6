"""Closure-solve speed: a 101 x 101 host-angle sweep of each configuration.

Prints microseconds per pose for the closure solve (continuation from the last pose,
``guess=pose``, tolerance 1e-10 m)
and, as the baseline measured in the same run, for a bare ``pin.forwardKinematics``
over the same configurations. Run: ``python benchmarks/bench_closure.py [--grid 101]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

import cmrobot


def sweep(robot, grid):
    order = grid.serpentine()
    pose = robot.solve(grid.theta_rad[order[0]])  # first pose: cold start, not timed
    qs = np.empty((len(order), robot.model.nq))
    worst = 0.0
    start = time.perf_counter()
    for k, (i, j) in enumerate(order):
        pose = robot.solve(grid.theta_rad[i, j], check_workspace=False, guess=pose)  # continue from the last pose
        qs[k] = pose.q
        worst = max(worst, pose.residual_m)
    closure_s = time.perf_counter() - start
    data = robot.model.createData()
    start = time.perf_counter()
    for q in qs:
        pin.forwardKinematics(robot.model, data, q)
    fk_s = time.perf_counter() - start
    return len(order), closure_s, fk_s, worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--grid", type=int, default=101)
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs")
    args = parser.parse_args(argv)
    rows = []
    for config in cmrobot.CONFIGURATIONS:
        robot = cmrobot.load(config)
        grid = robot.workspace.grid(args.grid)
        best = min((sweep(robot, grid) for _ in range(args.repeat)), key=lambda r: r[1])
        n, closure_s, fk_s, worst = best
        rows.append({
            "config": config,
            "poses": n,
            "closure_us_per_pose": 1e6 * closure_s / n,
            "forward_kinematics_us_per_pose": 1e6 * fk_s / n,
            "ratio_closure_to_fk": closure_s / fk_s,
            "max_residual_m": worst,
        })
    print(f"{'config':>6} {'poses':>6} {'closure us/pose':>16} {'bare FK us/pose':>16} {'ratio':>7} {'max gap [m]':>12}")
    for r in rows:
        print(f"{r['config']:>6} {r['poses']:>6} {r['closure_us_per_pose']:16.2f} {r['forward_kinematics_us_per_pose']:16.3f} "
              f"{r['ratio_closure_to_fk']:7.1f} {r['max_residual_m']:12.2e}")
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
