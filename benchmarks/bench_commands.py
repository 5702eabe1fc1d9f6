"""The time a user waits: whole commands from a cold process, first and second run, against the old code.

For each command (``cmrobot dynamics-map --config D --grid 41 --quiet``, ``inertia-map``,
``modes``, ``vibration``) the wall time of a fresh ``python -m cmrobot ...`` subprocess is
measured (imports, model, section solutions, the work, the files):

* **first run**: an empty cache directory (``CMROBOT_CACHE_DIR`` pointing at a new folder),
  as a new user runs it;
* **second run**: the same cache directory, now holding the section solutions;
* **baseline**: the same command with ``--baseline-python`` (a Python whose ``cmrobot`` is the
  old code, e.g. the main checkout's venv), in the same run; without one, this code with
  the disk cache off (``CMROBOT_CACHE_DIR=off``).

Beside it, the warm kernel of the dynamics map (the 41 x 41 map in a process whose robot,
beam model and worker are already built) for this code and the baseline, also each in a
subprocess. Targets (issue 14): the dynamics map <= 10 s the first time, <= 5 s the second,
the warm kernel <= 2 s. Measured on a shared machine: figures are upper bounds.

Run: ``python benchmarks/bench_commands.py [--baseline-python /work/main/.venv/bin/python] [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "dynamics-map": ["dynamics-map", "--config", "D", "--grid", "41", "--quiet", "--out", "{out}"],
    "inertia-map": ["inertia-map", "--config", "D", "--quiet", "--out", "{out}"],
    "modes": ["modes", "--config", "D"],
    "vibration": ["vibration", "--config", "D"],
}

KERNEL = """
import time, cmrobot
from cmrobot.dynamics.maps import dynamics_map
robot = cmrobot.load("D")
dynamics_map(robot, 3, progress=False)  # warm: beam model, sections, worker
start = time.perf_counter()
m = dynamics_map(robot, {grid}, progress=False)
print(time.perf_counter() - start, int(m.grid.inside.sum()))
"""


def run(python: str, argv: list[str], cache: str, workdir: Path) -> float:
    """Wall time [s] of ``python -m cmrobot argv`` in a fresh process (raises if it fails)."""
    out = tempfile.mkdtemp(prefix="out-", dir=workdir)
    os.rmdir(out)  # the command makes its own output folder
    args = [a.replace("{out}", out) for a in argv]
    env = {**os.environ, "CMROBOT_CACHE_DIR": cache, "MPLBACKEND": "Agg"}
    start = time.perf_counter()
    done = subprocess.run([python, "-m", "cmrobot", *args], cwd=workdir, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{python} -m cmrobot {' '.join(args)} failed ({done.returncode}): {done.stderr[-1500:]}")
    return seconds


def kernel(python: str, grid: int, cache: str) -> tuple[float, int]:
    """``(seconds, poses)`` of a warm dynamics map in a fresh process."""
    env = {**os.environ, "CMROBOT_CACHE_DIR": cache}
    done = subprocess.run([python, "-c", KERNEL.format(grid=grid)], env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if done.returncode != 0:
        raise RuntimeError(f"warm kernel on {python} failed: {done.stderr[-1500:]}")
    seconds, poses = done.stdout.split()[-2:]
    return float(seconds), int(poses)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline-python", help="a Python whose cmrobot is the old code (default: this code, disk cache off)")
    parser.add_argument("--commands", default=",".join(COMMANDS), help=f"which of {', '.join(COMMANDS)}")
    parser.add_argument("--grid", type=int, default=41, help="grid of the warm kernel (default 41)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    baseline_python = args.baseline_python or sys.executable
    baseline_cache = None if args.baseline_python else "off"
    rows = {}
    with tempfile.TemporaryDirectory(prefix="bench-commands-") as tmp:
        work = Path(tmp)
        for name in args.commands.split(","):
            argv_ = COMMANDS[name]
            cache = str(work / f"cache-{name}")  # empty: the first run fills it
            old_cache = baseline_cache or str(work / f"baseline-cache-{name}")
            rows[name] = {
                "baseline_s": run(baseline_python, argv_, old_cache, work),
                "first_s": run(sys.executable, argv_, cache, work),
                "second_s": run(sys.executable, argv_, cache, work),
            }
            print(f"{name:13s} baseline {rows[name]['baseline_s']:6.2f} s   first run {rows[name]['first_s']:6.2f} s   "
                  f"second run {rows[name]['second_s']:6.2f} s", file=sys.stderr, flush=True)
        warm_cache = str(work / "cache-dynamics-map")
        old_s, poses = kernel(baseline_python, args.grid, baseline_cache or warm_cache)
        new_s, _ = kernel(sys.executable, args.grid, warm_cache)
        rows["warm_kernel"] = {"grid": args.grid, "poses": poses, "baseline_s": old_s, "new_s": new_s,
                               "baseline_ms_per_pose": 1e3 * old_s / poses, "new_ms_per_pose": 1e3 * new_s / poses}
    print(f"warm dynamics-map kernel ({args.grid}^2, {poses} poses): baseline {old_s:.2f} s, new {new_s:.2f} s "
          f"({1e3 * new_s / poses:.2f} ms per pose, {old_s / new_s:.2f} x)", file=sys.stderr)
    rows["baseline"] = args.baseline_python or "this code, CMROBOT_CACHE_DIR=off"
    rows["load_average"] = os.getloadavg()
    if args.json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
