"""Sub-commands of the flexible layer: modes, vibration, frame."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cmrobot.cli.common import (
    add_damping_arguments,
    add_excitation_arguments,
    add_model_arguments,
    add_payload_arguments,
    add_pose_arguments,
    add_settling_arguments,
    damping_from_args,
    excitation_from_args,
    load_robot,
    parse_angles_deg,
    parse_config_list,
    settling_from_args,
    solve_pose,
)
from cmrobot.documents import frame_document, modes_document
from cmrobot.dynamics.vibration import (
    beam_model_at,
    natural_frequencies,
    simulate_vibration,
)
from cmrobot.errors import InputError
from cmrobot.io import OutputDir, write_csv, write_json, write_text

__all__ = ["add_commands"]


def _cmd_modes(args) -> int:
    robot, pose = solve_pose(args)
    modes = natural_frequencies(robot, pose, n_modes=args.n, locked=args.locked)
    doc = modes_document(robot, pose, modes, locked=args.locked, angles="deg")
    doc["payload"] = None if robot.payload is None else robot.payload.to_dict(robot.params)
    if args.static:
        from cmrobot.viz import export_beam_mode_html

        if not 1 <= args.mode <= len(modes.frequencies_hz):
            raise InputError(f"--mode {args.mode} must be in 1..{len(modes.frequencies_hz)}")
        export_beam_mode_html(modes, args.static, mode_index=args.mode - 1, robot=robot)
        print(f"wrote {args.static}: animation of mode {args.mode} ({modes.frequencies_hz[args.mode - 1]:.3f} Hz)", file=sys.stderr)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"configuration {robot.config}, host {np.round(doc['host_theta_deg'], 4).tolist()} deg, {modes.n_elements} elements, {doc['joints']}")
    for k, (f, kind, d) in enumerate(zip(modes.frequencies_hz, doc["mode_kinds"], modes.end_direction)):
        print(f"  mode {k + 1:2d}: {f:10.4f} Hz  {kind:<8s}  A13 moves along {np.round(d, 3).tolist()}")
    return 0


def _write_response_csv(path, result) -> None:
    """t_s, x_m, y_m, z_m: the displacement of A13 along the world axes (17 digits)."""
    columns = (result.t_s, result.x_m, result.y_m, result.z_m)
    write_csv(path, ("t_s", "x_m", "y_m", "z_m"), zip(*(map(float, c) for c in columns)))


#: A direction is drawn when its response reaches this share of the largest one.
_DRAWN_SHARE = 1e-6


def _drawn_directions(results) -> tuple[str, ...]:
    """The world axes whose response is not negligible (Y and Z always)."""
    peak = {a: max(float(np.abs(getattr(r, f"{a}_m")).max()) for r in results) for a in "xyz"}
    largest = max(peak.values())
    return tuple(a for a in "xyz" if a != "x" or (largest > 0 and peak["x"] >= _DRAWN_SHARE * largest))


def _settling_text(metric) -> str:
    """The settling words of a metric: "settled 3.712 s after the load" or "not settled within the record (residual 0.12 mm)"."""
    if metric.settled:
        return f"settled {metric.attenuation_time_s:.3f} s after the load"
    return f"not settled within the record (residual {metric.residual_amplitude_m * 1e3:.3g} mm)"


def _period_text(metric) -> str:
    """A metric's dominant period in words: "0.0578 s", or "n/a (no motion)" for an axis that does not move."""
    period = metric.dominant_period_s
    return f"{period:.4f} s" if np.isfinite(period) else "n/a (no motion)"


def _cmd_vibration(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from cmrobot.viz import metrics_table_markdown, plot_responses, save_figure

    with OutputDir(args.out, what="--out") as staging:
        out = staging.path
        excitation, damping = excitation_from_args(args), damping_from_args(args)
        settling = settling_from_args(args)
        angles = parse_angles_deg(args.theta)
        configs = parse_config_list(args.config)
        if len(configs) > 1 and not args.host:
            raise InputError(f"--config {args.config} compares {len(configs)} configurations at the same end-effector pose: "
                             "give that pose in host (configuration A) angles and add --host (--theta alone is each "
                             "configuration's own motor angles)")
        as_host = args.host
        results = []
        for config in configs:
            robot = load_robot(args, config)
            pose = robot.solve(angles, host=as_host)
            result = simulate_vibration(robot, pose, excitation=excitation, damping=damping, dt_s=args.dt_s, t_end_s=args.t_end_s,
                                        locked=args.locked, method=args.method, **settling)
            _write_response_csv(out / f"response_{config}.csv", result)
            results.append(result)
            m = result.metrics
            print(f"configuration {config}: max |X| {m['x'].max_amplitude_m * 1e3:.4f} mm, max |Y| {m['y'].max_amplitude_m * 1e3:.4f} mm, "
                  f"max |Z| {m['z'].max_amplitude_m * 1e3:.4f} mm, Z period {_period_text(m['z'])}, "
                  f"Z {_settling_text(m['z'])} ({result.t_end_s:.2f} s record)", file=sys.stderr)
        doc = {
            "pose": {"theta_deg": np.degrees(angles).tolist(), "angles_are": "host" if as_host else "motor"},
            "excitation": excitation.to_dict(),
            "damping": {"alpha_per_s": damping.alpha_per_s, "beta_s": damping.beta_s},
            "dt_s": args.dt_s, "t_end_s": args.t_end_s, "method": args.method,
            "settling": results[0].settling_dict(),
            "joints": "locked" if args.locked else "motor + reducer torsional stiffness (reducer_stiffness_nm_per_rad)",
            "payload": None if robot.payload is None else robot.payload.to_dict(robot.params),
            "configs": {r.config: {"host_theta_deg": r.host_theta_deg, "record_s": r.t_end_s, "settled": r.settled,
                                   "metrics": r.metrics_dict(),
                                   "frequencies_hz": r.frequencies_hz.tolist(), "n_elements": r.n_elements}
                        for r in results},
        }
        write_json(out / "metrics.json", doc)
        table = metrics_table_markdown(results)
        write_text(out / "metrics.md", table)
        fig = plot_responses(results, directions=_drawn_directions(results))
        save_figure(fig, out / "response.png")
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(table)
    print(staging.summary(), file=sys.stderr)
    return 0


def _cmd_frame(args) -> int:
    robot, pose = solve_pose(args)
    beam = beam_model_at(robot, pose, locked=args.locked)
    doc = frame_document(robot, pose, beam, angles="deg")
    write_json(args.output, doc)
    print(f"wrote {args.output}: {len(beam.frame.nodes)} nodes, {beam.n_elements} elements, {len(beam.frame.hinges)} hinges", file=sys.stderr)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register the FEM sub-commands."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("modes", help="natural frequencies of the Timoshenko beam model at a pose", epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--n", type=int, default=10, help="number of modes (default 10)")
    p.add_argument("--locked", action="store_true", help="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")
    p.add_argument("--json", action="store_true", help="print JSON: frequencies_hz, end_direction, mode_kinds (lateral, in-plane or local), "
                                                         "first_in_plane_hz, first_lateral_hz (null: none among the --n modes), n_elements")
    p.add_argument("--static", type=Path, help="write a self-contained HTML page animating a mode shape (Meshcat)")
    p.add_argument("--mode", type=int, default=1, help="mode number to animate with --static (1 = lowest)")
    add_payload_arguments(p)
    p.set_defaults(handler=_cmd_modes)

    p = sub.add_parser("vibration", help="residual vibration of A13 after the impulse: CSVs, plot, metrics.json, metrics.md",
                       epilog=conventions, formatter_class=fmt)
    p.add_argument("--config", default="D", help="'all' or a comma list of A, B, C, D (default D; several need --host)")
    p.add_argument("--theta", default="0,10,40,0", help="theta1..theta4 [deg]: the configuration's motor angles, "
                                                         "or host angles with --host (default 0,10,40,0)")
    p.add_argument("--host", action="store_true", help="the angles are host (configuration A) angles: the same pose in "
                                                       "every configuration (required with several configurations)")
    add_excitation_arguments(p)
    p.add_argument("--dt-s", type=float, default=1e-4, help="time step [s] (default 1e-4)")
    p.add_argument("--t-end-s", type=float, default=2.0,
                   help="simulated time [s] (default 2), extended until the response settles (see --max-record-s)")
    add_settling_arguments(p, record=True)
    add_damping_arguments(p)
    p.add_argument("--method", choices=("modal-exact", "modal-newmark", "newmark"), default="modal-exact", help="time integration (default modal-exact)")
    p.add_argument("--out", type=Path, default=Path("vibration"), help="output folder (default ./vibration)")
    p.add_argument("--json", action="store_true", help="print metrics.json")
    add_model_arguments(p)
    add_payload_arguments(p)
    p.set_defaults(handler=_cmd_vibration)

    p = sub.add_parser("frame", help="export the beam model (fem-frame/2 JSON) so another FE code can rebuild it",
                       epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--locked", action="store_true", help="actuated joints rigid")
    add_payload_arguments(p)
    p.add_argument("-o", "--output", type=Path, required=True, help="JSON file")
    p.set_defaults(handler=_cmd_frame)
