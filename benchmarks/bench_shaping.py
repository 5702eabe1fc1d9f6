"""Input-shaping speed: design a shaper and apply it to a 1 kHz, 1 s joint reference (n x 4).

The issue's bar is <= 1 ms for designing and applying a shaper for one move. The ZV family
is closed form; the EI family is solved from its constraints (scipy.optimize.fsolve) once
per damping ratio and V_tol and then cached, so it is timed twice: "cold" (cache cleared
before every run: the first move at a new damping) and "warm" (every later move, any
frequency). Run: ``python benchmarks/bench_shaping.py``.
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
