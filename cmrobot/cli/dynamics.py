"""Sub-commands of the flexible layer: modes, vibration, fit, frame."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from cmrobot import fem
from cmrobot.cli.common import (
    add_model_arguments,
    add_pose_arguments,
    load_robot,
    parse_angles_deg,
    parse_config_list,
    solve_pose,
)
from cmrobot.dynamics.vibration import (
    DEFAULT_DAMPING,
    Excitation,
    beam_model_at,
    natural_frequencies,
    simulate_vibration,
)
from cmrobot.errors import InputError, translate_fem_errors
from cmrobot.io import OutputDir, write_csv, write_json, write_text

__all__ = ["add_commands"]


def _excitation(args) -> Excitation:
    if args.series:
        try:
            with open(args.series, newline="", encoding="utf-8") as handle:
                rows = list(csv.DictReader(handle))
        except OSError as exc:
            raise InputError(f"--series {args.series!r}: cannot read it ({exc.strerror})") from exc
        if not rows or "t_s" not in rows[0] or "f_n" not in rows[0]:
            raise InputError(f"--series {args.series!r} needs columns t_s,f_n")
        try:
            t = tuple(float(r["t_s"]) for r in rows)
            f = tuple(float(r["f_n"]) for r in rows)
        except ValueError as exc:
            raise InputError(f"--series {args.series!r} holds a value that is not a number") from exc
        return Excitation("series", direction=args.direction, series_t_s=t, series_f_n=f)
    return Excitation(args.shape, args.impulse_n, args.pulse_s, args.direction)


def _damping(args) -> fem.RayleighDamping:
    if args.alpha is None and args.beta is None:
        return DEFAULT_DAMPING
    return translate_fem_errors(fem.RayleighDamping)(args.alpha or 0.0, args.beta or 0.0)


def _cmd_modes(args) -> int:
    robot, pose = solve_pose(args)
    modes = natural_frequencies(robot, pose, args.n, locked=args.locked)
    doc = {**modes.to_dict(), "theta_deg": np.degrees(pose.theta_rad).tolist(), "host_theta_deg": np.degrees(pose.host_theta_rad).tolist(),
           "joints": "locked" if args.locked else f"reducer stiffness {robot.params['reducer_stiffness_nm_per_rad']:g} N m/rad"}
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
    for k, (f, d) in enumerate(zip(modes.frequencies_hz, modes.end_direction)):
        print(f"  mode {k + 1:2d}: {f:10.4f} Hz   A13 moves along {np.round(d, 3).tolist()}")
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


def _cmd_vibration(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from cmrobot.viz import metrics_table_markdown, plot_responses, save_figure

    with OutputDir(args.out) as staging:
        out = staging.path
        excitation, damping = _excitation(args), _damping(args)
        angles = parse_angles_deg(args.theta)
        configs = parse_config_list(args.config)
        as_host = args.host or len(configs) > 1  # several configurations: the same poses (host angles)
        results = []
        for config in configs:
            robot = load_robot(args, config)
            pose = robot.solve(angles, host=as_host)
            result = simulate_vibration(robot, pose, excitation, damping, dt_s=args.dt_s, t_end_s=args.t_end_s, locked=args.locked, method=args.method)
            _write_response_csv(out / f"response_{config}.csv", result)
            results.append(result)
            m = result.metrics
            print(f"configuration {config}: max |X| {m['x'].max_amplitude_m * 1e3:.4f} mm, max |Y| {m['y'].max_amplitude_m * 1e3:.4f} mm, "
                  f"max |Z| {m['z'].max_amplitude_m * 1e3:.4f} mm, Z period {m['z'].dominant_period_s:.4f} s", file=sys.stderr)
        doc = {
            "pose": {"theta_deg": np.degrees(angles).tolist(), "angles_are": "host" if as_host else "motor"},
            "excitation": excitation.to_dict(),
            "damping": {"alpha_per_s": damping.alpha_per_s, "beta_s": damping.beta_s},
            "dt_s": args.dt_s, "t_end_s": args.t_end_s, "method": args.method,
            "joints": "locked" if args.locked else "motor + reducer torsional stiffness (reducer_stiffness_nm_per_rad)",
            "configs": {r.config: {"host_theta_deg": r.host_theta_deg, "metrics": r.metrics_dict(),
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
        return 0


def _cmd_fit(args) -> int:
    from cmrobot.dynamics.fit import (
        FIT_VIBRATION_BOUNDS,
        fit_vibration,
        load_reference_csv,
        lowpass,
    )

    robot, pose = solve_pose(args)
    reference = load_reference_csv(args.reference)
    if args.lowpass_hz:
        reference = lowpass(reference, args.lowpass_hz)
    free = [name.strip() for name in args.free.split(",") if name.strip()]
    unknown = sorted(set(free) - set(FIT_VIBRATION_BOUNDS))
    if unknown or not free:
        raise InputError(f"--free {args.free!r}: choose among {', '.join(FIT_VIBRATION_BOUNDS)}")
    fit = fit_vibration(robot, pose, reference, _excitation(args), bounds={n: FIT_VIBRATION_BOUNDS[n] for n in free},
                        sobol_points=args.sobol, max_evaluations=args.max_evaluations, seed=args.seed, locked=args.locked)
    doc = {"config": robot.config, "reference": str(args.reference), "lowpass_hz": args.lowpass_hz, **fit.to_dict()}
    if args.output:
        write_json(args.output, doc)
        import matplotlib

        matplotlib.use("Agg")
        from cmrobot.viz import plot_reference_fit, save_figure

        fig = plot_reference_fit(reference.t_s, reference.y_m, reference.z_m, fit.fitted_y_m, fit.fitted_z_m)
        save_figure(fig, Path(args.output).with_suffix(".png"))
    print(json.dumps(doc, indent=2))
    return 0


def _cmd_frame(args) -> int:
    robot, pose = solve_pose(args)
    beam = beam_model_at(robot, pose, locked=args.locked)
    doc = {
        "cmrobot": {
            "config": robot.config,
            "theta_deg": np.degrees(pose.theta_rad).tolist(),
            "host_theta_deg": np.degrees(pose.host_theta_rad).tolist(),
            "excitation": {"node": beam.end_node, "point": "A13", "dof": "uz", "force_n": -50.0},
            "point_nodes": beam.point_nodes,
            "member_elements": beam.member_elements,
            "note": "nodes in m (world frame); each element carries E, G, rho, A, Iy, Iz, J, Ip, k and its local axes "
                    "(ref_vector_z = section reference vector); hinges release the rotation about their axis",
        },
        **fem.frame_to_dict(beam.frame),
    }
    write_json(args.output, doc)
    print(f"wrote {args.output}: {len(beam.frame.nodes)} nodes, {beam.n_elements} elements, {len(beam.frame.hinges)} hinges", file=sys.stderr)
    return 0


def _excitation_arguments(p) -> None:
    p.add_argument("--impulse-n", type=float, default=-50.0, help="force at A13 [N] (default -50, the paper's)")
    p.add_argument("--pulse-s", type=float, default=0.01, help="pulse duration [s] (default 0.01)")
    p.add_argument("--shape", choices=("rectangular", "half-sine", "release"), default="rectangular",
                   help="rectangular or half-sine pulse, or release from the static deflection (default rectangular)")
    p.add_argument("--series", help="CSV t_s,f_n: an arbitrary force history at A13 instead")
    p.add_argument("--direction", choices=("x", "y", "z"), default="z", help="world axis of the force (default z)")
    p.add_argument("--locked", action="store_true", help="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")


def add_commands(sub, conventions: str) -> None:
    """Register the FEM sub-commands."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("modes", help="natural frequencies of the Timoshenko beam model at a pose", epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--n", type=int, default=10, help="number of modes (default 10)")
    p.add_argument("--locked", action="store_true", help="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")
    p.add_argument("--json", action="store_true", help="print JSON: frequencies_hz, end_direction, first_in_plane_hz, n_elements")
    p.add_argument("--static", type=Path, help="write a self-contained HTML page animating a mode shape (Meshcat)")
    p.add_argument("--mode", type=int, default=1, help="mode number to animate with --static (1 = lowest)")
    p.set_defaults(handler=_cmd_modes)

    p = sub.add_parser("vibration", help="residual vibration of A13 after the impulse: CSVs, plot, metrics.json, metrics.md",
                       epilog=conventions, formatter_class=fmt)
    p.add_argument("--config", default="all", help="'all' or a comma list of A, B, C, D (default all; several = host angles)")
    p.add_argument("--theta", default="0,10,40,0", help="angles [deg] (default 0,10,40,0)")
    p.add_argument("--host", action="store_true", help="the angles are host angles (implied for several configurations)")
    _excitation_arguments(p)
    p.add_argument("--dt-s", type=float, default=1e-4, help="time step [s] (default 1e-4)")
    p.add_argument("--t-end-s", type=float, default=2.0, help="simulated time [s] (default 2)")
    p.add_argument("--alpha", type=float, help="Rayleigh alpha [1/s] (default: 2 %% at 5 and 60 Hz)")
    p.add_argument("--beta", type=float, help="Rayleigh beta [s]")
    p.add_argument("--method", choices=("modal-exact", "modal-newmark", "newmark"), default="modal-exact", help="time integration (default modal-exact)")
    p.add_argument("--out", type=Path, default=Path("vibration"), help="output folder (default ./vibration)")
    p.add_argument("--json", action="store_true", help="print metrics.json")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_vibration)

    p = sub.add_parser("fit", help="fit section factors and Rayleigh damping to a reference response CSV (t_s,y_m,z_m)",
                       epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--reference", required=True, type=Path, help="CSV with columns t_s, y_m, z_m (uniform time)")
    p.add_argument("--lowpass-hz", type=float, help="zero-phase Butterworth low-pass of the reference first [Hz]")
    _excitation_arguments(p)
    p.add_argument("--free", default="fIy,fIz,fJ,fA,alpha,beta",
                   help="parameters to fit (default all: section factors fIy,fIz,fJ,fA and Rayleigh alpha [1/s], beta [s])")
    p.add_argument("--sobol", type=int, default=32, help="Sobol sample size (default 32)")
    p.add_argument("--max-evaluations", type=int, default=150, help="simulations per refinement (default 150)")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("-o", "--output", type=Path, help="write the fit report (JSON) and a plot of reference vs fit beside it (.png)")
    p.set_defaults(handler=_cmd_fit)

    p = sub.add_parser("frame", help="export the beam model (fem-frame/2 JSON) so another FE code can rebuild it",
                       epilog=conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--locked", action="store_true", help="actuated joints rigid")
    p.add_argument("-o", "--output", type=Path, required=True, help="JSON file")
    p.set_defaults(handler=_cmd_frame)
