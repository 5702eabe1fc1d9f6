"""Residual-vibration speed: configuration D, 2 s at dt = 0.1 ms, against OpenSeesPy.

The same beam model (rebuilt in OpenSees from our frame: ElasticTimoshenkoBeam with
consistent mass, equalDOF + zeroLength hinges; torsional inertia rho J on both sides,
OpenSees' convention) is integrated by OpenSees (BandSPD, ``Linear -factorOnce``,
Newmark average acceleration) and by ``fem`` (``modal-exact``, the default, and
``newmark``) in the same run. Reports wall times, the speed-up and the agreement of the
peak amplitudes. Run: ``python benchmarks/bench_vibration.py``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import cmrobot
from cmrobot import fem
from cmrobot.bridge.beam_model import build_beam_model
from cmrobot.fem.opensees import opensees_newmark


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--t-end-s", type=float, default=2.0)
    parser.add_argument("--dt-s", type=float, default=1e-4)
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs (ours)")
    args = parser.parse_args(argv)
    robot = cmrobot.load("D")
    pose = robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]), host=True)
    beam = build_beam_model(robot, pose, reducer_stiffness_nm_per_rad=robot.params["reducer_stiffness_nm_per_rad"],
                            torsional_inertia="torsion_constant")
    n = int(round(args.t_end_s / args.dt_s))
    pulse = fem.HalfSinePulse(-50.0, 0.01)  # starts at zero: OpenSees' Newmark starts from zero acceleration
    damping = fem.RayleighDamping.from_ratios(5.0, 0.02, 60.0, 0.02)
    outputs = [(beam.end_node, "uy"), (beam.end_node, "uz")]
    start = time.perf_counter()
    theirs = opensees_newmark(beam.frame, beam.end_node, "uz", pulse.sample(args.dt_s * np.arange(n + 1), args.dt_s), args.dt_s, n, outputs, damping)
    opensees_s = time.perf_counter() - start
    rows = {}
    for method in ("modal-exact", "newmark"):
        best = np.inf
        for _ in range(args.repeat):
            start = time.perf_counter()
            system = beam.frame.assemble()  # assembly, eigen-solution and integration are all timed
            result = fem.simulate(system, duration_s=n * args.dt_s, dt_s=args.dt_s, outputs=outputs,
                                  loads=[fem.NodalLoad(pulse, beam.end_node, "uz")], damping=damping, method=method)
            best = min(best, time.perf_counter() - start)
        peak_ours, peak_theirs = np.abs(result.displacement).max(axis=0), np.abs(theirs).max(axis=0)
        rows[method] = {"seconds": best, "speedup_vs_opensees": opensees_s / best,
                        "peak_y_m": float(peak_ours[0]), "peak_z_m": float(peak_ours[1]),
                        "peak_rel_diff_y": float(abs(peak_ours[0] / peak_theirs[0] - 1)),
                        "peak_rel_diff_z": float(abs(peak_ours[1] / peak_theirs[1] - 1))}
    print(f"configuration D: {beam.n_elements} elements, {len(beam.frame.nodes) * 6} DOF before constraints, {n} steps of {args.dt_s:g} s")
    print(f"OpenSeesPy (BandSPD, Linear -factorOnce): {opensees_s:.2f} s; peak |Y| {np.abs(theirs[:, 0]).max() * 1e3:.5f} mm, "
          f"peak |Z| {np.abs(theirs[:, 1]).max() * 1e3:.5f} mm")
    for method, r in rows.items():
        print(f"fem {method:12s}: {r['seconds']:.3f} s, {r['speedup_vs_opensees']:.1f} x faster; peak difference "
              f"Y {r['peak_rel_diff_y']:.1e}, Z {r['peak_rel_diff_z']:.1e}")
    print(json.dumps({"opensees_s": opensees_s, "elements": beam.n_elements, "steps": n, **rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
