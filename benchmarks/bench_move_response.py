"""Speed of the flexible response to a move (``cmrobot.dynamics.move_response``): a 1 s
rest-to-rest move sampled at 1 kHz, host (0, 0, 40, 0) deg -> (60, 20, 60, 0) deg, for each
configuration: the cold call (first in the process: the beam model built and checked, the
imports), the warm call (best of ``--repeat``, wall and CPU time) with the defaults (modes every 100 samples,
Ritz updates), and the naive path of recomputing the modes at every sample (shift-invert
Lanczos at each of the 1001 poses), with the residual each gives.

Run: ``python benchmarks/bench_move_response.py [--configs A,D] [--repeat 5] [--json]``.
The issue's bar: <= 100 ms warm per configuration.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot.dynamics import move_response as mr


def rest_to_rest(t_s: np.ndarray, duration_s: float) -> np.ndarray:
    s = np.clip(t_s / duration_s, 0.0, 1.0)
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--configs", default="A,B,C,D")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--no-naive", action="store_true", help="skip the naive path (about 1000 eigen-solutions)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    t = np.arange(1001) * 1e-3
    a, b = np.radians([0.0, 0.0, 40.0, 0.0]), np.radians([60.0, 20.0, 60.0, 0.0])
    theta = a + (b - a) * rest_to_rest(t, 1.0)[:, None]
    rows = []
    for config in args.configs.split(","):
        robot = cmrobot.load(config)
        start = time.perf_counter()
        mr.move_response(robot, t, theta)
        cold = time.perf_counter() - start
        warm, cpu = [], []
        for _ in range(args.repeat):
            start, start_cpu = time.perf_counter(), time.process_time()
            res = mr.move_response(robot, t, theta)
            warm.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
        row = {"config": config, "cold_s": cold, "warm_s": min(warm), "warm_cpu_s": min(cpu), "peak_residual_m": res.peak_residual_m,
               "settle_s": res.settle_s, "mode_updates": res.n_mode_updates}
        if not args.no_naive:
            fresh = mr._stage
            mr._stage = lambda start, system, n_modes, previous=None, fresh=fresh: fresh(start, system, n_modes, None)
            try:
                start = time.perf_counter()
                naive = mr.move_response(robot, t, theta, modes_every=1)
                row["naive_s"] = time.perf_counter() - start
                row["naive_peak_residual_m"] = naive.peak_residual_m
            finally:
                mr._stage = fresh
        rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("config  cold [s]  warm [ms] (CPU)  naive [s]  peak residual [mm] (naive)  settle [s]")
    for r in rows:
        naive = f"{r['naive_s']:9.2f}" if "naive_s" in r else "        -"
        naive_peak = f"({r['naive_peak_residual_m'] * 1e3:.4f})" if "naive_s" in r else ""
        print(f"{r['config']:>6}  {r['cold_s']:8.2f}  {r['warm_s'] * 1e3:9.1f} ({r['warm_cpu_s'] * 1e3:5.1f})  {naive}  {r['peak_residual_m'] * 1e3:10.4f} {naive_peak:>10}"
              f"  {r['settle_s']:9.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
