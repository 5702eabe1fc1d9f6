"""The dynamics map's kernel per pose against an older revision's, in one process, alternately.

The baseline is the package at ``--baseline`` (a git revision of this checkout) copied to a
temporary folder as ``cmrobot_baseline`` (its own imports renamed), so that both run in this
process: D's map on the same grid, baseline then this code, ``--rounds`` times, each with its
robot, beam model and workers built before the clock starts (the warm kernel of issue 14:
target <= 2 s for the 41 x 41 map on 2 cores). The machine's load falls on both alike, which
makes the ratio the figure to read on a shared machine. Reported per pose, with the load
average before and after: the wall time (best round) and the CPU time of this process and its
pool's workers (best round: the kernel's own cost, less sensitive to other jobs than the wall
time); and the largest relative difference of each of the map's arrays from the baseline's.

Run: ``python benchmarks/bench_map_kernel.py [--baseline main] [--grid 41] [--rounds 2]
[--executor processes --workers 2]``.
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
#: The top-level folders that make the installed package (pyproject's package-dir).
PARTS = {"cmrobot": "", "fem": "fem", "urdf": "urdf", "viz": "viz"}
NAME = "cmrobot_baseline"


def baseline_package(revision: str, folder: Path) -> None:
    """``revision``'s package under ``folder / NAME`` with its ``cmrobot`` imports renamed."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, *PARTS], check=True, capture_output=True).stdout
    source = folder / "source"
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(source, filter="data")
    target = folder / NAME
    shutil.copytree(source / "cmrobot", target)
    for part, inside in PARTS.items():
        if inside:
            shutil.copytree(source / part, target / inside)
    imports = re.compile(r"\b(from|import) cmrobot\b|\bcmrobot\.")
    for path in target.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        path.write_text(imports.sub(lambda m: f"{m.group(1)} {NAME}" if m.group(1) else f"{NAME}.", text), encoding="utf-8")


def cpu_s() -> float:
    """CPU seconds used so far by this process and its live children (a pool's workers; psutil
    comes with dask[distributed])."""
    me = psutil.Process()
    times = [me.cpu_times(), *(child.cpu_times() for child in me.children(recursive=True))]
    return sum(t.user + t.system for t in times)


def run(packages: dict, grid: int, rounds: int, kind: str, workers: int | None) -> dict:
    """Best wall and CPU seconds of D's map per package over ``rounds`` alternating runs, and the maps."""
    loaded = {}
    for label, name in packages.items():
        package = importlib.import_module(name)
        maps = importlib.import_module(f"{name}.dynamics.maps")
        executors = importlib.import_module(f"{name}.executors")
        loaded[label] = (package.load("D"), maps.dynamics_map, executors.Executor(kind, workers=workers).session())
    sessions = {label: entry[2].__enter__() for label, entry in loaded.items()}
    try:
        for label, (robot, dynamics_map, _) in loaded.items():  # warm: section solutions, every worker's state
            dynamics_map(robot, 2 * sessions[label].parallelism, executor=sessions[label], progress=False)
        wall = {label: [] for label in loaded}
        cpu = {label: [] for label in loaded}
        results = {}
        for _ in range(rounds):
            for label, (robot, dynamics_map, _) in loaded.items():
                start_cpu, start = cpu_s(), time.perf_counter()
                results[label] = dynamics_map(robot, grid, executor=sessions[label], progress=False)
                wall[label].append(time.perf_counter() - start)
                cpu[label].append(cpu_s() - start_cpu)
    finally:
        for _, _, session in loaded.values():
            session.__exit__(None, None, None)
    return {"wall": {k: min(v) for k, v in wall.items()}, "cpu": {k: min(v) for k, v in cpu.items()}, "maps": results}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", default="main", help="git revision of the baseline (default main)")
    parser.add_argument("--grid", type=int, default=41, help="points per axis (default 41)")
    parser.add_argument("--rounds", type=int, default=2, help="alternating runs of each (default 2)")
    parser.add_argument("--executor", choices=("serial", "processes"), default="serial")
    parser.add_argument("--workers", type=int)
    args = parser.parse_args(argv)
    load = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory(prefix="bench-map-kernel-") as folder:
        baseline_package(args.baseline, Path(folder))
        sys.path.insert(0, folder)  # worker processes start with this process's path
        out = run({"baseline": NAME, "this": "cmrobot"}, args.grid, args.rounds, args.executor, args.workers)
    load.append(os.getloadavg()[0])
    maps = out.pop("maps")
    poses = int(maps["this"].grid.inside.sum())
    quantities = importlib.import_module("cmrobot.dynamics.maps")
    difference = {}
    for name in (*quantities.QUANTITIES, *quantities.TRUNCATION):
        old, new = getattr(maps["baseline"], name), getattr(maps["this"], name)
        ok = np.isfinite(old) & (old != 0)
        difference[name] = float(np.max(np.abs(new[ok] / old[ok] - 1.0))) if ok.any() else 0.0
    print(f"D's {args.grid} x {args.grid} dynamics map ({poses} poses), executor {args.executor}, baseline {args.baseline}, "
          f"best of {args.rounds} alternating runs, load average (1 min) {load[0]:.1f} before, {load[1]:.1f} after")
    for label in ("baseline", "this"):
        cpu = f", CPU {1e3 * out['cpu'][label] / poses:.2f} ms a pose (this process and its workers)"
        print(f"  {label:8s}: {out['wall'][label]:7.2f} s, {1e3 * out['wall'][label] / poses:6.2f} ms a pose{cpu}")
    print(f"  baseline / this: wall {out['wall']['baseline'] / out['wall']['this']:.2f} x, CPU {out['cpu']['baseline'] / out['cpu']['this']:.2f} x")
    print("  largest relative difference from the baseline: " + ", ".join(f"{k} {v:.1e}" for k, v in difference.items()))
    print(json.dumps({"grid": args.grid, "poses": poses, "executor": args.executor, "baseline": args.baseline, "load_average": load, **out,
                      "relative_difference": difference}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
