"""Sub-commands of the rigid layer: urdf, pose, view, schematic, models."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .build import CONFIGURATIONS, check_config, compile_urdf
from .errors import InputError
from .io import ensure_directory, write_text
from .loader import load
from .params import load_params_file

__all__ = ["add_commands", "add_model_arguments", "load_robot", "model_overrides", "parse_angles_deg", "parse_config_list", "pose_report"]


def parse_angles_deg(text: str, count: int = 4) -> np.ndarray:
    """``"0,10,40,0"`` -> angles [rad]; InputError names the bad text."""
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError as exc:
        raise InputError(f"--theta {text!r} must be {count} comma-separated numbers in degrees, e.g. 0,10,40,0") from exc
    if len(values) != count:
        raise InputError(f"--theta {text!r} has {len(values)} values; give {count} (theta1..theta{count}) in degrees")
    return np.radians(values)


def parse_config_list(text: str) -> list[str]:
    """``"all"`` or ``"A,C"`` -> list of configuration names."""
    if str(text).strip().lower() == "all":
        return list(CONFIGURATIONS)
    return [check_config(c) for c in str(text).split(",")]


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """--params FILE and --set NAME=VALUE (the model parameters, SI units, angles in deg)."""
    parser.add_argument("--params", type=Path, help="YAML parameter file (e.g. the output of fit-inertia); default: the shipped set")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override one parameter, e.g. --set big_arm_length_m=0.5 (repeatable; names: cmrobot.params.PARAMETERS)")


def model_overrides(args) -> dict:
    """Parameter overrides from ``--params`` and ``--set`` (InputError on a malformed --set)."""
    overrides = dict(load_params_file(args.params)) if getattr(args, "params", None) else {}
    for item in getattr(args, "set", []) or []:
        name, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"--set {item!r} must be NAME=VALUE, e.g. --set motor4_mass_kg=3.5")
        try:
            overrides[name.strip()] = float(value)
        except ValueError as exc:
            raise InputError(f"--set {item!r}: the value {value!r} is not a number") from exc
    return overrides


def load_robot(args, config: str | None = None):
    """The robot of ``config`` (default ``args.config``) with the command's parameters."""
    return load(config or args.config, **model_overrides(args))


def add_pose_arguments(parser: argparse.ArgumentParser, default_theta: str = "0,10,40,0") -> None:
    """--config, --theta, --host and the model parameters (shared by the pose-based commands)."""
    parser.add_argument("--config", default="D", help="configuration A, B, C or D (default D)")
    parser.add_argument("--theta", default=default_theta, help=f"theta1..theta4 in degrees (default {default_theta})")
    parser.add_argument("--host", action="store_true", help="the angles given are host (configuration A) angles")
    add_model_arguments(parser)


def solve_pose(args):
    """Load the robot named by ``args`` and close the loops at ``args.theta``."""
    robot = load_robot(args)
    return robot, robot.solve(parse_angles_deg(args.theta), host=args.host)


def pose_report(robot, pose) -> dict:
    """The JSON document of ``cmrobot pose``."""
    return {
        "config": robot.config,
        "theta_deg": np.degrees(pose.theta_rad).tolist(),
        "host_theta_deg": np.degrees(pose.host_theta_rad).tolist(),
        "q": robot.joint_values(pose),
        "points": {k: v.tolist() for k, v in robot.frame_positions(pose).items()},
        "motors": {k: v.tolist() for k, v in robot.motor_positions(pose).items()},
        "closure_residual_m": pose.residual_m,
    }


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
    from viz import close_visualizer, export_static_html, show_pose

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

    from viz import plot_schematic, save_figure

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

    from viz import plot_schematic, plot_schematics, save_figure

    out = ensure_directory(args.out)
    pairs = []
    host = parse_angles_deg(args.theta)
    for config in parse_config_list(args.config):
        robot = load_robot(args, config)
        write_text(out / f"cm_robot_{config}.urdf", robot.urdf)
        pose = robot.solve(host, host=True)
        fig, ax = plt.subplots(figsize=(7, 6))
        plot_schematic(robot, pose, ax=ax)
        save_figure(fig, out / f"schematic_{config}.png")
        plt.close(fig)
        pairs.append((robot, pose))
        print(f"configuration {config}: wrote cm_robot_{config}.urdf, schematic_{config}.png", file=sys.stderr)
    if len(pairs) > 1:
        fig = plot_schematics(pairs)
        save_figure(fig, out / "schematics.png")
        plt.close(fig)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register the rigid-layer sub-commands."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("urdf", help="write the compiled URDF of a configuration", epilog=conventions, formatter_class=fmt)
    p.add_argument("--config", default="D", help="configuration A, B, C or D (default D)")
    p.add_argument("-o", "--output", type=Path, help="output file (default: standard output); written atomically")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_urdf)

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
    p.add_argument("--theta", default="0,15,40,0", help="host angles theta1..theta4 [deg] of the schematics (default 0,15,40,0)")
    p.add_argument("--out", type=Path, default=Path("models"), help="output folder (default ./models)")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_models)
