"""Sub-commands of the inertia layer: inertia, inertia-map, fit-inertia."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cmrobot.cli.common import (
    add_executor_arguments,
    add_model_arguments,
    add_payload_arguments,
    add_payload_axis_arguments,
    add_pose_arguments,
    angle_argument,
    check_grid,
    executor_from_args,
    integer_argument,
    parse_config_list,
    payload_masses_from_args,
    payload_of_mass,
    solve_pose,
)
from cmrobot.documents import inertia_document
from cmrobot.errors import InputError
from cmrobot.inertia.composite import composite_inertia, parse_point
from cmrobot.inertia.fit import DEAD_ZONE, DERIVED_SIDES, STOP_AT
from cmrobot.inertia.maps import compare_maps, comparison_markdown, inertia_map
from cmrobot.io import OutputDir, check_output_file, write_csv, write_json, write_text
from cmrobot.rigid.loader import load_urdf

__all__ = ["add_commands", "write_map_csv"]

FIT_DESCRIPTION = f"""\
Fit the free model parameters (cmrobot/inertia/fit.py FIT_BOUNDS: motor masses and cylinder
size, lengths, cranks, elbow_zero_deg, sections) to the paper's inertia figures
(cmrobot/paper/targets.yaml): the range ends of Figures 8-11 [kg m^2] (bands of 10 %) and
Table 5's D-vs-A changes [%] (bands of 3 points for Jx, 5 for Jz). Each figure's error is
divided by its band and costs nothing inside {DEAD_ZONE:.0%} of it; a Sobol sample of the
parameter box, then a bounded Levenberg-Marquardt from its best points, ending when every
fitted figure is within {STOP_AT:.0%} of its band (exit status 1 if no start gets there).
Left out and reported: Table 5's Jx max change (the paper contradicts itself) and C's Jz
minimum (out of reach of this layout). Maps on host-angle grids (the same poses in A-D).
"""

CSV_HEADER = ("theta2_deg", "theta3_host_deg", "theta3_deg", "Jx_kgm2", "Jz_kgm2")


def _point(text: str) -> np.ndarray:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise InputError(f"--about-point {text!r} must be x,y,z in m, e.g. 0,0,0") from exc
    return parse_point(values)


def write_map_csv(path, imap) -> None:
    """One row per inside node: theta2_deg, theta3_host_deg, theta3_deg, Jx_kgm2, Jz_kgm2 (17 digits)."""
    write_csv(path, CSV_HEADER, ([float(v) for v in row] for row in imap.csv_rows()))


def _cmd_inertia(args) -> int:
    robot, pose = solve_pose(args)
    result = composite_inertia(robot, pose, about_point_m=_point(args.about_point), include_fixed=not args.exclude_fixed)
    doc = inertia_document(result, pose, angles="deg")
    doc["payload"] = None if robot.payload is None else robot.payload.to_dict(robot.params)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"configuration {doc['config']} at theta {np.round(doc['theta_deg'], 4).tolist()} deg "
          f"(host {np.round(doc['host_theta_deg'], 4).tolist()} deg), fixed base {'included' if doc['include_fixed'] else 'excluded'}")
    print(f"  axes through {doc['about_point_m']} m: Jx = {doc['Jx_kgm2']:.6f}, Jy = {doc['Jy_kgm2']:.6f}, Jz = {doc['Jz_kgm2']:.6f} kg m^2")
    print(f"  mass {doc['mass_kg']:.6f} kg, centre of mass {np.round(doc['com_m'], 6).tolist()} m")
    return 0


def _generic_map(args, out: Path) -> None:
    """Map Jx, Jz of any URDF over two of its joints (others at 0)."""
    from cmrobot.inertia.generic_map import joint_grid_map

    joints = [j.strip() for j in (args.joints or "").split(",") if j.strip()]
    if len(joints) != 2 or joints[0] == joints[1]:
        raise InputError(f"--joints {args.joints!r} must name two different joints, e.g. shoulder_lift_joint,elbow_joint")
    robot = load_urdf(args.urdf)
    result = joint_grid_map(robot, joints, args.grid, about_point_m=_point(args.about_point), progress=False if args.quiet else None)
    stem = Path(args.urdf).stem
    _write_joint_grid_map(result, out, stem)


def _write_joint_grid_map(result, out: Path, stem: str) -> None:
    """inertia_<stem>.csv, inertia_<stem>.png and summary_<stem>.json in ``out`` (atomic)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmrobot.viz import save_figure

    j1, j2 = result.joints
    rows = ([float(a), float(b), float(result.Jx_kgm2[i, j]), float(result.Jz_kgm2[i, j])]
            for i, a in enumerate(np.degrees(result.axis1_rad)) for j, b in enumerate(np.degrees(result.axis2_rad)))
    write_csv(out / f"inertia_{stem}.csv", (f"{j1}_deg", f"{j2}_deg", "Jx_kgm2", "Jz_kgm2"), rows)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    x, y = np.degrees(result.axis1_rad), np.degrees(result.axis2_rad)
    for ax, name, values in zip(axes, ("Jx", "Jz"), (result.Jx_kgm2, result.Jz_kgm2)):
        filled = ax.contourf(x, y, values.T, 20, cmap="viridis")
        ax.contour(x, y, values.T, filled.levels[::4], colors="k", linewidths=0.6)
        fig.colorbar(filled, ax=ax, label=f"{name} [kg m$^2$]")
        ax.set_xlabel(f"{j1} [deg]")
        ax.set_ylabel(f"{j2} [deg]")
        ax.set_title(f"{result.robot_name}: {name}")
    save_figure(fig, out / f"inertia_{stem}.png")
    plt.close(fig)
    stats = {name: {"mean": float(v.mean()), "max": float(v.max()), "min": float(v.min())}
             for name, v in (("Jx", result.Jx_kgm2), ("Jz", result.Jz_kgm2))}
    write_json(out / f"summary_{stem}.json", {"robot": result.robot_name, "joints": list(result.joints),
                                              "about_point_m": result.about_point_m.tolist(), "units": "kg m^2, deg", **stats})


def _cmd_inertia_map(args) -> int:
    check_grid(args.grid)
    if args.joints and not args.urdf:
        raise InputError(f"--joints {args.joints!r} needs --urdf PATH (the CM configurations are mapped over "
                         "their workspace; --joints names two joints of another robot's URDF)")
    executor = executor_from_args(args)
    with OutputDir(args.out, what="--out") as staging:
        out = staging.path
        if args.urdf:
            if executor.kind != "serial":
                raise InputError(f"--urdf maps run in this process; leave out --executor {executor.kind} / --scheduler")
            _generic_map(args, out)
        else:
            _configuration_maps(args, executor, out)
    print(staging.summary(), file=sys.stderr)
    return 0


def _configuration_maps(args, executor, out: Path) -> None:
    """The maps of the CM configurations in ``out`` (with ``--payload-kg M1,M2,...`` one folder
    ``payload_<M>kg/`` per mass and payload_summary.json): CSVs, figures, summary.json, comparison.md."""
    import matplotlib

    matplotlib.use("Agg")
    point = _point(args.about_point)
    payloads = payload_masses_from_args(args)
    summaries = {}
    for mass in payloads:
        where = out if len(payloads) == 1 else out / f"payload_{mass:g}kg"
        where.mkdir(parents=True, exist_ok=True)
        summaries[f"{mass:g}"] = _map_set(args, where, executor, point, mass)
    if len(payloads) > 1:
        write_json(out / "payload_summary.json", {
            "payload_kg": payloads, "units": {"J": "kg m^2", "payload": "kg"},
            "note": "one folder per payload (payload_<M>kg/); a point mass (or --payload-box-m) fixed to the gripper",
            "by_payload_kg": {m: {c: {"Jx": d["configs"][c]["Jx"], "Jz": d["configs"][c]["Jz"]} for c in d["configs"]}
                              for m, d in summaries.items()},
        })


def _map_set(args, out: Path, executor, point, mass: float) -> dict:
    """The maps, figures and comparison of every configuration with a payload of ``mass`` kg."""
    import matplotlib.pyplot as plt

    from cmrobot.cli.common import model_overrides
    from cmrobot.rigid.loader import load
    from cmrobot.viz import plot_comparison, plot_inertia_map, plot_inertia_overview, save_figure

    payload = payload_of_mass(args, mass)
    configs = parse_config_list(args.config)
    maps = {}
    with executor.session() as session:  # one pool / cluster for every configuration, started first
        for config in configs:
            robot = load(config, payload=payload, allow_overload=bool(args.allow_overload), **model_overrides(args))
            maps[config] = inertia_map(robot, args.grid, kind=args.kind, theta1_rad=np.radians(args.theta1),
                                       theta4_rad=np.radians(args.theta4), about_point_m=point,
                                       include_fixed=not args.exclude_fixed, progress=False if args.quiet else None,
                                       executor=session)
    stats = {}
    for config, imap in maps.items():
        write_map_csv(out / f"inertia_{config}.csv", imap)
        fig = plot_inertia_map(imap)
        save_figure(fig, out / f"inertia_{config}.png")
        plt.close(fig)
        jx, jz = imap.stats("Jx"), imap.stats("Jz")
        stats[config] = {"Jx": {"mean": jx.mean, "min": jx.min, "max": jx.max}, "Jz": {"mean": jz.mean, "min": jz.min, "max": jz.max}}
        print(f"configuration {config}{f', payload {mass:g} kg' if mass else ''}: Jx in [{jx.min:.2f}, {jx.max:.2f}], "
              f"Jz in [{jz.min:.2f}, {jz.max:.2f}] kg m^2, max closure gap {imap.max_residual_m:.1e} m", file=sys.stderr)
    baseline = "A" if "A" in maps else next(iter(maps))
    comparison = compare_maps(maps, baseline=baseline)
    summary = {
        "grid": {"kind": args.kind, "points_per_axis": args.grid, "theta1_deg": args.theta1, "theta4_deg": args.theta4,
                 "note": "host grid: the same end-effector poses in every configuration" if args.kind == "host"
                 else "motor grid: each configuration's motor-angle box, nodes outside A's workspace excluded"},
        "about_point_m": point.tolist(),
        "include_fixed": not args.exclude_fixed,
        "payload": None if payload is None else payload.to_dict(next(iter(maps.values())).params),
        "units": {"J": "kg m^2", "angles": "deg", "change_percent": "100 (value - baseline) / baseline"},
        **comparison.to_dict(),
    }
    write_json(out / "summary.json", summary)
    write_text(out / "comparison.md", comparison_markdown(comparison, grid_note=f", {args.grid} x {args.grid}"))
    if len(maps) > 1:
        fig = plot_inertia_overview(maps)
        save_figure(fig, out / "overview.png")
        plt.close(fig)
    fig = plot_comparison(comparison.to_dict())
    save_figure(fig, out / "comparison.png")
    plt.close(fig)
    print(comparison_markdown(comparison))
    return {"configs": stats}


def _cmd_fit_inertia(args) -> int:
    from cmrobot.inertia.fit import FitSettings, fit_inertia
    from cmrobot.rigid.params import format_params_yaml, resolve_params

    settings = FitSettings(grid=args.grid, report_grid=args.report_grid, sobol=args.sobol, starts=args.starts,
                           max_evaluations=args.max_evaluations, seed=args.seed)
    report_json = None
    if args.report:
        if Path(args.report).suffix.lower() == ".json":
            raise InputError(f"--report {str(args.report)!r}: name the Markdown report (e.g. fit.md); its JSON is written beside it")
        report_json = check_output_file(Path(args.report).with_suffix(".json"), what="--report (its .json)")
    executor = executor_from_args(args)
    report = fit_inertia(settings=settings, executor=executor, progress=False if args.quiet else None)
    fitted = resolve_params(report.params)
    for name in DERIVED_SIDES:
        fitted[name] = None
    header = (f"Fitted by `cmrobot fit-inertia --grid {settings.grid} --report-grid {settings.report_grid} --sobol {settings.sobol} "
              f"--starts {settings.starts} --max-evaluations {settings.max_evaluations} --seed {settings.seed}` "
              f"(cost {report.cost:.6g}, {report.evaluations} evaluations).\n"
              "Free parameters and bounds: cmrobot/inertia/fit.py FIT_BOUNDS; targets: cmrobot/paper/targets.yaml; "
              "report: docs/fit_inertia.md.")
    write_text(args.output, format_params_yaml(fitted, header))
    if args.report:
        write_text(args.report, report.markdown())
        write_json(report_json, report.to_dict())
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.markdown())
    print(f"wrote {args.output}" + (f", {args.report}, {report_json}" if args.report else "")
          + f" ({report.evaluations} model evaluations, {report.elapsed_s:.1f} s)", file=sys.stderr)
    if not report.converged:
        fitted_rows = [r for r in report.rows() if r["role"] == "fitted"]
        missed = [r["target"] for r in fitted_rows if abs(r["scaled_error"]) > STOP_AT]
        print(f"cmrobot fit-inertia: warning: the fit did not converge within its budget: {', '.join(missed)} "
              f"not within {STOP_AT:.0%} of their bands; raise --max-evaluations or --starts", file=sys.stderr)
        return 1
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register the inertia sub-commands."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("inertia", help="Jx, Jz, the inertia tensor, mass and centre of mass at a pose", epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--about-point", default="0,0,0", help="x,y,z [m] the axes pass through (paper eq. 5; default origin = eq. 6)")
    p.add_argument("--exclude-fixed", action="store_true", help="leave out the bodies fixed to the universe (pedestal, motor 1); the paper includes them")
    p.add_argument("--json", action="store_true", help="print JSON: Jx_kgm2, Jy_kgm2, Jz_kgm2, inertia_tensor_kgm2, mass_kg, com_m, ...")
    add_payload_arguments(p)
    p.set_defaults(handler=_cmd_inertia)

    p = sub.add_parser("inertia-map", help="maps of Jx and Jz over the workspace: CSVs, figures, summary.json, comparison.md",
                       epilog=conventions, formatter_class=fmt)
    p.add_argument("--config", default="all", help="'all' or a comma list of A, B, C, D (default all)")
    p.add_argument("--grid", type=integer_argument, default=101, help="points per axis (default 101)")
    p.add_argument("--kind", choices=("host", "motor"), default="host",
                   help="host: grid of host angles (the same poses in every configuration, default); motor: each configuration's motor box, outside masked")
    p.add_argument("--theta1", type=angle_argument(1), default=0.0, help="base yaw [deg] (default 0)")
    p.add_argument("--theta4", type=angle_argument(4), default=0.0, help="host gripper angle [deg] (default 0)")
    p.add_argument("--about-point", default="0,0,0", help="x,y,z [m] the axes pass through (default origin)")
    p.add_argument("--exclude-fixed", action="store_true", help="leave out the bodies fixed to the universe")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default ./results)")
    p.add_argument("--urdf", help="map any URDF robot instead (with --joints J2,J3; other joints at 0)")
    p.add_argument("--joints", help="the two joints of --urdf to sweep over their limits")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_model_arguments(p)
    add_payload_axis_arguments(p, layout="several: one set of maps per mass in folders payload_<M>kg/ and payload_summary.json")
    add_executor_arguments(p)
    p.set_defaults(handler=_cmd_inertia_map)

    p = sub.add_parser(
        "fit-inertia", help="fit motor masses, sections and lengths to the paper's inertia figures",
        description=FIT_DESCRIPTION, epilog=conventions, formatter_class=fmt)
    p.add_argument("-o", "--output", type=Path, default=Path("fitted_params.yaml"), help="fitted parameter file (YAML)")
    p.add_argument("--report", type=Path, help="write the target-vs-achieved report (Markdown, plus .json beside it)")
    p.add_argument("--grid", type=integer_argument, default=21, help="points per axis of the fit's host-angle grid, 3-61 (default 21)")
    p.add_argument("--report-grid", type=integer_argument, default=101, help="points per axis of the report's maps, 3-201 (default 101)")
    p.add_argument("--sobol", type=integer_argument, default=64, help="Sobol (quasi-Monte-Carlo) sample size, 2-4096 (default 64)")
    p.add_argument("--starts", type=integer_argument, default=4,
                   help="refinements from the best Sobol points, 1-16 (default 4; the fit ends at the first that converges)")
    p.add_argument("--max-evaluations", type=integer_argument, default=600,
                   help="model evaluations per refinement, free parameters + 1 to 20000 (default 600)")
    p.add_argument("--seed", type=integer_argument, default=2021, help="Sobol scrambling seed, 0 to 2^32 - 1 (default 2021)")
    p.add_argument("--json", action="store_true", help="print the JSON report instead of the Markdown table")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_executor_arguments(p)
    p.set_defaults(handler=_cmd_fit_inertia)
