"""Inertia-fit speed: one evaluation (A-D loaded + their maps) and a whole fit.

One evaluation loads the four configurations for a parameter set and maps Jx, Jz on a
21 x 21 host grid. Baseline, measured in the same run: the same evaluation with every
configuration compiled by Xacro from a YAML file of the parameters and parsed by Pinocchio
(what ``cmrobot.load`` did before the model template). Then the full default fit
(``cmrobot fit-inertia``'s settings, serial). Targets: the fit <= 30 s; the evaluation
several times faster than the baseline.

Run: ``python benchmarks/bench_fit_inertia.py [--repeat 5] [--no-fit]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

import cmrobot
from cmrobot.inertia.fit import FIT_BOUNDS, FitSettings, fit_inertia
from cmrobot.inertia.maps import compare_maps, inertia_map
from cmrobot.rigid.xacro_compile import compile_xacro_file


def parameter_sets(count: int, seed: int = 3) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [cmrobot.resolve_params({n: float(rng.uniform(lo, hi)) for n, (lo, hi) in FIT_BOUNDS.items()}) for _ in range(count)]


def evaluation(params: dict):
    return compare_maps({c: inertia_map(cmrobot.load(c, **params), 21) for c in cmrobot.CONFIGURATIONS})


def evaluation_through_xacro(params: dict, folder: Path):
    """The baseline: each configuration's URDF compiled by Xacro for these numbers."""
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(params), encoding="utf-8")
    maps = {}
    with resources.as_file(resources.files("cmrobot.urdf") / "cm_robot.urdf.xacro") as xacro:
        for config in cmrobot.CONFIGURATIONS:
            urdf = Path(folder) / f"{config}.urdf"
            urdf.write_text(compile_xacro_file(xacro, {"config": config, "params": str(path)}), encoding="utf-8")
            robot = cmrobot.load_urdf(urdf)
            robot.params = dict(params)
            maps[config] = inertia_map(robot, 21)
    return compare_maps(maps)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="parameter sets timed (default 5)")
    parser.add_argument("--no-fit", action="store_true", help="time the evaluation only")
    args = parser.parse_args(argv)
    sets = parameter_sets(args.repeat)
    evaluation(sets[0])  # the one symbolic Xacro run per configuration, not timed
    start = time.perf_counter()
    ours = [evaluation(p) for p in sets]
    ours_s = (time.perf_counter() - start) / len(sets)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        baseline = [evaluation_through_xacro(p, Path(tmp)) for p in sets]
        baseline_s = (time.perf_counter() - start) / len(sets)
    worst = max(abs(a.value(c, q, k) - b.value(c, q, k))
                for a, b in zip(ours, baseline) for c in cmrobot.CONFIGURATIONS for q in ("Jx", "Jz") for k in ("mean", "max", "min"))
    out = {"evaluation_s": ours_s, "evaluation_through_xacro_s": baseline_s, "speed_up": baseline_s / ours_s,
           "largest_difference_kgm2": worst}
    print(f"one evaluation (A-D loaded, 21 x 21 maps): {ours_s * 1e3:.1f} ms; through Xacro: {baseline_s * 1e3:.1f} ms "
          f"({baseline_s / ours_s:.1f} x); largest difference of a statistic {worst:.1e} kg m^2")
    if not args.no_fit:
        start = time.perf_counter()
        report = fit_inertia(settings=FitSettings(), progress=False)
        fit_s = time.perf_counter() - start
        met = sum(r["within_band"] for r in report.rows() if r["role"] == "fitted")
        out.update(fit_s=fit_s, fit_evaluations=report.evaluations, fitted_in_band=met, fitted=len(report.fitted))
        print(f"full fit (default settings, serial): {fit_s:.1f} s, {report.evaluations} evaluations, "
              f"{met} of {len(report.fitted)} fitted figures in band (target <= 30 s)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
