"""Speed of the flexible response to a move (``cmrobot.motion.flexible_response``, the one KED
engine): issue 15's bar is <= 100 ms for a 1 s move sampled at 1 kHz, every configuration
A-D with a 20 kg box (its COM 0.2 m below the plate and 5 cm off the axis).

The move: a rest-to-rest quintic in motor angles, host (0, 0, 30, -20) -> (60, 30, 60, 30) deg
in 1 s at 1 kHz (1001 samples; the gripper turns the box 50 deg). Reported per configuration,
best of ``--repeat`` warm calls (the beam model is built once per robot): the default (sets of
modes along the path where A13's static flexibility on the modes changed by 2 %), split into
the rigid loads (closure, body motion, lumped loads) and the engine; the same with the
tolerance looser (``structure_tolerance=0.05``); one set of modes (the end
pose's: the cheapest call of the engine, the old end-pose method); and the naive path of
recomputing the modes at every sample (assembly + shift-invert Lanczos, timed on 20 samples
and scaled to the move's 1001), with the peak residual and settling time each gives.

Run alone: ``python benchmarks/bench_move_response.py [--configs A,D] [--repeat 3] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot import fem
from cmrobot.dynamics import move_response as engine
from cmrobot.dynamics.vibration import DEFAULT_DAMPING
from cmrobot.fem._threads import blas_threads
from cmrobot.motion import Trajectory
from cmrobot.motion import flexible as flex
from cmrobot.rigid.payload import Payload

BOX = Payload(20.0, box_m=(0.4, 0.3, 0.25), offset_m=(0.05, 0.02, -0.2))


def quintic(robot, duration_s: float = 1.0, rate_hz: float = 1000.0) -> Trajectory:
    a = robot.workspace.from_host(np.radians([0.0, 0.0, 30.0, -20.0]))
    b = robot.workspace.from_host(np.radians([60.0, 30.0, 60.0, 30.0]))
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    s = t / duration_s
    p, dp, ddp = 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s, \
        (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2
    return Trajectory(robot.config, t, a + np.outer(p, b - a), np.outer(dp, b - a), np.outer(ddp, b - a))


def _best(fn, repeat: int) -> tuple[float, float, object]:
    wall, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - start_cpu)
    return wall, cpu, out


def _end_pose(robot, move):
    loads = flex.move_loads(robot, move)
    last = loads.t_s.size - 1
    with blas_threads(1):
        only = engine.stage(0, last, loads.system_at(last), flex.DEFAULT_N_MODES)
        return flex._response(robot.config, loads, [only], damping=DEFAULT_DAMPING, tolerance_m=flex.DEFAULT_TOLERANCE_M,
                              residual_s=None, settings={})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--configs", default="A,B,C,D")
    parser.add_argument("--repeat", type=int, default=3, help="warm calls per timing, the best is reported (default 3)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for config in args.configs.split(","):
        robot = cmrobot.load(config, payload=BOX)
        move = quintic(robot)
        start = time.perf_counter()
        flex.flexible_response(robot, move)
        cold = time.perf_counter() - start
        wall, cpu, res = _best(lambda: flex.flexible_response(robot, move), args.repeat)  # noqa: B023
        loads_s, _, _ = _best(lambda: flex.move_loads(robot, move), args.repeat)  # noqa: B023
        loose_s, _, loose = _best(lambda: flex.flexible_response(robot, move, structure_tolerance=0.05), args.repeat)  # noqa: B023
        end_s, _, end = _best(lambda: _end_pose(robot, move), args.repeat)  # noqa: B023
        loads = flex.move_loads(robot, move)
        with blas_threads(1):
            start = time.perf_counter()
            for i in np.linspace(0, move.n_samples - 1, 20).astype(int):
                system = loads.assembler.assemble(loads.beam.geometry_at(loads.qs[i], loads.data))
                fem.modal_analysis(system, flex.DEFAULT_N_MODES + engine.GUARD_MODES, method="sparse", sigma_rad2_s2=0.0)
            naive = (time.perf_counter() - start) / 20 * move.n_samples
        rows.append({"config": config, "samples": move.n_samples, "cold_s": cold, "warm_s": wall, "warm_cpu_s": cpu,
                     "loads_s": loads_s, "mode_sets": len(res.settings["stage_poses"]), "peak_during_m": res.peak_during_m,
                     "peak_residual_m": res.peak_residual_m, "settle_s": res.settle_s,
                     "loose_s": loose_s, "loose_mode_sets": len(loose.settings["stage_poses"]), "loose_peak_residual_m": loose.peak_residual_m,
                     "end_pose_s": end_s, "end_pose_peak_residual_m": end.peak_residual_m, "end_pose_settle_s": end.settle_s,
                     "naive_modes_every_sample_s": naive, "naive_over_default": naive / wall})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("flexible response of a 1 s move at 1 kHz, 20 kg offset box (best of runs, measured under load: upper bounds; bar <= 100 ms)")
    print("config  sets  default [ms] (CPU)  loads [ms]  tol 5 % [ms] (sets)  end pose [ms]  naive [s] (x)   "
          "residual [mm]: default / tol 5 % / end pose   settle [s]: default / end pose")
    for r in rows:
        print(f"{r['config']:>6}  {r['mode_sets']:4d}  {1e3 * r['warm_s']:8.0f} ({1e3 * r['warm_cpu_s']:5.0f})  {1e3 * r['loads_s']:10.0f}  "
              f"{1e3 * r['loose_s']:10.0f} ({r['loose_mode_sets']:3d})  {1e3 * r['end_pose_s']:13.0f}  {r['naive_modes_every_sample_s']:7.2f} "
              f"({r['naive_over_default']:4.0f})   {1e3 * r['peak_residual_m']:.4f} / {1e3 * r['loose_peak_residual_m']:.4f} / "
              f"{1e3 * r['end_pose_peak_residual_m']:.4f}   {r['settle_s']:.3f} / {r['end_pose_settle_s']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
