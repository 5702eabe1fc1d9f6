"""Calibration speed: the issue's case, ``cmrobot calibrate`` with its defaults on the
model's own response of D, here with reducers 30 % softer than the defaults (so that the
fit has to move), against one ``simulate_vibration`` of the same record (the baseline).

Reports the simulations used, the wall time, its ratio to one simulation, and the
recovery error of every free parameter. Run: ``python benchmarks/bench_calibrate.py``
(``--t-end-s 2`` is ``cmrobot vibration``'s default record).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot.dynamics.calibration import calibrate
from cmrobot.dynamics.reference import Reference
from cmrobot.dynamics.targets import SeriesTarget
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, simulate_vibration


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--t-end-s", type=float, default=2.0, help="reference record [s] (default 2)")
    parser.add_argument("--stiffness", type=float, default=7e4, help="true reducer stiffness [N m/rad] (default 7e4)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    robot = cmrobot.load("D")
    pose = robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]), host=True)
    simulate_vibration(robot, pose, t_end_s=0.05, extend_record=False)  # warm the section cache
    start = time.perf_counter()
    reference = simulate_vibration(robot, pose, dt_s=1e-4, t_end_s=args.t_end_s, reducer_stiffness_nm_per_rad=args.stiffness,
                                   extend_record=False)  # the reference series: exactly --t-end-s
    one = time.perf_counter() - start
    start = time.perf_counter()
    result = calibrate(robot, pose, series=SeriesTarget(Reference(reference.t_s, reference.y_m, reference.z_m)), progress=False)
    seconds = time.perf_counter() - start
    truth = {"fIy": 1.0, "fA": 1.0, "reducer_stiffness_nm_per_rad": args.stiffness,
             "alpha_per_s": DEFAULT_DAMPING.alpha_per_s, "beta_s": DEFAULT_DAMPING.beta_s}
    errors = {k: abs(result.values[k] / truth[k] - 1) for k in result.free}
    doc = {"record_s": args.t_end_s, "simulation_s": one, "calibration_s": seconds, "ratio_to_one_simulation": seconds / one,
           "simulations": result.evaluations, "converged": result.converged, "relative_errors": errors,
           "stages": list(result.stages)}
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"D, {args.t_end_s:g} s record at 0.1 ms: one simulation {one:.3f} s; calibration of {', '.join(result.free)}: "
              f"{seconds:.1f} s = {seconds / one:.0f} simulations' worth, {result.evaluations} simulations, "
              f"{'converged' if result.converged else 'NOT converged'}")
        print("  largest relative error: " + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
