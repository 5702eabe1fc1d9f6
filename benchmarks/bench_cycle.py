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
* ``all legs``: a flexible response of every leg (``residual_legs="all"``) instead of
  only of the loaded legs (the default: lift, travel and lower, chained, what the settle
  waits need);
* ``naive``: an eigen-solution of the beam model at every sample of every loaded leg (the
  issue's baseline: modes recomputed at every sample) instead of the sets along the path:
  timed on 20 eigen-solutions and scaled to the cycle's loaded-leg samples (the lift counted
  once: it is the same for every box), added to the warm time.

Prints the machine's load average beside the numbers (the machine is shared: the figures
are upper bounds). Run alone: ``python benchmarks/bench_cycle.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--config", default="A,B,C,D", help="configurations (default A,B,C,D)")
    parser.add_argument("--payload-kg", type=float, default=20.0)
    parser.add_argument("--no-parallel", action="store_true", help="skip the 2-process run")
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
        all_s, all_cpu, _ = _timed(lambda: pallet_cycle(config, pattern, residual_legs="all", **options))  # noqa: B023
        eig_s = _eigen_solution_s(config, args.payload_kg, pattern, cycle.settings["n_modes"])
        loaded = [m for m in cycle.moves if m.leg in ("travel", "lower")] + [m for m in cycle.moves if m.leg == "lift"][:1]
        samples = int(round(sum(m.duration_s for m in loaded) * cycle.settings["rate_hz"])) + len(loaded)
        rows[config] = {"cold_s": cold_s, "cold_cpu_s": cold_cpu, "warm_s": warm_s, "warm_cpu_s": warm_cpu,
                        "all_legs_s": all_s, "all_legs_cpu_s": all_cpu, "eigen_solution_s": eig_s,
                        "loaded_leg_samples": samples, "naive_s_estimated": warm_s + (samples - len(loaded)) * eig_s,
                        "cycles_per_hour": cycle.cycles_per_hour,
                        "cycles_per_hour_without_waits": cycle.cycles_per_hour_without_waits,
                        "within_ratings": cycle.within_ratings,
                        "same_as_parallel": None if parallel_s is None else
                        bool(abs(parallel[config].cycle_time_s - cycle.cycle_time_s) <= 1e-9)}
    load_after = os.getloadavg()
    totals = {k: sum(r[k] for r in rows.values()) for k in ("cold_s", "cold_cpu_s", "warm_s", "warm_cpu_s", "all_legs_s",
                                                             "naive_s_estimated")}
    totals["parallel_2_processes_s"] = parallel_s
    doc = {"rows": rows, "totals_s": totals, "load_average_before": load_before, "load_average_after": load_after,
           "cpus": os.cpu_count(), "bar_s": 10.0}
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"48-box pallet, {args.payload_kg:g} kg boxes; load average {load_before[0]:.1f} -> {load_after[0]:.1f} on "
          f"{os.cpu_count()} CPUs; wall time [s] (CPU time of this process [s])")
    print(f"{'config':>6} {'cold':>15} {'warm':>15} {'all legs':>15} {'naive':>8} {'cycles/h':>9} {'no waits':>9} parallel=serial")
    for c, r in rows.items():
        print(f"{c:>6} {r['cold_s']:7.2f} ({r['cold_cpu_s']:5.2f}) {r['warm_s']:7.2f} ({r['warm_cpu_s']:5.2f}) "
              f"{r['all_legs_s']:7.2f} ({r['all_legs_cpu_s']:5.2f}) {r['naive_s_estimated']:8.0f} {r['cycles_per_hour']:9.0f} "
              f"{r['cycles_per_hour_without_waits']:9.0f} {r['same_as_parallel']}")
    print("total  " + "  ".join(f"{k} {v:.1f} s" for k, v in totals.items() if v is not None) + "  (bar: 10 s, A-D)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
