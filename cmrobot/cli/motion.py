"""Sub-commands of the motion layer: move (a rest-to-rest move, its motor torques and A13's
flexible response) and cycle (a pallet pattern's whole cycle, as a report folder)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cmrobot import documents
from cmrobot.cli.common import (
    add_damping_arguments,
    add_executor_arguments,
    add_model_arguments,
    add_payload_arguments,
    executor_from_args,
    load_robot,
    model_overrides,
    parse_angles_deg,
    parse_config_list,
)

__all__ = ["add_commands"]


def _move_end(robot, option: str, text: str, *, host: bool) -> np.ndarray:
    """One end of ``cmrobot move``: the angles of ``option`` [rad], checked against the workspace
    so that an error names the option it came from."""
    from cmrobot.errors import WorkspaceError

    theta = parse_angles_deg(text, option=option)
    try:
        robot.solve(theta, host=host)
    except WorkspaceError as exc:
        raise WorkspaceError(f"{option} {text!r}: {exc}") from exc
    return theta


def _cmd_move(args) -> int:
    from cmrobot.motion import closed_loop_torques, drive_limits, point_to_point

    robot = load_robot(args)
    limits = drive_limits(robot.params)
    ends = [_move_end(robot, option, text, host=args.host) for option, text in (("--from-theta", args.from_theta),
                                                                                 ("--to-theta", args.to_theta))]
    trajectory = point_to_point(robot, ends[0], ends[1], host=args.host,
                                rate_hz=args.rate_hz, limits=limits, synchronization=args.synchronization)
    torques = closed_loop_torques(robot, trajectory)
    flexible = None
    if not args.rigid_only and trajectory.n_samples >= 3:  # a move of (almost) no length has no response
        from cmrobot.cli.common import damping_from_args
        from cmrobot.motion.flexible import flexible_response

        flexible = flexible_response(robot, trajectory, n_modes=args.modes, damping=damping_from_args(args),
                                     tolerance_m=args.tolerance_m, locked=args.locked)
    doc = documents.move_document(robot, trajectory, torques, limits, flexible)
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"configuration {robot.config}: move {np.round(doc['from_theta_deg'], 4).tolist()} -> "
          f"{np.round(doc['to_theta_deg'], 4).tolist()} deg (motor angles) in {doc['duration_s']:.4f} s, "
          f"{trajectory.n_samples} samples at {args.rate_hz:g} Hz, payload {doc['payload_kg']:g} kg")
    print(f"{'motor':>5} {'joint peak':>11} {'joint RMS':>10} {'shaft peak':>11} {'rating':>8} {'shaft RMS':>10} {'rated':>7} "
          f"{'peak power':>11}  ok")
    print(f"{'':>5} {'[N m]':>11} {'[N m]':>10} {'[N m]':>11} {'[N m]':>8} {'[N m]':>10} {'[N m]':>7} {'[W]':>11}")
    for name, m in doc["motors"].items():
        print(f"{name:>5} {m['joint_peak_torque_nm']:11.2f} {m['joint_rms_torque_nm']:10.2f} {m['shaft_peak_torque_nm']:11.3f} "
              f"{m['peak_torque_nm']:8.2f} {m['shaft_rms_torque_nm']:10.3f} {m['rated_torque_nm']:7.2f} {m['peak_power_w']:11.1f}  "
              f"{'yes' if m['within_ratings'] else 'NO'}")
    if flexible is not None:
        r = doc["residual"]
        band = f"+-{1e3 * r['tolerance_m']:g} mm"
        settles = (f"settles to {band} {r['settle_s']:.3f} s after the move" if r["settle_s"] is not None else
                   f"does NOT settle to {band} in the {flexible.t_s[-1] - flexible.move_end_s:.3g} s the record runs after "
                   "the move (raise --tolerance-m or the damping)")
        print(f"A13: peak deflection {1e3 * r['peak_during_move_m']:.3f} mm during the move, peak residual {1e3 * r['peak_m']:.3f} mm, "
              f"{settles} ({r['modes']} modes, first {r['first_frequency_hz']:.2f} Hz)")
    return 0


CYCLE_DESCRIPTION = """\
The whole cycle of a pallet pattern (YAML: pick point, pallet origin, box size and mass,
rows x columns x layers, approach height, grip and release dwell, yaw per box; see
the shipped pallet_4x3x4) for each configuration: per box, grip dwell, lift
(straight line, toppra), travel (Ruckig), lower (straight line), settle wait (until A13 is
within --tolerance-m) and release dwell, retreat, return, approach. Every box is checked
against the workspace before any work. Writes DIR/report.md, DIR/report.html
(self-contained), DIR/report.json, DIR/moves.csv and DIR/figures/*.png, all at once.
"""


def _cmd_cycle(args) -> int:
    from cmrobot.io import OutputDir, write_bytes, write_csv, write_text
    from cmrobot.motion.cycle import pallet_cycles
    from cmrobot.motion.pattern import load_pattern
    from cmrobot.report.cycle import MOVES_CSV_HEADER, cycle_figures_png, cycle_html, cycle_json, cycle_markdown, moves_csv_rows

    pattern = load_pattern(args.pattern)
    configs = parse_config_list(args.config)
    overrides = model_overrides(args)
    executor = executor_from_args(args) if (args.executor or args.scheduler) else None
    cycles = pallet_cycles(configs, pattern, executor=executor, params=overrides, payload_kg=args.payload_kg,
                           allow_overload=args.allow_overload, tolerance_m=args.tolerance_m, rate_hz=args.rate_hz,
                           n_modes=args.modes, residual_legs=args.residual_legs, progress=False if args.quiet else None)
    figures = cycle_figures_png(cycles)
    with OutputDir(args.out) as staging:
        (staging.path / "figures").mkdir()
        for name, data in figures.items():
            write_bytes(staging.path / "figures" / name, data)
        write_text(staging.path / "report.md", cycle_markdown(cycles))
        write_text(staging.path / "report.html", cycle_html(cycles, figures))
        write_text(staging.path / "report.json", cycle_json(cycles))
        write_csv(staging.path / "moves.csv", MOVES_CSV_HEADER, moves_csv_rows(cycles))
    rates = "; ".join(f"{c} {r.cycles_per_hour:.0f}/h ({r.cycles_per_hour_without_waits:.0f}/h without waits)"
                      + ("" if r.within_ratings else ", OVER A MOTOR RATING") for c, r in cycles.items())
    print(f"wrote {args.out}/report.md, report.html, report.json, moves.csv, figures/ ({len(figures)} PNG): "
          f"{pattern.n_boxes} boxes of {next(iter(cycles.values())).payload_kg:g} kg: {rates}", file=sys.stderr)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register the motion sub-commands."""
    p = sub.add_parser("move", help="a time-optimal jerk-limited rest-to-rest move (Ruckig), its closed-loop motor torques "
                                    "and A13's residual vibration",
                       epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="D", help="configuration A, B, C or D (default D)")
    p.add_argument("--from-theta", required=True, help="start pose theta1..theta4 [deg] (motor angles, or host angles with --host)")
    p.add_argument("--to-theta", required=True, help="end pose theta1..theta4 [deg] (motor angles, or host angles with --host)")
    p.add_argument("--host", action="store_true", help="the poses are host (configuration A) angles")
    p.add_argument("--rate-hz", type=float, default=1000.0, help="sampling rate [Hz] (default 1000)")
    p.add_argument("--synchronization", choices=("phase", "time"), default="phase",
                   help="phase: a straight line in motor angles (default); time: all motors finish together")
    p.add_argument("--json", action="store_true",
                   help="print one JSON document: t_s, theta_rad, theta_dot_rad_s, theta_ddot_rad_s2, torque_nm (n x 4), "
                        "payload_kg, motors (peak/RMS vs ratings), residual (peak_m, settle_s, tolerance_m), ...")
    p.add_argument("--tolerance-m", type=float, default=1e-4, help="settling tolerance of A13 [m] (default 1e-4 = 0.1 mm)")
    p.add_argument("--modes", type=int, default=16, help="modes of the flexible response (default 16)")
    p.add_argument("--locked", action="store_true", help="actuated joints rigid in the beam model (default: reducer stiffness)")
    p.add_argument("--rigid-only", action="store_true", help="skip the flexible response (no residual block)")
    add_damping_arguments(p)
    add_model_arguments(p)
    add_payload_arguments(p)
    p.set_defaults(handler=_cmd_move)

    p = sub.add_parser("cycle", help="a pallet pattern's whole cycle for A-D: cycles per hour, settle waits, motor loads (a report folder)",
                       description=CYCLE_DESCRIPTION, epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="all", help="configurations: all (default) or a list such as A,D")
    p.add_argument("--pattern", required=True, help="pallet pattern YAML file, or the name of a shipped one (pallet_4x3x4: 48 boxes every configuration reaches; its file: cmrobot/motion/patterns/)")
    p.add_argument("--out", type=Path, default=Path("cycle"), help="output folder (default ./cycle)")
    p.add_argument("--payload-kg", type=float, help="box mass [kg] overriding the pattern's box_mass_kg "
                                                    "(at most rated_payload_kg unless --allow-overload)")
    p.add_argument("--allow-overload", action="store_true", help="accept a box above rated_payload_kg")
    p.add_argument("--tolerance-m", type=float, default=1e-4, help="A13 must be within this before the release [m] (default 1e-4)")
    p.add_argument("--rate-hz", type=float, default=500.0, help="sampling rate of the legs [Hz] (default 500)")
    p.add_argument("--modes", type=int, default=20, help="modes of the flexible responses (default 20)")
    p.add_argument("--residual-legs", choices=("all", "lower"), default="all",
                   help="'all' (default): flexible responses of every leg, chained through the dwells and from box to box "
                        "(the approach's ringing carried into the next lift); 'lower': of the loaded legs only (lift from rest, "
                        "travel, lower, chained; about half the work, the approach's ringing dropped)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_model_arguments(p)
    add_executor_arguments(p, default="auto")
    p.set_defaults(handler=_cmd_cycle)
