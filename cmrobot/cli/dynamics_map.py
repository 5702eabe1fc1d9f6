"""The ``dynamics-map`` sub-command: frequencies, compliance and residual vibration over the workspace."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from cmrobot import fem
from cmrobot.cli.common import (
    add_executor_arguments,
    add_force_arguments,
    add_model_arguments,
    add_payload_arguments,
    add_settling_arguments,
    angle_argument,
    check_grid,
    executor_from_args,
    force_from_args,
    integer_argument,
    load_robot,
    parse_config_list,
    payload_from_args,
    settling_from_args,
)
from cmrobot.dynamics.maps import (
    DEFAULT_N_MODES,
    DEFAULT_TRUNCATION_TARGET,
    QUANTITIES,
    check_cost,
    compare_dynamics_maps,
    dynamics_comparison_markdown,
    dynamics_map,
    estimate_dynamics_map,
)
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation
from cmrobot.errors import translate_fem_errors
from cmrobot.io import OutputDir, write_csv, write_json, write_text

__all__ = ["add_commands", "write_dynamics_csv"]

HELP = """\
For every node of a host-angle grid over the workspace (the same end-effector poses in
every configuration; theta2 x host thetaA3, theta1 and theta4 fixed) the Timoshenko beam
model of the closed pose gives:
  lateral_hz, in_plane_hz      first lateral / in-plane natural frequency [Hz], told apart
                               by the direction A13 moves in the mode (lateral: mostly along
                               the arm plane's normal, world x at theta1 = 0);
  compliance_y/z_mm_per_n      static compliance of A13 along world Y / Z [mm/N];
  max_y_mm, max_z_mm           largest |Y|, |Z| displacement of A13 after the pulse [mm];
  period_s                     dominant damped period of the response along the pulse [s];
  attenuation_s                time after the pulse from which that response stays within
                               --threshold x its peak (or --settle-tolerance-mm) [s] (on
                               the analytic response: the window is as long as it needs
                               to be, so it always settles);
  truncation_y/z_mm            bound of the peaks' mode-truncation error [mm];
  modes_used                   modes superposed there (more where the bound needed them).
The pulse is rectangular at A13 (default -50 N for 10 ms along Z); its response is the
exact modal solution (each mode's state at the end of the pulse, then free decay) of the
lowest --n-modes modes (more where a truncation bound exceeds --truncation-target
of the larger peak), Rayleigh damping 2 % at 5 and 60 Hz unless --alpha/--beta. Poses
where the beam model is a mechanism are reported, NaN and flagged (mechanism = 1).
Outputs in --out: dynamics_<C>.csv (one row per node), dynamics_<C>.png, overview.png
(2 x configurations), comparison.md and comparison.png (mean/max/min per configuration,
change relative to A), summary.json.
"""


def write_dynamics_csv(path, dmap) -> None:
    """One row per inside node, the columns of :meth:`DynamicsMap.csv_header` (17 digits)."""
    write_csv(path, dmap.csv_header(), ([float(v) for v in row[:-1]] + [row[-1]] for row in dmap.csv_rows()))


def _settings(args) -> tuple[Excitation, fem.RayleighDamping]:
    excitation = Excitation("rectangular", force_from_args(args, command="cmrobot dynamics-map"), args.pulse_s, args.direction)
    if args.alpha is None and args.beta is None:
        return excitation, DEFAULT_DAMPING
    return excitation, translate_fem_errors(fem.RayleighDamping)(args.alpha or 0.0, args.beta or 0.0)


def _summary(args, maps: dict, comparison: dict, excitation, damping) -> dict:
    first = next(iter(maps.values()))
    payload = payload_from_args(args)
    return {
        "grid": {"kind": "host", "points_per_axis": args.grid, "theta1_deg": args.theta1, "theta4_deg": args.theta4,
                 "note": "host grid: the same end-effector poses in every configuration"},
        "excitation": excitation.to_dict(),
        "damping": {"alpha_per_s": damping.alpha_per_s, "beta_s": damping.beta_s},
        "n_modes": first.n_modes, "truncation_target": first.truncation_target, "threshold_ratio": first.threshold_ratio,
        "settle_tolerance_m": first.settle_tolerance_m,
        "units": {**first.units, "change_percent": "100 (value - baseline) / baseline"},
        "maps": {config: {"settings": m.settings, "stats": {name: m.stats(name).to_dict() for name in (*QUANTITIES,)},
                          "truncation_ratio_max": m.truncation_ratio(), "modes_used_max": int(np.nanmax(m.modes_used)) if np.isfinite(m.modes_used).any() else None,
                          "mechanism_poses": int(m.mechanism.sum()),
                          "mechanism_notes": [{"host_theta_deg": list(p), "message": msg} for p, msg in m.mechanism_notes],
                          "max_closure_gap_m": m.max_residual_m}
                 for config, m in maps.items()},
        "payload": None if payload is None else payload.to_dict(first.params),
        "comparison": comparison,
    }


def _cmd_dynamics_map(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmrobot.viz import plot_dynamics_comparison, plot_dynamics_map, plot_dynamics_overview, save_figure

    check_grid(args.grid)
    excitation, damping = _settings(args)
    settling = settling_from_args(args)
    executor = executor_from_args(args)
    configs = parse_config_list(args.config)
    robots = {config: load_robot(args, config) for config in configs}
    theta1, theta4 = np.radians(args.theta1), np.radians(args.theta4)
    total = sum(estimate_dynamics_map(r, args.grid, n_modes=args.n_modes, locked=args.locked, theta1_rad=theta1, theta4_rad=theta4)[0]
                for r in robots.values())
    check_cost(f"dynamics maps of {', '.join(configs)} on {args.grid} x {args.grid} nodes with {args.n_modes} modes", total,
               0.0, args.max_hours * 3600.0, workers=executor.parallelism)
    with OutputDir(args.out, what="--out") as staging, executor.session() as session:  # one pool / cluster for every configuration
        out = staging.path
        maps = {}
        for config, robot in robots.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                dmap = dynamics_map(robot, args.grid, executor=session, progress=False if args.quiet else None,
                                    theta1_rad=theta1, theta4_rad=theta4, excitation=excitation, damping=damping,
                                    n_modes=args.n_modes, truncation_target=args.truncation_target,
                                    threshold_ratio=settling["threshold_ratio"],
                                    settle_tolerance_m=settling["settle_tolerance_m"], locked=args.locked,
                                    max_estimated_s=args.max_hours * 3600.0)
            for w in caught:
                print(f"cmrobot dynamics-map: warning: {w.message}", file=sys.stderr)
            maps[config] = dmap
            write_dynamics_csv(out / f"dynamics_{config}.csv", dmap)
            fig = plot_dynamics_map(dmap)
            save_figure(fig, out / f"dynamics_{config}.png")
            plt.close(fig)
            f, z = dmap.stats("in_plane_hz"), dmap.stats("max_z_mm")
            print(f"configuration {config}: first in-plane mode {f.min:.2f}-{f.max:.2f} Hz, max |Z| {z.min:.4f}-{z.max:.4f} mm, "
                  f"peaks' truncation bound <= {100 * dmap.truncation_ratio()['larger_peak']:.2g} % of the larger peak, "
                  f"{int(dmap.mechanism.sum())} mechanism poses",
                  file=sys.stderr)
        baseline = "A" if "A" in maps else next(iter(maps))
        comparison = compare_dynamics_maps(maps, baseline=baseline)
        summary = _summary(args, maps, comparison, excitation, damping)
        write_json(out / "summary.json", summary)
        table = dynamics_comparison_markdown(comparison, grid_note=f", {args.grid} x {args.grid}")
        write_text(out / "comparison.md", table)
        if len(maps) > 1:
            fig = plot_dynamics_overview(maps)
            save_figure(fig, out / "overview.png")
            plt.close(fig)
        fig = plot_dynamics_comparison(comparison)
        save_figure(fig, out / "comparison.png")
        plt.close(fig)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(table)
    print(staging.summary(), file=sys.stderr)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register ``dynamics-map``."""
    p = sub.add_parser("dynamics-map", help="maps of natural frequencies, compliance and residual vibration over the workspace",
                       description=HELP, epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="all", help="'all' or a comma list of A, B, C, D (default all)")
    p.add_argument("--grid", type=integer_argument, default=41, help="points per axis of the host-angle grid (>= 2, default 41)")
    p.add_argument("--theta1", type=angle_argument(1), default=0.0, help="base yaw [deg] (default 0)")
    p.add_argument("--theta4", type=angle_argument(4), default=0.0, help="host gripper angle [deg] (default 0)")
    add_force_arguments(p, help="pulse force at A13 [N] (default -50, the paper's)")
    p.add_argument("--pulse-s", type=float, default=0.01, help="pulse duration [s] (default 0.01)")
    p.add_argument("--direction", choices=("x", "y", "z"), default="z", help="world axis of the pulse (default z)")
    p.add_argument("--alpha", type=float, help="Rayleigh alpha [1/s] (default: 2 %% at 5 and 60 Hz)")
    p.add_argument("--beta", type=float, help="Rayleigh beta [s]")
    p.add_argument("--n-modes", type=int, default=DEFAULT_N_MODES, help=f"lowest modes superposed (default {DEFAULT_N_MODES})")
    p.add_argument("--truncation-target", type=float, default=DEFAULT_TRUNCATION_TARGET,
                   help=f"add modes (1.5 x as many, up to 4 x --n-modes) where a peak's truncation bound exceeds this share of the "
                        f"larger peak (default {DEFAULT_TRUNCATION_TARGET:g})")
    add_settling_arguments(p)
    p.add_argument("--locked", action="store_true", help="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")
    p.add_argument("--max-hours", type=float, default=2.0, help="refuse a run estimated to take longer [h] (default 2)")
    p.add_argument("--out", type=Path, default=Path("dynamics"), help="output folder (default ./dynamics)")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the comparison table")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_model_arguments(p)
    add_payload_arguments(p)
    add_executor_arguments(p)
    p.set_defaults(handler=_cmd_dynamics_map)
