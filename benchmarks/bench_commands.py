"""The time a user waits: whole commands from a cold process, first and second run, against the old code.

For each command (``cmrobot dynamics-map --config D --grid 41 --quiet``, ``inertia-map``,
``modes``, ``vibration``), as typed (their default executors: ``auto`` for the dynamics
map), the wall time of a fresh ``python -m cmrobot ...`` subprocess is measured (imports,
model, section solutions, the work, the files), and its CPU time (the subprocess and the
worker processes it started):

* **first run**: an empty cache directory (``CMROBOT_CACHE_DIR`` pointing at a new folder),
  as a new user runs it;
* **second run**: the same cache directory, now holding the section solutions;
* **baseline**: the same command with ``--baseline-python`` (a Python whose ``cmrobot`` is the
  old code, e.g. the main checkout's venv), run just before this code's first run, in the
  same run; without one, this code with the disk cache off (``CMROBOT_CACHE_DIR=off``).

With ``--repeat N`` the three runs are repeated N times, alternating old and new code so
that the machine's load falls on both alike; the least of each is reported (the least
disturbed run), with the load average before each run.

Beside each command's wait, its work in a warm process (``warm``: the same call a second
time in a process whose robot, beam model and section solutions are built; :data:`WARM`),
and for the dynamics map the warm kernel (the 41 x 41 map in a process whose robot, beam
model and worker are already built) for the baseline (serial) and this code (serial, and on
an ``auto`` session whose worker is up), each in a subprocess. Targets (issue 14):
the dynamics map <= 10 s the first time, <= 5 s the second, the warm kernel <= 2 s.
Measured on a shared machine: figures are upper bounds.

Run: ``python benchmarks/bench_commands.py [--baseline-python /work/main/.venv/bin/python] [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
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

#: Each command's work in a running process whose robot (and beam model, section solutions)
#: are built: the same call a second time, timed (CPU and wall of this process); what a user of
#: the library or the service waits for once the process is warm.
WARM = {
    "inertia-map": """
import time, cmrobot
from cmrobot.inertia.maps import inertia_map
robot = cmrobot.load("D")
inertia_map(robot, 101, progress=False)
start, cpu = time.perf_counter(), time.process_time()
inertia_map(robot, 101, progress=False)
print(time.perf_counter() - start, time.process_time() - cpu)
""",
    "modes": """
import time, numpy as np, cmrobot
from cmrobot.dynamics.vibration import natural_frequencies
robot = cmrobot.load("D")
pose = robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]))
natural_frequencies(robot, pose, n_modes=10)
start, cpu = time.perf_counter(), time.process_time()
natural_frequencies(robot, pose, n_modes=10)
print(time.perf_counter() - start, time.process_time() - cpu)
""",
    "vibration": """
import time, numpy as np, cmrobot
from cmrobot.dynamics.vibration import simulate_vibration
robot = cmrobot.load("D")
pose = robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]))
simulate_vibration(robot, pose)
start, cpu = time.perf_counter(), time.process_time()
simulate_vibration(robot, pose)
print(time.perf_counter() - start, time.process_time() - cpu)
""",
}

KERNEL = """
import time, cmrobot
from cmrobot.dynamics.maps import dynamics_map
from cmrobot.executors import Executor
robot = cmrobot.load("D")
if "{executor}" == "serial":
    dynamics_map(robot, 3, progress=False)  # warm: beam model, sections, worker
    start = time.perf_counter()
    m = dynamics_map(robot, {grid}, progress=False)
    print(time.perf_counter() - start, int(m.grid.inside.sum()))
else:
    with Executor("{executor}").session() as session:
        dynamics_map(robot, 15, executor=session, progress=False)  # warm, here and in the worker
        start = time.perf_counter()
        m = dynamics_map(robot, {grid}, executor=session, progress=False)
        print(time.perf_counter() - start, int(m.grid.inside.sum()))
"""


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(python: str, argv: list[str], cache: str, workdir: Path) -> dict:
    """``{"wall_s", "cpu_s", "load"}`` of ``python -m cmrobot argv`` in a fresh process (raises if it fails):
    wall and CPU time [s] (the process and the workers it waited for) and the 1-minute load average before it."""
    out = tempfile.mkdtemp(prefix="out-", dir=workdir)
    os.rmdir(out)  # the command makes its own output folder
    args = [a.replace("{out}", out) for a in argv]
    env = {**os.environ, "CMROBOT_CACHE_DIR": cache, "MPLBACKEND": "Agg"}
    load, cpu = os.getloadavg()[0], _children_cpu_s()
    start = time.perf_counter()
    done = subprocess.run([python, "-m", "cmrobot", *args], cwd=workdir, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{python} -m cmrobot {' '.join(args)} failed ({done.returncode}): {done.stderr[-1500:]}")
    return {"wall_s": seconds, "cpu_s": _children_cpu_s() - cpu, "load": load}


def kernel(python: str, grid: int, cache: str, executor: str = "serial") -> tuple[float, int]:
    """``(seconds, poses)`` of a warm dynamics map in a fresh process."""
    env = {**os.environ, "CMROBOT_CACHE_DIR": cache}
    done = subprocess.run([python, "-c", KERNEL.format(grid=grid, executor=executor)], env=env, capture_output=True, text=True,
                          cwd=tempfile.gettempdir())
    if done.returncode != 0:
        raise RuntimeError(f"warm kernel on {python} failed: {done.stderr[-1500:]}")
    seconds, poses = done.stdout.split()[-2:]
    return float(seconds), int(poses)


def warm(python: str, name: str, cache: str) -> tuple[float, float]:
    """``(wall, CPU)`` [s] of command ``name``'s work done a second time in a warm process (:data:`WARM`)."""
    env = {**os.environ, "CMROBOT_CACHE_DIR": cache}
    done = subprocess.run([python, "-c", WARM[name]], env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if done.returncode != 0:
        raise RuntimeError(f"warm {name} on {python} failed: {done.stderr[-1500:]}")
    seconds, cpu = done.stdout.split()[-2:]
    return float(seconds), float(cpu)


def _least(runs: list[dict]) -> dict:
    """The least disturbed of repeated runs (least wall time), with every run's figures beside it."""
    best = min(runs, key=lambda r: r["wall_s"])
    return {**best, "runs": runs}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline-python", help="a Python whose cmrobot is the old code (default: this code, disk cache off)")
    parser.add_argument("--commands", default=",".join(COMMANDS), help=f"which of {', '.join(COMMANDS)}")
    parser.add_argument("--grid", type=int, default=41, help="grid of the warm kernel (default 41)")
    parser.add_argument("--repeat", type=int, default=1, help="repetitions, old and new code alternating (default 1)")
    parser.add_argument("--no-kernel", action="store_true", help="leave out the warm kernels")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    baseline_python = args.baseline_python or sys.executable
    baseline_cache = None if args.baseline_python else "off"
    rows = {}
    with tempfile.TemporaryDirectory(prefix="bench-commands-") as tmp:
        work = Path(tmp)
        for name in args.commands.split(","):
            argv_ = COMMANDS[name]
            runs = {"baseline": [], "first": [], "second": []}
            for k in range(args.repeat):
                cache = str(work / f"cache-{name}-{k}")  # empty: the first run fills it
                old_cache = baseline_cache or str(work / f"baseline-cache-{name}-{k}")
                runs["baseline"].append(run(baseline_python, argv_, old_cache, work))
                runs["first"].append(run(sys.executable, argv_, cache, work))
                runs["second"].append(run(sys.executable, argv_, cache, work))
            rows[name] = {what: _least(r) for what, r in runs.items()}
            if name in WARM and not args.no_kernel:  # beside the user's wait: the same work in a warm process
                wall_s, cpu_s = warm(sys.executable, name, str(work / f"cache-{name}-0"))
                rows[name]["warm"] = {"wall_s": wall_s, "cpu_s": cpu_s, "load": os.getloadavg()[0]}
            print(f"{name:13s} " + "   ".join(f"{what} {rows[name][what]['wall_s']:6.2f} s (CPU {rows[name][what]['cpu_s']:5.2f} s, "
                                               f"load {rows[name][what]['load']:.1f})" for what in rows[name]), file=sys.stderr, flush=True)
        if not args.no_kernel:
            warm_cache = str(work / "cache-dynamics-map-0")
            old_s, poses = kernel(baseline_python, args.grid, baseline_cache or warm_cache)
            new_s, _ = kernel(sys.executable, args.grid, warm_cache)
            auto_s, _ = kernel(sys.executable, args.grid, warm_cache, "auto")
            rows["warm_kernel"] = {"grid": args.grid, "poses": poses, "baseline_s": old_s, "new_s": new_s, "auto_s": auto_s,
                                   "baseline_ms_per_pose": 1e3 * old_s / poses, "new_ms_per_pose": 1e3 * new_s / poses}
            print(f"warm dynamics-map kernel ({args.grid}^2, {poses} poses): baseline {old_s:.2f} s, new {new_s:.2f} s serial "
                  f"({1e3 * new_s / poses:.2f} ms per pose, {old_s / new_s:.2f} x), {auto_s:.2f} s on auto", file=sys.stderr)
    rows["baseline"] = args.baseline_python or "this code, CMROBOT_CACHE_DIR=off"
    rows["load_average"] = os.getloadavg()
    if args.json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
