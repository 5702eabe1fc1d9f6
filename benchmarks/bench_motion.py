"""Motion speed: the rigid closed-loop torques of one rest-to-rest move sampled at 1 kHz
(issue 15's bar: <= 20 ms for a 1 s move), for each configuration A-D with a 20 kg box.

The move is a Ruckig phase-synchronised move stretched to ~1 s (host angles (0, 0, 30, -20)
-> (90, 30, 60, 45) deg). Reported per configuration: the planning time, the torques by
the default method (``auto``: the straight path's Chebyshev interpolation), by the batched
numpy dynamics on every sample (``batch``) and by Pinocchio per sample (``pinocchio``, the
reference and the naive path), best of ``--repeat`` runs, and the largest difference to the
reference relative to the peak torque; then the flexible response of A13 to the same move
(issue 15's bar: <= 100 ms; ``flexible_response``'s defaults: 16 modes along the path, the
move plus 1.5 s of residual at 1 kHz) against the naive path of an eigen-solution at every
sample (timed on 20 samples and scaled; ``bench_move_response.py`` has the detail).
Run alone: ``python benchmarks/bench_motion.py``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot import fem
from cmrobot.motion import closed_loop_torques, point_to_point
from cmrobot.motion.flexible import flexible_response, move_loads
from cmrobot.rigid.payload import Payload


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=7, help="runs per timing, the best is reported (default 7)")
    parser.add_argument("--config", default="A,B,C,D", help="configurations (default A,B,C,D)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = {}
    for config in args.config.split(","):
        robot = cmrobot.load(config, payload=Payload(20.0, box_m=(0.4, 0.3, 0.25)))
        start, end = np.radians([0, 0, 30, -20]), np.radians([90, 30, 60, 45])
        plan_s, move = _best(lambda: point_to_point(robot, start, end, host=True, max_velocity_rad_s=[1.9, 1.9, 1.9, 3.0]), args.repeat)  # noqa: B023
        closed_loop_torques(robot, move)  # warm: the per-robot engine is built once
        auto_s, auto = _best(lambda: closed_loop_torques(robot, move), args.repeat)  # noqa: B023
        batch_s, batch = _best(lambda: closed_loop_torques(robot, move, method="batch"), max(1, args.repeat // 2))  # noqa: B023
        pin_s, reference = _best(lambda: closed_loop_torques(robot, move, method="pinocchio"), 1)  # noqa: B023
        peak = float(np.abs(reference.torque_nm).max())
        flexible_response(robot, move, residual_s=1.5)  # warm: the beam model is built once per robot
        flex_s, flex = _best(lambda: flexible_response(robot, move, residual_s=1.5), max(1, args.repeat // 2))  # noqa: B023
        system = move_loads(robot, move).system_at(-1)
        start_naive = time.perf_counter()
        for _ in range(20):
            fem.modal_analysis(system, 30)
        naive_s = (time.perf_counter() - start_naive) / 20 * move.n_samples
        rows[config] = {
            "samples": move.n_samples, "duration_s": move.duration_s, "plan_s": plan_s,
            "torques_auto_s": auto_s, "auto_method": auto.method, "torques_batch_s": batch_s, "torques_pinocchio_s": pin_s,
            "auto_max_rel_error": float(np.abs(auto.torque_nm - reference.torque_nm).max() / peak),
            "batch_max_rel_error": float(np.abs(batch.torque_nm - reference.torque_nm).max() / peak),
            "peak_torque_nm": peak,
            "flexible_s": flex_s, "naive_modes_every_sample_s": naive_s,
            "peak_residual_m": flex.peak_residual_m, "settle_s": flex.settle_s,
        }
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("rigid closed-loop torques of one ~1 s move at 1 kHz, 20 kg box (best of runs; bar <= 20 ms), "
          "flexible response (bar <= 100 ms)")
    print(f"{'config':>6} {'samples':>7} {'move [s]':>8} {'plan [ms]':>9} {'auto [ms]':>9} {'batch [ms]':>10} "
          f"{'pinocchio [ms]':>14} {'auto err':>9} {'flexible [ms]':>13} {'naive [s]':>9}")
    for config, r in rows.items():
        print(f"{config:>6} {r['samples']:7d} {r['duration_s']:8.3f} {1e3 * r['plan_s']:9.2f} {1e3 * r['torques_auto_s']:9.2f} "
              f"{1e3 * r['torques_batch_s']:10.2f} {1e3 * r['torques_pinocchio_s']:14.1f} {r['auto_max_rel_error']:9.1e} "
              f"{1e3 * r['flexible_s']:13.1f} {r['naive_modes_every_sample_s']:9.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
