"""Sub-commands of the rigid layer: urdf, pose, view, schematic, models."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cmrobot.cli.common import (
    add_model_arguments,
    add_pose_arguments,
    load_robot,
    model_overrides,
    parse_angles_deg,
    parse_config_list,
    pose_report,
    solve_pose,
)
from cmrobot.io import OutputDir, write_text
from cmrobot.rigid.build import compile_urdf

__all__ = ["add_commands"]


def _cmd_urdf(args) -> int:
    text = compile_urdf(args.config, model_overrides(args))
    if args.output:
        write_text(args.output, text)
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


def _cmd_pose(args) -> int:
    robot, pose = solve_pose(args)
    report = pose_report(robot, pose)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"configuration {report['config']}: theta = {np.round(report['theta_deg'], 4).tolist()} deg "
          f"(host {np.round(report['host_theta_deg'], 4).tolist()} deg), closure residual {pose.residual_m:.2e} m")
    print(f"{'point':>6} {'x [m]':>10} {'y [m]':>10} {'z [m]':>10}")
    for name, xyz in {**report["points"], **report["motors"]}.items():
        print(f"{name:>6} {xyz[0]:10.5f} {xyz[1]:10.5f} {xyz[2]:10.5f}")
    return 0


def _cmd_view(args) -> int:
    from cmrobot.viz import close_visualizer, export_static_html, show_pose

    robot, pose = solve_pose(args)
    if args.static:
        export_static_html(robot, pose, args.static)
        print(f"wrote {args.static}", file=sys.stderr)
        return 0
    vis = show_pose(robot, pose)
    print(f"Meshcat scene at {vis.url()} (127.0.0.1 only); press Enter (or Ctrl-C) to stop", file=sys.stderr)
    try:
        input()
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        close_visualizer(vis)
    return 0


def _cmd_schematic(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmrobot.viz import plot_schematic, save_figure

    robot, pose = solve_pose(args)
    fig, ax = plt.subplots(figsize=(7, 6))
    plot_schematic(robot, pose, ax=ax)
    save_figure(fig, args.output)
    plt.close(fig)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _cmd_models(args) -> int:
    """Compile every configuration and draw its schematic into one folder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmrobot.viz import plot_schematic, plot_schematics, save_figure

    with OutputDir(args.out, what="--out") as staging:
        out = staging.path
        pairs = []
        host = parse_angles_deg(args.host_theta, option="--host-theta")
        for config in parse_config_list(args.config):
            robot = load_robot(args, config)
            write_text(out / f"cm_robot_{config}.urdf", robot.urdf)
            pose = robot.solve(host, host=True)
            fig, ax = plt.subplots(figsize=(7, 6))
            plot_schematic(robot, pose, ax=ax)
            save_figure(fig, out / f"schematic_{config}.png")
            plt.close(fig)
            pairs.append((robot, pose))
        if len(pairs) > 1:
            fig = plot_schematics(pairs)
            save_figure(fig, out / "schematics.png")
            plt.close(fig)
    print(staging.summary(), file=sys.stderr)
    return 0


def _cmd_params(args) -> int:
    """Every model parameter: value (after --params/--set), unit, allowed range, meaning."""
    from cmrobot.rigid.params import PARAMETERS, resolve_params

    values = resolve_params(model_overrides(args))
    rows = [spec.to_dict(values[name]) for name, spec in PARAMETERS.items()]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    print(f"{'parameter':<{width}}  {'value':>14}  {'unit':<8} {'allowed':<22} description")
    for r in rows:
        low = "> 0" if r["kind"] == "positive" else f"{r['lower']:g}"
        allowed = f"{low} .. {r['upper']:g}" if r["kind"] != "positive" else f"(0, {r['upper']:g}]"
        print(f"{r['name']:<{width}}  {r['value']:>14.6g}  {r['unit']:<8} {allowed:<22} {r['description']}")
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register the rigid-layer sub-commands."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("urdf", help="write the compiled URDF of a configuration", epilog=conventions, formatter_class=fmt)
    p.add_argument("--config", default="D", help="configuration A, B, C or D (default D)")
    p.add_argument("-o", "--output", type=Path, help="output file (default: standard output); written atomically")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_urdf)

    p = sub.add_parser("params", help="list every model parameter with its value, unit, allowed range and meaning",
                       epilog=conventions, formatter_class=fmt)
    p.add_argument("--json", action="store_true", help="print JSON: a list of {name, value, unit, lower, upper, kind, description}")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_params)

    p = sub.add_parser("pose", help="close the loops at a pose; print named points and motors", epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--json", action="store_true", help="print JSON: config, theta_deg, host_theta_deg, q [rad], points [m], motors [m], closure_residual_m")
    p.set_defaults(handler=_cmd_pose)

    p = sub.add_parser("view", help="show a pose in Meshcat (127.0.0.1) or export a static HTML page", epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--static", type=Path, help="write a self-contained HTML page instead of serving")
    p.set_defaults(handler=_cmd_view)

    p = sub.add_parser("schematic", help="draw the 2-D schematic of a configuration at a pose", epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("-o", "--output", type=Path, required=True, help="figure file (.png, .pdf, .svg)")
    p.set_defaults(handler=_cmd_schematic)

    p = sub.add_parser("models", help="compile configurations and write their URDFs and schematics to a folder", epilog=conventions, formatter_class=fmt)
    p.add_argument("--config", default="all", help="'all' or a comma list of A, B, C, D")
    p.add_argument("--host-theta", default="0,15,40,0",
                   help="host (configuration A) angles theta1..theta4 [deg] of the schematics, the same pose in every "
                        "configuration (default 0,15,40,0)")
    p.add_argument("--out", type=Path, default=Path("models"), help="output folder (default ./models)")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_models)
