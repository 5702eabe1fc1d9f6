"""Pallet-cycle speed: the 48-box shipped pallet pattern with 20 kg boxes for each
configuration A-D (issue 15's bar: <= 10 s for all four on this 2-core machine).

Measured in one run:

* ``serial``: the four cycles one after the other in this process, each the first in the
  process (``cold``: it builds the beam model of the loaded and the empty robot, a one-time
  cost per robot and process) -- what ``cmrobot cycle --config all`` does;
* ``parallel``: the four as blocks of a 2-process pool (``pallet_cycles(..., executor=
  Executor("processes", workers=2))``, ``cmrobot cycle --executor processes``), each worker
  building its own robots (cold);
* ``warm``: each cycle again in this process (robots cached);
* ``lower legs``: a flexible response of the loaded legs only (``residual_legs="lower"``:
  lift, travel and lower, chained, what the settle waits need) instead of every leg chained
  through the dwells and from box to box (the default, ``residual_legs="all"``);
* ``naive``: an eigen-solution of the beam model at every sample of every leg with a
  response (the issue's baseline: modes recomputed at every sample) instead of the sets
  along the path: timed on 20 eigen-solutions and scaled to the cycle's samples (the lift
  and the approach counted once: the same for every box), added to the warm time;
* ``--baseline REV``: the default cycle of the package at git revision ``REV`` (copied as
  ``bench_map_kernel.baseline_package`` does) and this code's, warm, alternately in this
  process (the load falls on both alike: the ratio is the figure to read), with the
  largest differences of the results (cycles per hour, settle waits, every leg's peak
  residual) between the two.

Prints the machine's load average beside the numbers (the machine is shared: the figures
are upper bounds). Run alone: ``python benchmarks/bench_cycle.py [--baseline main]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cmrobot import fem
from cmrobot.executors import Executor
from cmrobot.motion.cycle import pallet_cycle, pallet_cycles
from cmrobot.motion.pattern import SHIPPED_PATTERNS, load_pattern

PATTERN = SHIPPED_PATTERNS["pallet_4x3x4"]


def _timed(fn):
    """Wall time [s] and process CPU time [s] of ``fn()``, and its result."""
    start, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - start, time.process_time() - cpu, out


def _eigen_solution_s(config: str, payload_kg: float, pattern, n_modes: int) -> float:
    """Time of one eigen-solution [s] of the loaded robot's beam model (mean of 20)."""
    from cmrobot.motion.flexible import move_loads
    from cmrobot.motion.moves import point_to_point
    from cmrobot.rigid.loader import load
    from cmrobot.rigid.payload import Payload

    robot = load(config, payload=Payload(payload_kg, box_m=tuple(pattern.box_m.tolist())))
    lo, hi = robot.workspace.host_lower_rad, robot.workspace.host_upper_rad
    mid = 0.5 * (lo + hi) * [0, 1, 1, 0]
    system = move_loads(robot, point_to_point(robot, mid, mid + [0.1, 0.05, 0.05, 0.0], host=True)).system_at(-1)
    wall, _, _ = _timed(lambda: [fem.modal_analysis(system, n_modes) for _ in range(20)])
    return wall / 20


def _against_baseline(configs, payload_kg: float, baseline: str) -> dict:
    """Warm default cycles of the baseline package (module ``baseline``) and of this code,
    alternately per configuration: CPU and wall time [s] and the results' largest differences."""
    old_cycle = importlib.import_module(f"{baseline}.motion.cycle")
    old_pattern = importlib.import_module(f"{baseline}.motion.pattern")
    patterns = {"baseline": old_pattern.load_pattern(old_pattern.SHIPPED_PATTERNS["pallet_4x3x4"]), "this": load_pattern(PATTERN)}
    runs = {"baseline": old_cycle.pallet_cycle, "this": pallet_cycle}
    out = {}
    for config in configs:
        for label, run in runs.items():  # warm: robots, beam models, engines
            run(config, patterns[label], payload_kg=payload_kg, progress=False)
        row, cycles = {}, {}
        for label, run in runs.items():
            wall, cpu, cycles[label] = _timed(lambda: run(config, patterns[label], payload_kg=payload_kg, progress=False))  # noqa: B023
            row[label] = {"wall_s": wall, "cpu_s": cpu}
        old, new = cycles["baseline"], cycles["this"]
        peaks = np.array([[a.peak_residual_m, b.peak_residual_m] for a, b in zip(old.moves, new.moves)])
        row["cycles_per_hour_rel_diff"] = abs(new.cycles_per_hour / old.cycles_per_hour - 1.0)
        row["wait_max_diff_s"] = float(np.abs(new.wait_s - old.wait_s).max())
        row["peak_residual_max_rel_diff"] = float(np.nanmax(np.abs(peaks[:, 1] / peaks[:, 0] - 1.0)))
        out[config] = row
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--config", default="A,B,C,D", help="configurations (default A,B,C,D)")
    parser.add_argument("--payload-kg", type=float, default=20.0)
    parser.add_argument("--no-parallel", action="store_true", help="skip the 2-process run")
    parser.add_argument("--baseline", help="git revision whose default cycles are timed alternately with this code's")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    pattern = load_pattern(PATTERN)
    configs = args.config.split(",")
    options = {"payload_kg": args.payload_kg, "progress": False}
    load_before = os.getloadavg()
    parallel_s = None
    if not args.no_parallel:  # first, so that its workers are cold like the serial run's process
        parallel_s, _, parallel = _timed(lambda: pallet_cycles(configs, pattern, executor=Executor("processes", workers=2),
                                                               **options))
    rows = {}
    for config in configs:
        cold_s, cold_cpu, cycle = _timed(lambda: pallet_cycle(config, pattern, **options))  # noqa: B023
        warm_s, warm_cpu, _ = _timed(lambda: pallet_cycle(config, pattern, **options))  # noqa: B023
        lower_s, lower_cpu, _ = _timed(lambda: pallet_cycle(config, pattern, residual_legs="lower", **options))  # noqa: B023
        eig_s = _eigen_solution_s(config, args.payload_kg, pattern, cycle.settings["n_modes"])
        once = ("lift", "approach")  # the same for every box
        legs = [m for m in cycle.moves if m.leg not in once] + [next(m for m in cycle.moves if m.leg == leg) for leg in once]
        samples = int(round(sum(m.duration_s for m in legs) * cycle.settings["rate_hz"])) + len(legs)
        rows[config] = {"cold_s": cold_s, "cold_cpu_s": cold_cpu, "warm_s": warm_s, "warm_cpu_s": warm_cpu,
                        "lower_legs_s": lower_s, "lower_legs_cpu_s": lower_cpu, "eigen_solution_s": eig_s,
                        "leg_samples": samples, "naive_s_estimated": warm_s + (samples - len(legs)) * eig_s,
                        "cycles_per_hour": cycle.cycles_per_hour,
                        "cycles_per_hour_without_waits": cycle.cycles_per_hour_without_waits,
                        "within_ratings": cycle.within_ratings,
                        "same_as_parallel": None if parallel_s is None else
                        bool(abs(parallel[config].cycle_time_s - cycle.cycle_time_s) <= 1e-9)}
    versus = {}
    if args.baseline:
        from bench_map_kernel import NAME, baseline_package  # the one helper that copies an old package

        with tempfile.TemporaryDirectory(prefix="bench-cycle-") as folder:
            baseline_package(args.baseline, Path(folder))
            sys.path.insert(0, folder)
            versus = _against_baseline(configs, args.payload_kg, NAME)
    load_after = os.getloadavg()
    totals = {k: sum(r[k] for r in rows.values()) for k in ("cold_s", "cold_cpu_s", "warm_s", "warm_cpu_s", "lower_legs_s",
                                                             "lower_legs_cpu_s", "naive_s_estimated")}
    totals["parallel_2_processes_s"] = parallel_s
    doc = {"rows": rows, "totals_s": totals, "baseline": versus, "load_average_before": load_before, "load_average_after": load_after,
           "cpus": os.cpu_count(), "bar_s": 10.0}
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"48-box pallet, {args.payload_kg:g} kg boxes; load average {load_before[0]:.1f} -> {load_after[0]:.1f} on "
          f"{os.cpu_count()} CPUs; wall time [s] (CPU time of this process [s])")
    print(f"{'config':>6} {'cold':>15} {'warm':>15} {'lower legs':>15} {'naive':>8} {'cycles/h':>9} {'no waits':>9} parallel=serial")
    for c, r in rows.items():
        print(f"{c:>6} {r['cold_s']:7.2f} ({r['cold_cpu_s']:5.2f}) {r['warm_s']:7.2f} ({r['warm_cpu_s']:5.2f}) "
              f"{r['lower_legs_s']:7.2f} ({r['lower_legs_cpu_s']:5.2f}) {r['naive_s_estimated']:8.0f} {r['cycles_per_hour']:9.0f} "
              f"{r['cycles_per_hour_without_waits']:9.0f} {r['same_as_parallel']}")
    print("total  " + "  ".join(f"{k} {v:.1f} s" for k, v in totals.items() if v is not None) + "  (bar: 10 s, A-D)")
    if versus:
        print(f"warm default cycle, baseline {args.baseline} against this code, alternately: wall [s] (CPU [s])")
        for c, v in versus.items():
            print(f"{c:>6}  baseline {v['baseline']['wall_s']:6.2f} ({v['baseline']['cpu_s']:5.2f})   this {v['this']['wall_s']:6.2f} "
                  f"({v['this']['cpu_s']:5.2f})   CPU ratio {v['baseline']['cpu_s'] / v['this']['cpu_s']:.2f} x   cycles/h "
                  f"{v['cycles_per_hour_rel_diff']:.1e} relative, waits {v['wait_max_diff_s']:.1e} s, peak residuals "
                  f"{v['peak_residual_max_rel_diff']:.1e} relative apart")
        cpu = {k: sum(v[k]["cpu_s"] for v in versus.values()) for k in ("baseline", "this")}
        print(f"  total CPU baseline {cpu['baseline']:.1f} s, this {cpu['this']:.1f} s: {cpu['baseline'] / cpu['this']:.2f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
