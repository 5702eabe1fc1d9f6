"""Sub-commands for measured data: calibrate (the beam model to targets), measure (a
camera-tracked marker)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cmrobot.cli.common import (
    add_damping_arguments,
    add_excitation_arguments,
    add_pose_arguments,
    add_settling_arguments,
    damping_from_args,
    excitation_from_args,
    settling_from_args,
    solve_pose,
)
from cmrobot.errors import InputError
from cmrobot.io import OutputDir, write_csv, write_json

__all__ = ["EXIT_POOR", "EXIT_UNDETERMINED", "add_commands"]

#: Exit status of a calibration that did not converge or fits poorly.
EXIT_POOR = 3
#: Exit status of a converged, good fit some of whose parameters the targets cannot determine.
EXIT_UNDETERMINED = 4

CALIBRATE_EPILOG = """\
targets (--target, repeatable; at least one --target or --reference):
  NAME=VALUE UNIT [+- UNCERTAINTY (UNIT | %)], e.g. max_z=1.664mm+-3%  period_z=60ms+-1ms
  names: max_y, max_z [m, mm, um]: largest |Y|, |Z| of A13 after the load ends;
         period_y, period_z [s, ms]: dominant period (FFT peak);
         attenuation_y, attenuation_z [s, ms]: time from the end of the load until |x|
         stays within 5 % of its maximum for the rest of the window (which must run
         two dominant periods past it; else it counts as the whole window).
  A target without a unit is an error. The uncertainty is one standard deviation
  (default 2 % of the value); each target's miss counts in uncertainties.
  --reference CSV (t_s, y_m, z_m; uniform time): a time series matched sample by sample.
  --reference-clock load: its t = 0 is when the load starts (cmrobot vibration's CSVs);
  residual: t = 0 is the start of the residual vibration (cmrobot measure's reference.csv).

free parameters (--free, comma list; the others keep their defaults):
  fIy, fIz, fJ, fA     section factors (Iy, Iz, J, A and shear areas; the paper's)
  reducer_stiffness_nm_per_rad   motor + reducer torsional stiffness [N m/rad]
  alpha_per_s, beta_s  Rayleigh damping C = alpha M + beta K [1/s], [s]
  pulse_s              pulse duration [s]
  Searched in ln p within bounds (--bound NAME=LO,HI in the parameter's unit).

identifiability: the sensitivity matrix (residuals in uncertainties per relative change
  of each parameter) is analysed at the start and at the optimum: singular values,
  condition number, 1-sigma relative uncertainties, correlations. A parameter with no
  effect, or more parameters than target values, stops before fitting (exit 2, naming
  them); at the optimum, a relative uncertainty above --max-relative-std names the
  parameter as undetermined.

exit status: 0 good fit; 2 bad input (or undeterminable parameters at the start);
  3 not converged (budget spent, with the reason) or poor fit (a target missed by more
  than --max-miss uncertainties); 4 good fit but some parameters undetermined.
  The report is written in every case but 2.

outputs (--out DIR): calibration.json (everything), model_response.csv (t_s, y_m, z_m of
  the calibrated model), fit.png (reference vs model, or the calibrated response).
"""

MEASURE_EPILOG = """\
track CSV: a time column [s] (--time-column, default t_s) or a frame index (--frame-column,
  default frame) with --fps; the marker's pixel coordinates (--x-column x_px, --y-column
  y_px; image x to the right, y downwards). Scale: --mm-per-px, or --calibration
  X1,Y1,X2,Y2,DIST_MM (two image points [px] DIST_MM apart). --image-axes maps world y, z
  to image axes (default y=x,z=-y: the camera looks at the arm plane YOZ).

processing: displacement about the rest position (mean of the first --rest-s seconds,
  which must be before the excitation); detrend (auto: linear between the first and last
  --rest-s seconds when the record ends at rest, else offset only); zero-phase Butterworth
  low-pass (order 4) at --lowpass-hz (auto: 5 x the dominant frequency; none: off); the
  residual vibration starts at the first major extremum of the dominant axis (a local
  peak reaching half its max |x| in height and prominence), or at --start-s; metrics as
  the model's (max |x|, dominant period, attenuation to 5 %, damping ratio).

outputs (--out DIR): metrics.json (measured and model metrics, settings),
  displacement.csv (t_s, y_m, z_m: the whole filtered record), reference.csv (t_s, y_m,
  z_m from the start: cmrobot calibrate --reference reference.csv --reference-clock
  residual), measured.png (measured vs the model, aligned at the start; --no-model: alone).
"""


def _parse_free(text: str) -> tuple:
    from cmrobot.dynamics.calibration_model import PARAMETERS

    names = tuple(name.strip() for name in str(text).split(",") if name.strip())
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown or not names:
        raise InputError(f"--free {text!r}: unknown {unknown or 'empty'}; choose among {', '.join(PARAMETERS)}")
    return names


def _parse_bounds(items) -> dict:
    out = {}
    for item in items or []:
        name, sep, rest = item.partition("=")
        parts = rest.split(",")
        try:
            if not sep or len(parts) != 2:
                raise ValueError
            out[name.strip()] = (float(parts[0]), float(parts[1]))
        except ValueError:
            raise InputError(f"--bound {item!r} must be NAME=LOWER,UPPER in the parameter's unit, e.g. fIy=0.01,2") from None
    return out


def _series_target(args):
    from cmrobot.dynamics.reference import load_reference_csv
    from cmrobot.dynamics.targets import SeriesTarget, parse_uncertainty_m

    if args.reference is None:
        for option in ("lowpass_hz", "reference_uncertainty"):
            if getattr(args, option) is not None:
                raise InputError(f"--{option.replace('_', '-')} needs --reference")
        return None
    reference = load_reference_csv(args.reference, clock=args.reference_clock)
    if args.lowpass_hz is not None:
        reference = reference.lowpassed(args.lowpass_hz)
    uncertainty = None if args.reference_uncertainty is None else parse_uncertainty_m(args.reference_uncertainty, reference)
    return SeriesTarget(reference, uncertainty)


def _fmt_value(value: float) -> str:
    return "n/a" if value is None or not np.isfinite(value) else f"{value:.6g}"


def _print_calibration(result) -> None:
    from cmrobot.dynamics.calibration_model import PARAMETERS

    ident = result.identifiability
    print(f"configuration {result.config} at theta {np.round(result.theta_deg, 4).tolist()} deg "
          f"(host {np.round(result.host_theta_deg, 4).tolist()} deg): {len(result.free)} free parameter(s), "
          f"{result.evaluations} simulations, {result.elapsed_s:.1f} s; {'converged' if result.converged else 'NOT converged'}: {result.status}")
    print(f"  {'parameter':30s} {'start':>12s} {'value':>12s} {'1-sigma':>9s}  unit")
    for name in PARAMETERS:
        std = dict(zip(ident.names, ident.relative_std)).get(name)
        sigma = "" if std is None else ("undet." if not np.isfinite(std) else f"{std * 100:.3g} %")
        mark = "" if name in result.free else "  (kept)"
        print(f"  {name:30s} {_fmt_value(result.start[name]):>12s} {_fmt_value(result.values[name]):>12s} {sigma:>9s}  "
              f"{PARAMETERS[name].unit}{mark}")
    for target in result.targets:
        scale = target.value / target.value_si
        print(f"  target {target.name:14s} {target.value:.6g} {target.unit} +- {target.uncertainty:.3g}: model "
              f"{result.achieved[target.name] * scale:.6g} {target.unit}, miss {result.misses[target.name]:+.3g} uncertainties")
    for axis, rms in result.series_rms.items():
        print(f"  series {axis}: RMS miss {rms:.3g} uncertainties ({result.series.uncertainty_m * 1e3:.3g} mm each)")
    cond = "inf" if not np.isfinite(ident.condition_number) else f"{ident.condition_number:.4g}"
    print(f"  identifiability: singular values {np.array2string(ident.singular_values, precision=4)}, condition number {cond}")
    for line in ident.explain():
        print(f"    {line}")


def _cmd_calibrate(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from cmrobot.dynamics.calibration import calibrate
    from cmrobot.dynamics.targets import parse_metric_target

    targets = [parse_metric_target(text) for text in args.target]
    series = _series_target(args)
    if not targets and series is None:
        raise InputError("give targets: --target NAME=VALUE UNIT (repeatable) and/or --reference CSV")
    free = _parse_free(args.free)
    robot, pose = solve_pose(args)
    print(f"calibrating {', '.join(free)} of configuration {robot.config} to "
          f"{', '.join([t.name for t in targets] + (['the reference series'] if series else []))}: "
          f"at most {args.max_evaluations} simulations and {args.max_time_s:g} s", file=sys.stderr)
    result = calibrate(robot, pose, targets=targets, series=series, free=free, excitation=excitation_from_args(args),
                       damping=damping_from_args(args), bounds=_parse_bounds(args.bound), locked=args.locked, dt_s=args.dt_s,
                       max_evaluations=args.max_evaluations, max_time_s=args.max_time_s, sobol=args.sobol, seed=args.seed,
                       max_miss=args.max_miss, max_relative_std=args.max_relative_std, progress=False if args.quiet else None)
    doc = {"command": "calibrate", "reference": None if args.reference is None else str(args.reference),
           "lowpass_hz": args.lowpass_hz, **result.to_dict()}
    if args.out is not None:
        _write_calibration(args.out, result, doc)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        _print_calibration(result)
    for problem in result.problems + list(result.warnings):
        print(f"cmrobot calibrate: warning: {problem}", file=sys.stderr)
    if not result.converged or result.poor_fit:
        return EXIT_POOR
    return EXIT_UNDETERMINED if result.identifiability.undetermined else 0


def _write_calibration(out: Path, result, doc: dict) -> None:
    from cmrobot.viz import plot_reference_fit, plot_responses, save_figure

    with OutputDir(out, what="--out") as staging:
        write_json(staging.path / "calibration.json", doc)
        response = result.response
        write_csv(staging.path / "model_response.csv", ("t_s", "y_m", "z_m"),
                  zip(map(float, response.t_s), map(float, response.y_m), map(float, response.z_m)))
        if result.fitted_series is not None:
            t, y, z = result.fitted_series
            reference = result.series.reference
            fig = plot_reference_fit(t, reference.y_m[: t.size], reference.z_m[: t.size], y, z,
                                     reference_label=f"reference ({reference.clock} clock)", fitted_label="calibrated model")
        else:
            fig = plot_responses({"calibrated": response})
        save_figure(fig, staging.path / "fit.png")
    print(staging.summary(), file=sys.stderr)


def _lowpass_arg(text: str):
    if str(text).lower() == "auto":
        return "auto"
    if str(text).lower() == "none":
        return None
    try:
        return float(text)
    except ValueError:
        raise InputError(f"--lowpass-hz {text!r} must be a frequency [Hz], auto or none") from None


def _scale_m_per_px(args) -> float:
    from cmrobot.dynamics.measure import scale_from_points

    if (args.mm_per_px is None) == (args.calibration is None):
        raise InputError("give the scale: --mm-per-px S or --calibration X1,Y1,X2,Y2,DIST_MM (one of them)")
    if args.mm_per_px is not None:
        if not (np.isfinite(args.mm_per_px) and args.mm_per_px > 0):
            raise InputError(f"--mm-per-px {args.mm_per_px!r} must be finite and > 0")
        return args.mm_per_px * 1e-3
    try:
        x1, y1, x2, y2, distance_mm = (float(v) for v in args.calibration.split(","))
    except ValueError:
        raise InputError(f"--calibration {args.calibration!r} must be X1,Y1,X2,Y2,DIST_MM (pixels, pixels, mm)") from None
    return scale_from_points((x1, y1), (x2, y2), distance_mm * 1e-3)


def _settle_words(metric) -> str:
    """An attenuation in words: "3.712 s" or "not settled within the record (residual 0.12 mm)"."""
    if metric.settled:
        return f"{metric.attenuation_time_s:.3f} s"
    return f"not settled within the record (residual {metric.residual_amplitude_m * 1e3:.3g} mm)"


def _cmd_measure(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from cmrobot.dynamics.measure import load_marker_csv, measure_track
    from cmrobot.dynamics.reference import write_reference_csv
    from cmrobot.dynamics.vibration import simulate_vibration
    from cmrobot.viz import plot_measured, save_figure

    track = load_marker_csv(args.track, fps=args.fps, time_column=args.time_column, frame_column=args.frame_column,
                            x_column=args.x_column, y_column=args.y_column)
    settling = settling_from_args(args)
    measured = measure_track(track, m_per_px=_scale_m_per_px(args), axes=args.image_axes, rest_s=args.rest_s,
                             detrend=args.detrend, lowpass_hz=_lowpass_arg(args.lowpass_hz), start_s=args.start_s,
                             threshold_ratio=settling["threshold_ratio"], threshold_m=settling["settle_tolerance_m"])
    doc = {"command": "measure", "measured": measured.to_dict()}
    model = None
    if not args.no_model:
        robot, pose = solve_pose(args)
        span = float(measured.t_s[-1] - measured.start_s)
        model = simulate_vibration(robot, pose, excitation=excitation_from_args(args), damping=damping_from_args(args), dt_s=args.dt_s,
                                   t_end_s=span + 0.5, locked=args.locked, **settling)
        doc["model"] = {"config": robot.config, "theta_deg": np.degrees(pose.theta_rad).tolist(),
                        "host_theta_deg": model.host_theta_deg, "excitation": model.excitation.to_dict(),
                        "damping": {"alpha_per_s": model.damping.alpha_per_s, "beta_s": model.damping.beta_s},
                        "metrics": model.metrics_dict(), "frequencies_hz": model.frequencies_hz.tolist()}
    reference = measured.reference()
    doc["calibrate_with"] = (f"cmrobot calibrate --reference {Path(args.out) / 'reference.csv'} --reference-clock residual "
                             "--config ... --theta ...")
    with OutputDir(args.out, what="--out") as staging:
        write_json(staging.path / "metrics.json", doc)
        write_csv(staging.path / "displacement.csv", ("t_s", "y_m", "z_m"),
                  zip(map(float, measured.t_s), map(float, measured.y_m), map(float, measured.z_m)))
        write_reference_csv(staging.path / "reference.csv", reference)
        save_figure(plot_measured(measured, model), staging.path / "measured.png")
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        m = measured.metrics
        print(f"measured {track.source}: {track.t_s.size} samples at {1 / track.dt_s:.6g} Hz, scale {measured.m_per_px * 1e3:.6g} mm/px, "
              f"low-pass {measured.lowpass_hz if measured.lowpass_hz is None else f'{measured.lowpass_hz:.4g} Hz'}, "
              f"detrend {measured.detrend}, residual vibration from {measured.start_s:.4f} s ({measured.start_axis})")
        for axis in ("y", "z"):
            line = (f"  {axis.upper()}: max {m[axis].max_amplitude_m * 1e3:.4f} mm, period {m[axis].dominant_period_s:.4f} s, "
                    f"attenuation {_settle_words(m[axis])}")
            if model is not None:
                mm = model.metrics[axis]
                line += f"   | model {mm.max_amplitude_m * 1e3:.4f} mm, {mm.dominant_period_s:.4f} s, attenuation {_settle_words(mm)}"
            print(line)
    print(staging.summary(), file=sys.stderr)
    for warning in measured.warnings:
        print(f"cmrobot measure: warning: {warning}", file=sys.stderr)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register calibrate and measure."""
    from cmrobot.dynamics.calibration import DEFAULT_FREE, DEFAULT_MAX_EVALUATIONS, DEFAULT_MAX_MISS, DEFAULT_MAX_TIME_S
    from cmrobot.dynamics.identifiability import DEFAULT_MAX_RELATIVE_STD
    from cmrobot.dynamics.reference import REFERENCE_CLOCKS

    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("calibrate", help="fit section factors, reducer stiffness, damping or pulse to measured metrics "
                       "and/or a response, with identifiability", epilog=CALIBRATE_EPILOG + "\n" + conventions, formatter_class=fmt)
    add_pose_arguments(p)
    p.add_argument("--target", action="append", default=[], metavar="NAME=VALUE UNIT[+-U]",
                   help="a metric target, e.g. max_z=1.664mm+-3%% (repeatable; see below)")
    p.add_argument("--reference", type=Path, help="reference response CSV t_s,y_m,z_m (uniform time) to match sample by sample")
    p.add_argument("--reference-clock", choices=REFERENCE_CLOCKS, default="load",
                   help="where the reference's t = 0 lies: load (the load starts; default) or residual (its residual vibration starts)")
    p.add_argument("--reference-uncertainty", metavar="LENGTH|PCT",
                   help="one standard deviation of each reference sample, e.g. 0.01mm or 1%% of its peak (default 1%%)")
    p.add_argument("--lowpass-hz", type=float, help="zero-phase Butterworth low-pass of the reference first [Hz]")
    p.add_argument("--free", default=",".join(DEFAULT_FREE), help=f"parameters to fit (default {','.join(DEFAULT_FREE)})")
    p.add_argument("--bound", action="append", default=[], metavar="NAME=LO,HI", help="bounds of a free parameter in its unit (repeatable)")
    add_excitation_arguments(p)
    add_damping_arguments(p)
    p.add_argument("--dt-s", type=float, help="time step [s] (default 1e-4 or the reference's if finer; tied to the pulse)")
    p.add_argument("--max-evaluations", type=int, default=DEFAULT_MAX_EVALUATIONS,
                   help=f"most simulations, all included (default {DEFAULT_MAX_EVALUATIONS})")
    p.add_argument("--max-time-s", type=float, default=DEFAULT_MAX_TIME_S, help=f"most wall time [s] (default {DEFAULT_MAX_TIME_S:g})")
    p.add_argument("--sobol", type=int, default=0, help="Sobol sample size whose best point may replace the start (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Sobol sample (default 0)")
    p.add_argument("--max-miss", type=float, default=DEFAULT_MAX_MISS,
                   help=f"poor fit beyond this many uncertainties (default {DEFAULT_MAX_MISS:g})")
    p.add_argument("--max-relative-std", type=float, default=DEFAULT_MAX_RELATIVE_STD,
                   help=f"a parameter is undetermined beyond this 1-sigma relative uncertainty (default {DEFAULT_MAX_RELATIVE_STD:g})")
    p.add_argument("--out", type=Path, help="output folder: calibration.json, model_response.csv, fit.png")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=_cmd_calibrate)

    p = sub.add_parser("measure", help="camera-tracked marker CSV -> A13 displacement, residual-vibration metrics, "
                       "a calibration reference, a plot against the model", epilog=MEASURE_EPILOG + "\n" + conventions,
                       formatter_class=fmt)
    p.add_argument("track", type=Path, help="marker track CSV (time or frame index, pixel x and y)")
    group = p.add_argument_group("track columns and scale")
    group.add_argument("--fps", type=float, help="frame rate [1/s]: time = frame index / fps (instead of a time column)")
    group.add_argument("--time-column", default="t_s", help="time column [s] (default t_s)")
    group.add_argument("--frame-column", default="frame", help="frame index column, with --fps (default frame)")
    group.add_argument("--x-column", default="x_px", help="marker x column [px] (default x_px)")
    group.add_argument("--y-column", default="y_px", help="marker y column [px] (default y_px)")
    group.add_argument("--mm-per-px", type=float, help="scale [mm/px]")
    group.add_argument("--calibration", metavar="X1,Y1,X2,Y2,DIST_MM", help="scale from two image points [px] DIST_MM apart")
    group.add_argument("--image-axes", default="y=x,z=-y", help="world y, z as image axes (default y=x,z=-y)")
    group = p.add_argument_group("processing")
    group.add_argument("--rest-s", type=float, default=0.1, help="rest windows at the start (and end) [s] (default 0.1)")
    group.add_argument("--detrend", choices=("auto", "linear", "offset"), default="auto", help="default auto (see below)")
    group.add_argument("--lowpass-hz", default="auto", help="low-pass cutoff [Hz], auto (5 x dominant frequency) or none")
    group.add_argument("--start-s", type=float, help="start of the residual vibration [s] (default: found)")
    add_settling_arguments(group)
    group = p.add_argument_group("the model to compare with")
    add_pose_arguments(group)
    add_excitation_arguments(group)
    add_damping_arguments(group)
    group.add_argument("--dt-s", type=float, default=1e-4, help="model time step [s] (default 1e-4)")
    group.add_argument("--no-model", action="store_true", help="no model comparison")
    p.add_argument("--out", type=Path, default=Path("measure"), help="output folder (default ./measure)")
    p.add_argument("--json", action="store_true", help="print metrics.json")
    p.set_defaults(handler=_cmd_measure)
