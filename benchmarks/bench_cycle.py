"""Pallet-cycle speed: the 48-box shipped pallet pattern pallet_4x3x4 with 20 kg
boxes for each configuration A-D (issue 15's bar: <= 10 s for all four on this 2-core machine).

Per configuration: the first cycle in the process (``cold``: it builds the beam model of the
loaded and the empty robot, a one-time cost per robot and process), a second one
(``warm``), with a flexible response after every leg (``all``, the default) and after the
lower legs only (``lower``, what the settle waits need); then the naive path of an
eigen-solution of the beam model at every sample of every distinct leg (194 per pallet)
(timed on 20 eigen-solutions and scaled to the cycle's samples) instead of one per leg.
Prints the machine's load average beside the numbers (the machine is shared).
Run alone: ``python benchmarks/bench_cycle.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from cmrobot import fem
from cmrobot.motion.cycle import pallet_cycle
from cmrobot.motion.pattern import SHIPPED_PATTERNS, load_pattern

PATTERN = SHIPPED_PATTERNS["pallet_4x3x4"]


_CPU: list[float] = []


def _timed(fn):
    """Wall time [s] of ``fn()`` and its result; the process's CPU time [s] is appended to _CPU."""
    start, cpu = time.perf_counter(), time.process_time()
    out = fn()
    _CPU.append(time.process_time() - cpu)
    return time.perf_counter() - start, out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--config", default="A,B,C,D", help="configurations (default A,B,C,D)")
    parser.add_argument("--payload-kg", type=float, default=20.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    pattern = load_pattern(PATTERN)
    rows = {}
    load_before = os.getloadavg()
    for config in args.config.split(","):
        cold_s, _ = _timed(lambda: pallet_cycle(config, pattern, payload_kg=args.payload_kg, residual_legs="lower", progress=False))  # noqa: B023
        warm_lower_s, _ = _timed(lambda: pallet_cycle(config, pattern, payload_kg=args.payload_kg, residual_legs="lower", progress=False))  # noqa: B023
        warm_all_s, cycle = _timed(lambda: pallet_cycle(config, pattern, payload_kg=args.payload_kg, progress=False))  # noqa: B023
        # the naive path: the modes of the beam model at every sample, not once per leg
        from cmrobot.motion.flexible import move_loads
        from cmrobot.motion.moves import point_to_point
        from cmrobot.rigid.loader import load
        from cmrobot.rigid.payload import Payload

        robot = load(config, payload=Payload(args.payload_kg, box_m=tuple(pattern.box_m.tolist())))
        lo, hi = robot.workspace.host_lower_rad, robot.workspace.host_upper_rad
        probe = point_to_point(robot, 0.5 * (lo + hi) * [0, 1, 1, 0], 0.5 * (lo + hi) * [0, 1, 1, 0] + [0.1, 0.05, 0.05, 0.0],
                               host=True)
        system = move_loads(robot, probe).system_at(-1)
        eig_s, _ = _timed(lambda: [fem.modal_analysis(system, cycle.settings["n_modes"]) for _ in range(20)])  # noqa: B023
        eig_s /= 20
        # the legs with a flexible response of their own (the lift and the approach are computed once)
        distinct = [m for k, m in enumerate(cycle.moves) if k < 6 or m.leg not in ("lift", "approach")]
        n_legs = len(distinct)
        n_samples = int(round(sum(m.duration_s for m in distinct) * cycle.settings["rate_hz"])) + n_legs
        naive_s = warm_all_s + (n_samples - n_legs) * eig_s
        cpu = _CPU[-4:-1]
        rows[config] = {"cold_lower_s": cold_s, "warm_lower_s": warm_lower_s, "warm_all_s": warm_all_s,
                        "cpu_cold_lower_s": cpu[0], "cpu_warm_lower_s": cpu[1], "cpu_warm_all_s": cpu[2],
                        "naive_all_s_estimated": naive_s, "eigen_solution_s": eig_s, "legs": n_legs, "samples": n_samples,
                        "cycles_per_hour": cycle.cycles_per_hour, "cycles_per_hour_without_waits": cycle.cycles_per_hour_without_waits,
                        "within_ratings": cycle.within_ratings}
    load_after = os.getloadavg()
    totals = {k: float(np.sum([r[k] for r in rows.values()])) for k in ("cold_lower_s", "warm_lower_s", "warm_all_s",
                                                                           "cpu_cold_lower_s", "cpu_warm_lower_s",
                                                                           "cpu_warm_all_s", "naive_all_s_estimated")}
    doc = {"rows": rows, "totals_s": totals, "load_average_before": load_before, "load_average_after": load_after,
           "cpus": os.cpu_count(), "bar_s": 10.0}
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"48-box pallet, {args.payload_kg:g} kg boxes; load average {load_before[0]:.1f} -> {load_after[0]:.1f} on "
          f"{os.cpu_count()} CPUs")
    print("wall time [s] (CPU time of this process [s])")
    print(f"{'config':>6} {'cold lower':>15} {'warm lower':>15} {'warm all':>15} {'naive all':>10} {'legs':>5} {'samples':>8} "
          f"{'cycles/h':>9} {'no waits':>9}")
    for c, r in rows.items():
        print(f"{c:>6} {r['cold_lower_s']:7.2f} ({r['cpu_cold_lower_s']:5.2f}) {r['warm_lower_s']:7.2f} ({r['cpu_warm_lower_s']:5.2f}) "
              f"{r['warm_all_s']:7.2f} ({r['cpu_warm_all_s']:5.2f}) {r['naive_all_s_estimated']:9.0f} "
              f"{r['legs']:5d} {r['samples']:8d} {r['cycles_per_hour']:9.0f} {r['cycles_per_hour_without_waits']:9.0f}")
    print("total  " + "  ".join(f"{k} {v:.1f} s" for k, v in totals.items()) + "  (bar: 10 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
