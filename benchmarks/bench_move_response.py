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

With ``--baseline REV`` the default call of the package at git revision ``REV`` (copied as
``bench_map_kernel.baseline_package`` does) is timed too, alternately with this code's in
the same process (the load falls on both alike: the ratio is the figure to read), with the
largest differences of the peak residual and the settling time between the two.
Prints the load average (``os.getloadavg()``) before and after.

Run alone: ``python benchmarks/bench_move_response.py [--configs A,D] [--repeat 3] [--baseline main] [--json]``.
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


def _alternating(calls: dict, repeat: int) -> dict:
    """Best wall and CPU seconds [s] of each call over ``repeat`` rounds, the calls alternating
    within each round, and each call's last result."""
    wall, cpu, out = {k: float("inf") for k in calls}, {k: float("inf") for k in calls}, {}
    for _ in range(repeat):
        for label, fn in calls.items():
            w, c, out[label] = _best(fn, 1)
            wall[label], cpu[label] = min(wall[label], w), min(cpu[label], c)
    return {"wall": wall, "cpu": cpu, "results": out}


def _against_baseline(config: str, move_of, baseline: str, repeat: int) -> dict:
    """This code's default call against the baseline package's (module ``baseline``), alternately."""
    old_cmrobot = importlib.import_module(baseline)
    old_flex = importlib.import_module(f"{baseline}.motion.flexible")
    old_payload = importlib.import_module(f"{baseline}.rigid.payload").Payload
    old_trajectory = importlib.import_module(f"{baseline}.motion").Trajectory
    robot, old_robot = cmrobot.load(config, payload=BOX), old_cmrobot.load(config, payload=old_payload(
        BOX.mass_kg, box_m=BOX.box_m, offset_m=BOX.offset_m))
    move = move_of(robot)
    old_move = old_trajectory(config, move.t_s, move.theta_rad, move.theta_dot_rad_s, move.theta_ddot_rad_s2)
    calls = {"baseline": lambda: old_flex.flexible_response(old_robot, old_move), "this": lambda: flex.flexible_response(robot, move)}
    for fn in calls.values():
        fn()  # warm: beam models, engines
    out = _alternating(calls, repeat)
    old, new = out.pop("results")["baseline"], flex.flexible_response(robot, move)
    return {**out, "sets": {"baseline": len(old.settings["stage_poses"]), "this": len(new.settings["stage_poses"])},
            "peak_residual_rel_diff": abs(new.peak_residual_m / old.peak_residual_m - 1.0),
            "settle_diff_s": abs(new.settle_s - old.settle_s)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--configs", default="A,B,C,D")
    parser.add_argument("--repeat", type=int, default=3, help="warm calls per timing, the best is reported (default 3)")
    parser.add_argument("--baseline", help="git revision whose default call is timed alternately with this code's")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    versus = {}
    if args.baseline:
        from bench_map_kernel import NAME, baseline_package  # the one helper that copies an old package

        with tempfile.TemporaryDirectory(prefix="bench-move-response-") as folder:
            baseline_package(args.baseline, Path(folder))
            sys.path.insert(0, folder)
            for config in args.configs.split(","):
                versus[config] = _against_baseline(config, quintic, NAME, args.repeat)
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
                     "naive_modes_every_sample_s": naive, "naive_over_default": naive / wall, "baseline": versus.get(config)})
    load_after = os.getloadavg()
    if args.json:
        print(json.dumps({"rows": rows, "load_average_before": load_before, "load_average_after": load_after}, indent=2))
        return 0
    print("flexible response of a 1 s move at 1 kHz, 20 kg offset box (best of runs, measured under load: upper bounds; bar <= 100 ms); "
          f"load average {load_before[0]:.1f} -> {load_after[0]:.1f} on {os.cpu_count()} CPUs")
    if versus:
        print(f"default call, baseline {args.baseline} against this code, alternately (best of {args.repeat}): wall [ms] (CPU [ms]), sets")
        for config, v in versus.items():
            print(f"{config:>6}  baseline {1e3 * v['wall']['baseline']:6.0f} ({1e3 * v['cpu']['baseline']:5.0f}) {v['sets']['baseline']:3d}"
                  f"   this {1e3 * v['wall']['this']:6.0f} ({1e3 * v['cpu']['this']:5.0f}) {v['sets']['this']:3d}"
                  f"   CPU ratio {v['cpu']['baseline'] / v['cpu']['this']:.2f} x, wall {v['wall']['baseline'] / v['wall']['this']:.2f} x"
                  f"   peak residual {v['peak_residual_rel_diff']:.1e} relative, settle {v['settle_diff_s']:.1e} s apart")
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
