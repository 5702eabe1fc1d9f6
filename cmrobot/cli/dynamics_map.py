"""The ``dynamics-map`` sub-command: frequencies, compliance and residual vibration over the workspace."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from cmrobot import fem
from cmrobot.bridge.sections import solve_sections_ahead
from cmrobot.cli.common import (
    add_executor_arguments,
    add_force_arguments,
    add_model_arguments,
    add_payload_axis_arguments,
    add_settling_arguments,
    angle_argument,
    check_grid,
    executor_from_args,
    force_from_args,
    integer_argument,
    model_overrides,
    parse_config_list,
    payload_masses_from_args,
    payload_of_mass,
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
    shown_name,
)
from cmrobot.dynamics.payload_maps import dynamics_maps_by_payload
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation
from cmrobot.errors import InputError, translate_fem_errors
from cmrobot.io import OutputDir, write_bytes, write_csv, write_json, write_text
from cmrobot.rigid.loader import load
from cmrobot.rigid.payload import check_rated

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
change relative to A), summary.json. With a payload axis (--payload-kg 0,10,20) one map per
configuration and payload in the same run and folder: dynamics_<C>_<M>kg.csv/.png,
overview_<M>kg.png, comparison_<M>kg.png, payload.png (every configuration's mean and
range against the payload), one comparison.md and one summary.json (by_payload_kg).
"""


def write_dynamics_csv(path, dmap) -> None:
    """One row per inside node, the columns of :meth:`DynamicsMap.csv_header` (17 digits)."""
    write_csv(path, dmap.csv_header(), ([float(v) for v in row[:-1]] + [row[-1]] for row in dmap.csv_rows()))


def _settings(args) -> tuple[Excitation, fem.RayleighDamping]:
    excitation = Excitation("rectangular", force_from_args(args, command="cmrobot dynamics-map"), args.pulse_s, args.direction)
    if args.alpha is None and args.beta is None:
        return excitation, DEFAULT_DAMPING
    return excitation, translate_fem_errors(fem.RayleighDamping)(args.alpha or 0.0, args.beta or 0.0)


def _summary(args, maps: dict, comparison, excitation, damping, payload) -> dict:
    first = next(iter(maps.values()))
    return {
        "grid": {"kind": "host", "points_per_axis": args.grid, "theta1_deg": args.theta1, "theta4_deg": args.theta4,
                 "note": "host grid: the same end-effector poses in every configuration"},
        "excitation": excitation.to_dict(),
        "damping": {"alpha_per_s": damping.alpha_per_s, "beta_s": damping.beta_s},
        "n_modes": first.n_modes, "truncation_target": first.truncation_target, "threshold_ratio": first.threshold_ratio,
        "settle_tolerance_m": first.settle_tolerance_m,
        "units": {**first.shown_units(), "change_percent": "100 (value - baseline) / baseline"},
        "maps": {config: {"settings": m.settings, "stats": {shown_name(name)[0]: m.shown_stats(name).to_dict() for name in QUANTITIES},
                          "truncation_ratio_max": m.truncation_ratio().to_dict(), "modes_used_max": int(np.nanmax(m.modes_used)) if np.isfinite(m.modes_used).any() else None,
                          "mechanism_poses": int(m.mechanism.sum()),
                          "mechanism_notes": [{"host_theta_deg": list(p), "message": msg} for p, msg in m.mechanism_notes],
                          "max_closure_gap_m": m.max_residual_m}
                 for config, m in maps.items()},
        "payload": None if payload is None else payload.to_dict(first.params),
        "comparison": comparison.to_dict(),
    }


def _map_options(args) -> dict:
    """The keyword options of every map of the run."""
    if not args.max_hours > 0:  # NaN fails too; inf: no limit
        raise InputError(f"--max-hours {args.max_hours!r} must be a number > 0 [h] (the longest estimated run allowed), e.g. 2")
    excitation, damping = _settings(args)
    settling = settling_from_args(args)
    return {"progress": False if args.quiet else None, "theta1_rad": np.radians(args.theta1), "theta4_rad": np.radians(args.theta4),
            "excitation": excitation, "damping": damping, "n_modes": args.n_modes, "truncation_target": args.truncation_target,
            "threshold_ratio": settling["threshold_ratio"], "settle_tolerance_m": settling["settle_tolerance_m"],
            "locked": args.locked, "max_estimated_s": args.max_hours * 3600.0}


def _check_ratings(args, robots: dict, payloads: list) -> None:
    """Every payload against every robot's rated payload, before any work."""
    for robot in robots.values():
        for box in payloads:
            check_rated(box, robot.params, allow_overload=bool(args.allow_overload))


def _check_run(args, robots: dict, payloads: list, executor) -> None:
    """The whole run's estimated cost, before any map."""
    theta1, theta4 = np.radians(args.theta1), np.radians(args.theta4)
    total = len(payloads) * sum(estimate_dynamics_map(r, args.grid, n_modes=args.n_modes, locked=args.locked, theta1_rad=theta1,
                                                      theta4_rad=theta4)[0] for r in robots.values())
    masses = "" if len(payloads) == 1 else f" at {len(payloads)} payloads"
    check_cost(f"dynamics maps of {', '.join(robots)}{masses} on {args.grid} x {args.grid} nodes with {args.n_modes} modes", total,
               0.0, args.max_hours * 3600.0, workers=executor.parallelism)


def _warned(compute):
    """``compute()``, its warnings printed as one line each on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = compute()
    for w in caught:
        print(f"cmrobot dynamics-map: warning: {w.message}", file=sys.stderr)
    return result


def _compute(args, robots: dict, masses: list, payloads: list, session) -> dict:
    """``{mass_kg: {config: DynamicsMap}}``: one map per configuration and payload (on one session)."""
    options = _map_options(args)
    if len(masses) == 1:  # the robots carry the one payload already
        return {masses[0]: {c: _warned(lambda r=r: dynamics_map(r, args.grid, executor=session, **options)) for c, r in robots.items()}}
    by_payload = {m: {} for m in masses}
    for config, robot in robots.items():
        sweep = _warned(lambda robot=robot: dynamics_maps_by_payload(robot, payloads, args.grid, executor=session,
                                                                     allow_overload=bool(args.allow_overload), **options))
        for mass, dmap in zip(sweep.payload_kg, sweep.maps):
            by_payload[mass][config] = dmap
    return by_payload


#: The figures' resolution [dots per inch].
_FIGURE_DPI = 150
#: What each figure kind of :func:`_figure_png` plots (names in :mod:`cmrobot.viz`).
_PLOTS = {"map": "plot_dynamics_map", "overview": "plot_dynamics_overview", "comparison": "plot_dynamics_comparison",
          "payload": "plot_dynamics_by_payload"}


def _figure_png(job: tuple[str, object]) -> bytes:
    """The PNG bytes of one figure ``(kind, data)`` of the run, drawn wherever the session runs it."""
    import matplotlib

    matplotlib.use("Agg")
    from cmrobot import viz

    kind, data = job
    return viz.png_bytes({kind: getattr(viz, _PLOTS[kind])(data)}, dpi=_FIGURE_DPI)[kind]


def _write_map(out, dmap, suffix: str, mass: float, figures: dict) -> None:
    """The map's CSV; its figure added to ``figures`` (file name -> job of :func:`_figure_png`)."""
    write_dynamics_csv(out / f"dynamics_{dmap.config}{suffix}.csv", dmap)
    figures[f"dynamics_{dmap.config}{suffix}.png"] = ("map", dmap)
    f, z = dmap.stats("in_plane_hz"), dmap.shown_stats("max_z_m")
    print(f"configuration {dmap.config}{f', payload {mass:g} kg' if suffix else ''}: first in-plane mode {f.min:.2f}-{f.max:.2f} Hz, "
          f"max |Z| {z.min:.4f}-{z.max:.4f} mm, peaks' truncation bound <= {100 * dmap.truncation_ratio().larger_peak:.2g} % "
          f"of the larger peak, {int(dmap.mechanism.sum())} mechanism poses", file=sys.stderr)


def _write_set(args, out, maps: dict, suffix: str, mass: float, payload, figures: dict) -> tuple[dict, str]:
    """One payload's maps and comparison (its figures added to ``figures``); ``(summary, comparison table)``."""
    for dmap in maps.values():
        _write_map(out, dmap, suffix, mass, figures)
    first = next(iter(maps.values()))
    baseline = "A" if "A" in maps else next(iter(maps))
    comparison = compare_dynamics_maps(maps, baseline=baseline)
    table = dynamics_comparison_markdown(comparison, grid_note=f", {args.grid} x {args.grid}"
                                         + (f", payload {mass:g} kg" if suffix else ""))
    if len(maps) > 1:
        figures[f"overview{suffix}.png"] = ("overview", maps)
    figures[f"comparison{suffix}.png"] = ("comparison", comparison)
    return _summary(args, maps, comparison, first.excitation, first.damping, payload), table


def _cmd_dynamics_map(args) -> int:
    check_grid(args.grid)
    _map_options(args)  # bad options refused before any model is loaded
    executor = executor_from_args(args)
    masses = payload_masses_from_args(args)
    payloads = [payload_of_mass(args, m) for m in masses]
    single = payloads[0] if len(masses) == 1 else None  # one payload: carried by the robots, as before the axis
    configs = parse_config_list(args.config)
    with executor.session() as session:  # one pool / cluster for every map
        session.start()  # the workers start while the models (and matplotlib) load
        import matplotlib

        matplotlib.use("Agg")
        robots = {config: load(config, payload=single, allow_overload=bool(args.allow_overload), **model_overrides(args))
                  for config in configs}
        _check_ratings(args, robots, payloads)
        solve_sections_ahead(robots.values(), session=session, progress=False if args.quiet else None)  # side by side
        _check_run(args, robots, payloads, session)
        with OutputDir(args.out, what="--out") as staging:
            summary, table = _write_all(args, staging.path, _compute(args, robots, masses, payloads, session), masses, payloads,
                                        session)
    print(json.dumps(summary, indent=2) if args.json else table)
    print(staging.summary(), file=sys.stderr)
    return 0


def _write_all(args, out, by_payload: dict, masses: list, payloads: list, session) -> tuple[dict, str]:
    """Every payload's files in ``out``, the figures drawn side by side on ``session``; ``(summary, comparison table)``."""
    figures: dict = {}
    if len(masses) == 1:
        summary, table = _write_set(args, out, by_payload[masses[0]], "", masses[0], payloads[0], figures)
    else:
        sets = {m: _write_set(args, out, by_payload[m], f"_{m:g}kg", m, box, figures) for m, box in zip(masses, payloads)}
        summary = {"payload_kg": masses, "units": {"payload": "kg"},
                   "note": "one map per configuration and payload (files *_<M>kg.*); a point mass (or --payload-box-m) "
                           "fixed to the gripper; 0 kg: the empty gripper",
                   "by_payload_kg": {f"{m:g}": s for m, (s, _) in sets.items()}}
        table = "\n".join(f"### Payload {m:g} kg\n\n{t}" for m, (_, t) in sets.items())
        figures["payload.png"] = ("payload", by_payload)
    pngs = session.map(_figure_png, list(figures.values()), desc="figures", progress=False if args.quiet else None)
    for name, png in zip(figures, pngs):
        write_bytes(out / name, png)
    write_json(out / "summary.json", summary)
    write_text(out / "comparison.md", table)
    return summary, table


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
    add_payload_axis_arguments(p, layout="several in one run: files dynamics_<C>_<M>kg.csv/.png, comparison_<M>kg.png, "
                                         "payload.png (against the payload) and one summary.json")
    add_executor_arguments(p, default="auto")
    p.set_defaults(handler=_cmd_dynamics_map)
