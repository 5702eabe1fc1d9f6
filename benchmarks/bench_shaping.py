"""Input-shaping speed: design a shaper and apply it to a 1 kHz, 1 s joint reference (n x 4).

The issue's bar is <= 1 ms for designing and applying a shaper for one move. The ZV family
is closed form; the EI family is solved from its constraints (scipy.optimize.fsolve) once
per damping ratio and V_tol and then cached, so it is timed twice: "cold" (cache cleared
before every run: the first move at a new damping) and "warm" (every later move, any
frequency). Run: ``python benchmarks/bench_shaping.py``.

Then the comparison of the shapers on the pallet cycle for A-D (``cmrobot shaping``'s
computation: the mode maps from the disk cache, the lower and approach legs of the default
boxes, every strategy; bar <= 60 s on this 2-core machine), run twice: the first run in this
process builds the robots and beam models (and fills the cache if it is cold), the second is
what a repeated report costs. Wall and CPU time of the process are printed (``--skip-cycle``
to skip it).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cmrobot.shaping import ei, shape_reference, three_hump_ei, two_hump_ei, zv, zvd, zvdd
from cmrobot.shaping.extra_insensitive import _solution

BAR_S = 1e-3


def _reference(rate_hz: float, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """A 4-joint point-to-point reference (smooth rest-to-rest profiles) [rad]."""
    t = np.arange(int(round(rate_hz * duration_s)) + 1) / rate_hz
    s = t / duration_s
    profile = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    return t, np.outer(profile, [0.8, -0.4, 0.6, 1.2])


def _best_s(function, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rate-hz", type=float, default=1000.0)
    parser.add_argument("--duration-s", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=200, help="best of N runs")
    parser.add_argument("--skip-cycle", action="store_true", help="skip the comparison on the pallet cycle")
    parser.add_argument("--pattern", default="pallet_4x3x4", help="pallet pattern of the comparison")
    args = parser.parse_args(argv)
    t, reference = _reference(args.rate_hz, args.duration_s)
    frequency_hz, zeta = 4.2, 0.03
    rows = {}
    for design in (zv, zvd, zvdd, ei, two_hump_ei, three_hump_ei):
        def run(design=design):
            return shape_reference(t, reference, design(frequency_hz, damping_ratio=zeta))

        row = {"warm_s": _best_s(run, args.repeat)}
        if design in (ei, two_hump_ei, three_hump_ei):
            def cold(run=run):
                _solution.cache_clear()
                run()

            row["cold_s"] = _best_s(cold, max(5, args.repeat // 20))
        rows[design.__name__] = row
    shaper = zvd(frequency_hz, damping_ratio=zeta)
    apply_s = _best_s(lambda: shape_reference(t, reference, shaper), args.repeat)
    print(f"reference: {reference.shape[0]} samples x {reference.shape[1]} joints at {args.rate_hz:g} Hz; "
          f"mode {frequency_hz} Hz, zeta {zeta}")
    print(f"apply only (ZVD, 3 impulses): {apply_s * 1e3:.3f} ms")
    for name, row in rows.items():
        cold = f", cold (first design at this damping) {row['cold_s'] * 1e3:.2f} ms" if "cold_s" in row else ""
        verdict = "ok" if row["warm_s"] <= BAR_S else "OVER 1 ms"
        print(f"{name:14s} design + apply: {row['warm_s'] * 1e3:.3f} ms ({verdict}){cold}")
    print(json.dumps({"samples": int(reference.shape[0]), "joints": int(reference.shape[1]), "apply_zvd_s": apply_s, **rows}))
    if not args.skip_cycle:
        _comparison(args.pattern)
    return 0


def _comparison(pattern_name: str) -> None:
    from cmrobot.motion.pattern import load_pattern
    from cmrobot.shaping.comparison import compare_shapers

    pattern = load_pattern(pattern_name)
    runs = []
    for label in ("first run (robots built, cache filled if cold)", "again (warm)"):
        wall, cpu = time.perf_counter(), time.process_time()
        result = compare_shapers("ABCD", pattern, payloads_kg=(0.0, 20.0))
        runs.append({"run": label, "wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu,
                     "per_config_s": {c: r.settings["elapsed_s"] for c, r in result.items()}})
        print(f"comparison A-D, {label}: {runs[-1]['wall_s']:.1f} s wall ({runs[-1]['cpu_s']:.1f} s CPU); "
              + ", ".join(f"{c} {t:.1f} s" for c, t in runs[-1]["per_config_s"].items())
              + f" ({'ok' if runs[-1]['wall_s'] <= 60.0 else 'OVER 60 s'})")
    print(json.dumps({"comparison": runs}))


if __name__ == "__main__":
    raise SystemExit(main())
