"""Options and helpers shared by the sub-commands: angles, configurations, model parameters,
the excitation and damping of the flexible model."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from cmrobot.errors import InputError
from cmrobot.rigid.build import CONFIGURATIONS, check_config
from cmrobot.rigid.loader import load
from cmrobot.rigid.params import load_params_file
from cmrobot.rigid.workspace import PAPER_HOST_LIMITS_DEG

__all__ = [
    "add_damping_arguments",
    "add_excitation_arguments",
    "add_executor_arguments",
    "add_force_arguments",
    "add_model_arguments",
    "add_payload_arguments",
    "add_pose_arguments",
    "add_settling_arguments",
    "angle_argument",
    "check_grid",
    "damping_from_args",
    "excitation_from_args",
    "executor_from_args",
    "force_from_args",
    "integer_argument",
    "load_robot",
    "model_overrides",
    "parse_angles_deg",
    "parse_config_list",
    "parse_xyz_m",
    "payload_from_args",
    "pose_report",
    "settling_from_args",
    "solve_pose",
]


def parse_angles_deg(text: str, count: int = 4, *, option: str = "--theta") -> np.ndarray:
    """``"0,10,40,0"`` -> angles [rad]; InputError names ``option``, the bad text and what is
    allowed (``count`` finite numbers in degrees)."""
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError as exc:
        raise InputError(f"{option} {text!r} must be {count} comma-separated numbers in degrees, e.g. 0,10,40,0") from exc
    if len(values) != count:
        raise InputError(f"{option} {text!r} has {len(values)} values; give {count} (theta1..theta{count}) in degrees")
    for k, value in enumerate(values):
        if not np.isfinite(value):
            raise InputError(f"{option} {text!r}: theta{k + 1} = {value!r} is not a finite number; give {count} angles in degrees")
    return np.radians(values)


def integer_argument(text: str) -> int:
    """argparse type of a count or seed: ``"64"`` or ``"1e8"`` -> int (the range is checked
    by the command, whose message gives it); a fraction or a word is refused here."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; give an integer") from None
    if not value.is_integer():
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
    return int(value)


def check_grid(points: int, *, option: str = "--grid") -> int:
    """``points`` per axis of a map if it is an integer >= 2, else InputError naming ``option``
    (the upper bound is checked by the map, whose message gives it and what it would cost)."""
    if points < 2:
        raise InputError(f"{option} {points}: the grid size must be an integer >= 2 (points per axis of the map)")
    return points


def angle_argument(joint: int):
    """argparse type of a fixed host angle ``--theta<joint>`` [deg] of a map: a finite number
    within the host workspace's range of that joint (theta1 [-180, 180], theta4 [-60, 60])."""
    low, high = (float(v) for v in PAPER_HOST_LIMITS_DEG[joint - 1])

    def angle(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not (np.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"{text!r} must be an angle in degrees in [{low:g}, {high:g}] "
                                             f"(the host workspace's theta{joint})")
        return value

    return angle


def parse_config_list(text: str) -> list[str]:
    """``"all"`` or ``"A,C"`` -> list of configuration names."""
    if str(text).strip().lower() == "all":
        return list(CONFIGURATIONS)
    return [check_config(c) for c in str(text).split(",")]


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """--params FILE and --set NAME=VALUE (the model parameters, SI units, angles in deg)."""
    parser.add_argument("--params", type=Path, help="YAML parameter file (e.g. the output of fit-inertia); default: the shipped set")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override one parameter, e.g. --set big_arm_length_m=0.5 (repeatable; names: cmrobot.rigid.params.PARAMETERS)")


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


def add_payload_arguments(parser: argparse.ArgumentParser) -> None:
    """--payload-kg, --payload-box-m, --payload-offset-m, --allow-overload: a box on the gripper."""
    group = parser.add_argument_group("payload (a box fixed to the gripper at A13; default: empty gripper)")
    group.add_argument("--payload-kg", type=float, help="payload mass [kg] (at most rated_payload_kg unless --allow-overload)")
    group.add_argument("--payload-box-m", metavar="LX,LY,LZ",
                       help="box sides [m] along the gripper frame's x, y, z (a uniform solid box; default: a point mass)")
    group.add_argument("--payload-offset-m", metavar="X,Y,Z",
                       help="centre of mass from A13 in the gripper frame [m] (default: centred under the gripper plate)")
    group.add_argument("--allow-overload", action="store_true", help="accept a payload above rated_payload_kg")


def add_payload_axis_arguments(parser: argparse.ArgumentParser, *, layout: str) -> None:
    """--payload-kg M1,M2,..., --payload-box-m, --payload-offset-m, --allow-overload: a
    payload axis (one mass: as add_payload_arguments; ``layout`` says where several go)."""
    group = parser.add_argument_group("payload (a box fixed to the gripper at A13; default: empty gripper)")
    group.add_argument("--payload-kg", dest="payload_kg_list", metavar="M or M1,M2,...",
                       help="payload mass [kg] on the gripper, or a payload axis of several, e.g. 0,10,20 (0 = empty gripper; "
                            f"at most rated_payload_kg unless --allow-overload): {layout}")
    group.add_argument("--payload-box-m", metavar="LX,LY,LZ", help="box sides [m] of the payload (default: a point mass)")
    group.add_argument("--payload-offset-m", metavar="X,Y,Z", help="payload centre of mass from A13 [m] (default: under the plate)")
    group.add_argument("--allow-overload", action="store_true", help="accept payloads above rated_payload_kg")


def payload_masses_from_args(args) -> list[float]:
    """The payload masses [kg] of ``--payload-kg M1,M2,...`` (0: empty gripper), at least one."""
    text = getattr(args, "payload_kg_list", None)
    if text is None:
        _refuse_box_without_payload(args)
        return [0.0]
    try:
        masses = [float(v) for v in str(text).split(",")]
    except ValueError as exc:
        raise InputError(f"--payload-kg {text!r} must be comma-separated masses in kg, e.g. 0,10,20") from exc
    if not masses or any(not np.isfinite(m) or m < 0 for m in masses) or len(set(masses)) != len(masses):
        raise InputError(f"--payload-kg {text!r} must be distinct finite masses >= 0 kg (0: empty gripper)")
    if not any(masses):  # only the empty gripper: a box or offset would be silently ignored
        _refuse_box_without_payload(args)
    return masses


def _refuse_box_without_payload(args) -> None:
    """InputError when ``--payload-box-m`` / ``--payload-offset-m`` are given without a payload
    mass (the one message of every command with payload options)."""
    if getattr(args, "payload_box_m", None) is not None or getattr(args, "payload_offset_m", None) is not None:
        raise InputError("--payload-box-m / --payload-offset-m need --payload-kg (the box's mass in kg)")


def payload_of_mass(args, mass: float):
    """The :class:`~cmrobot.rigid.payload.Payload` of ``mass`` kg with ``--payload-box-m`` and
    ``--payload-offset-m`` (None for 0 kg: the empty gripper)."""
    from cmrobot.rigid.payload import Payload

    if mass == 0:
        return None
    box, offset = getattr(args, "payload_box_m", None), getattr(args, "payload_offset_m", None)
    return Payload(mass, box_m=None if box is None else parse_xyz_m(box, "--payload-box-m"),
                   offset_m=None if offset is None else parse_xyz_m(offset, "--payload-offset-m"))


def parse_xyz_m(text: str, option: str) -> tuple[float, float, float]:
    """``"0.4,0.3,0.2"`` -> three numbers [m]; InputError names ``option`` and the text."""
    try:
        values = tuple(float(v) for v in str(text).split(","))
    except ValueError as exc:
        raise InputError(f"{option} {text!r} must be three comma-separated numbers in m, e.g. 0.4,0.3,0.25") from exc
    if len(values) != 3:
        raise InputError(f"{option} {text!r} has {len(values)} values; give three (x,y,z) in m")
    return values


def payload_from_args(args):
    """The :class:`~cmrobot.rigid.payload.Payload` of ``--payload-kg`` & co. (None without it)."""
    from cmrobot.rigid.payload import Payload

    mass = getattr(args, "payload_kg", None)
    box, offset = getattr(args, "payload_box_m", None), getattr(args, "payload_offset_m", None)
    if mass is None:
        _refuse_box_without_payload(args)
        return None
    return Payload(mass, box_m=None if box is None else parse_xyz_m(box, "--payload-box-m"),
                   offset_m=None if offset is None else parse_xyz_m(offset, "--payload-offset-m"))


def load_robot(args, config: str | None = None):
    """The robot of ``config`` (default ``args.config``) with the command's parameters and
    payload (``--payload-kg`` & co., when the command has them)."""
    return load(config or args.config, payload=payload_from_args(args),
                allow_overload=bool(getattr(args, "allow_overload", False)), **model_overrides(args))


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
    """The JSON document of ``cmrobot pose`` (:func:`cmrobot.documents.pose_document` in degrees)."""
    from cmrobot.documents import pose_document

    return pose_document(robot, pose, angles="deg")


def add_executor_arguments(parser: argparse.ArgumentParser, *, default: str = "serial") -> None:
    """--executor, --workers, --scheduler: where the blocks of a sweep run (``default``: the
    executor when none is named)."""
    from cmrobot.executors import EXECUTORS

    group = parser.add_argument_group("where the work runs (the numbers are the same on every executor)")
    group.add_argument("--executor", choices=EXECUTORS,
                       help=f"serial (this process), auto (this process, and worker processes started in the background "
                            f"that take blocks as soon as they are up: --workers - 1 of them, at most one fewer than the "
                            f"blocks; a run that ends before they are up runs here alone), processes (a local process "
                            f"pool) or dask (Dask distributed: the cluster at --scheduler, else a LocalCluster on "
                            f"127.0.0.1); default {default}")
    group.add_argument("--workers", type=int, help="worker processes of a process pool or a LocalCluster; for auto this "
                                                   "process and its workers together (default: the CPUs)")
    group.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="address of a running Dask scheduler (`dask scheduler` prints it); implies --executor dask")
    parser.set_defaults(default_executor=default)


def executor_from_args(args):
    """The :class:`~cmrobot.executors.Executor` named by ``--executor``/``--workers``/``--scheduler``
    (none named: the command's default, :func:`add_executor_arguments`)."""
    from cmrobot.executors import Executor

    scheduler = getattr(args, "scheduler", None)
    kind = getattr(args, "executor", None) or ("dask" if scheduler else getattr(args, "default_executor", "serial"))
    return Executor(kind, workers=getattr(args, "workers", None), scheduler=scheduler)


#: The paper's load at A13 [N].
DEFAULT_FORCE_N = -50.0


def add_force_arguments(parser, *, help: str = "force at A13 [N] (default -50, the paper's)") -> None:
    """--force-n, and its old name --impulse-n (a force in N, not an impulse; still read, with a warning)."""
    parser.add_argument("--force-n", type=float, help=help)
    parser.add_argument("--impulse-n", type=float, help="deprecated old name of --force-n (the value is a force [N])")


def force_from_args(args, *, command: str = "cmrobot") -> float:
    """The force [N] of ``--force-n`` (or the deprecated ``--impulse-n``, with a one-line
    warning on standard error); InputError when both are given."""
    force, old = getattr(args, "force_n", None), getattr(args, "impulse_n", None)
    if old is None:
        return DEFAULT_FORCE_N if force is None else force
    if force is not None:
        raise InputError(f"--force-n {force:g} and --impulse-n {old:g} both given; --impulse-n is the old name of "
                         "--force-n (a force in N): give only --force-n")
    print(f"{command}: warning: --impulse-n is deprecated (its value is a force in N, not an impulse); use --force-n {old:g}",
          file=sys.stderr)
    return old


def add_excitation_arguments(parser: argparse.ArgumentParser) -> None:
    """--force-n (old name --impulse-n), --pulse-s, --shape, --series, --direction, --locked: the load at A13."""
    add_force_arguments(parser)
    parser.add_argument("--pulse-s", type=float, default=0.01, help="pulse duration [s] (default 0.01)")
    parser.add_argument("--shape", choices=("rectangular", "half-sine", "release"), default="rectangular",
                        help="rectangular or half-sine pulse, or release from the static deflection (default rectangular)")
    parser.add_argument("--series", help="CSV t_s,f_n: an arbitrary force history at A13 instead")
    parser.add_argument("--direction", choices=("x", "y", "z"), default="z", help="world axis of the force (default z)")
    parser.add_argument("--locked", action="store_true", help="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")


def excitation_from_args(args):
    """The :class:`~cmrobot.dynamics.vibration.Excitation` named by :func:`add_excitation_arguments`."""
    from cmrobot.dynamics.vibration import Excitation

    if args.series:
        try:
            with open(args.series, newline="", encoding="utf-8") as handle:
                reader = csv.DictReader(handle)
                rows = list(reader)
                found = list(reader.fieldnames or [])
        except OSError as exc:
            raise InputError(f"--series {args.series!r}: cannot read it ({exc.strerror})") from exc
        except (UnicodeDecodeError, csv.Error) as exc:
            raise InputError(f"--series {args.series!r} is not a CSV text file ({exc})") from exc
        if "t_s" not in found or "f_n" not in found:
            raise InputError(f"--series {args.series!r} needs columns t_s,f_n; found {found or 'an empty file'}")
        if len(rows) < 2:
            raise InputError(f"--series {args.series!r} has {len(rows)} samples below its header; give at least 2 (t_s,f_n)")
        values = {"t_s": [], "f_n": []}
        for row_number, row in enumerate(rows, start=2):
            for column, into in values.items():
                try:
                    value = float(row[column])
                except (TypeError, ValueError):
                    value = float("nan")
                if not np.isfinite(value):
                    raise InputError(f"--series {args.series!r} row {row_number}: {column} = {row[column]!r} is missing "
                                     "or not a finite number")
                into.append(value)
        t, f = tuple(values["t_s"]), tuple(values["f_n"])
        for row_number, (before, after) in enumerate(zip(t, t[1:]), start=3):
            if after <= before:
                raise InputError(f"--series {args.series!r} row {row_number}: t_s = {after!r} s after {before!r} s; "
                                 "times must be strictly increasing")
        return Excitation("series", direction=args.direction, series_t_s=t, series_f_n=f)
    command = f"cmrobot {getattr(args, 'command', '')}".strip()
    return Excitation(args.shape, force_from_args(args, command=command), args.pulse_s, args.direction)


def add_damping_arguments(parser: argparse.ArgumentParser) -> None:
    """--alpha, --beta: Rayleigh damping C = alpha M + beta K."""
    parser.add_argument("--alpha", type=float, help="Rayleigh alpha [1/s] (default: 2 %% at 5 and 60 Hz, with beta)")
    parser.add_argument("--beta", type=float, help="Rayleigh beta [s] (default: 2 %% at 5 and 60 Hz, with alpha)")


def damping_from_args(args):
    """The Rayleigh damping of ``--alpha``/``--beta`` (the default when neither is given;
    one given alone leaves the other at 0)."""
    from cmrobot import fem
    from cmrobot.dynamics.vibration import DEFAULT_DAMPING
    from cmrobot.errors import translate_fem_errors

    if args.alpha is None and args.beta is None:
        return DEFAULT_DAMPING
    return translate_fem_errors(fem.RayleighDamping)(args.alpha or 0.0, args.beta or 0.0)


def add_settling_arguments(parser: argparse.ArgumentParser, *, record: bool = False) -> None:
    """--threshold, --settle-tolerance-mm (and with ``record``: --max-record-s, --fixed-record):
    the settling rule's tolerance, relative or absolute, and how long the record may grow."""
    parser.add_argument("--threshold", type=float, default=0.05,
                        help="attenuation (settling) tolerance, a fraction of the maximum amplitude (default 0.05)")
    parser.add_argument("--settle-tolerance-mm", type=float, metavar="MM",
                        help="absolute attenuation (settling) tolerance [mm], e.g. 0.1, instead of --threshold")
    if record:
        parser.add_argument("--max-record-s", type=float, default=30.0,
                            help="longest record [s]: the record is extended from --t-end-s until the response has "
                                 "settled, up to this (default 30)")
        parser.add_argument("--fixed-record", action="store_true",
                            help="simulate exactly --t-end-s, do not extend the record until the response settles")


def settling_from_args(args) -> dict:
    """Keywords of :func:`~cmrobot.dynamics.vibration.simulate_vibration` (threshold_ratio,
    settle_tolerance_m and, when the parser has them, extend_record, max_record_s) from
    :func:`add_settling_arguments`'s options, checked with the option's name in the message."""
    ratio = args.threshold
    if not (np.isfinite(ratio) and 0 < ratio < 1):
        raise InputError(f"--threshold {ratio!r} must be a fraction in (0, 1) of the maximum amplitude, e.g. 0.05")
    out: dict = {"threshold_ratio": float(ratio), "settle_tolerance_m": None}
    if args.settle_tolerance_mm is not None:
        mm = args.settle_tolerance_mm
        if not (np.isfinite(mm) and mm > 0):
            raise InputError(f"--settle-tolerance-mm {mm!r} must be a tolerance > 0 in millimetres, e.g. 0.1")
        out["settle_tolerance_m"] = 1e-3 * float(mm)
    if hasattr(args, "max_record_s"):
        cap = args.max_record_s
        if not (np.isfinite(cap) and cap > 0):
            raise InputError(f"--max-record-s {cap!r} must be a record length > 0 in seconds, e.g. 30")
        out.update(extend_record=not args.fixed_record, max_record_s=float(cap))
    return out
