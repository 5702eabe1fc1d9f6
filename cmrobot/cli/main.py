"""The ``cmrobot`` command line. Angles are given and printed in degrees; SI otherwise.

Every sub-command is in-process testable: ``main(["pose", "--config", "D", ...])``.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

from cmrobot.cli import calibrate, design, dynamics, dynamics_map, inertia, motion, reproduce, rigid, serve, shaping
from cmrobot.errors import CMRobotError
from cmrobot.io import check_output_dir, check_output_file

__all__ = ["get_argument_parser", "main"]

CONVENTIONS = """\
conventions:
  world frame z up, origin on the base yaw axis at floor level, arm plane YOZ at theta1 = 0,
  reach along +y. theta = (theta1, theta2, theta3, theta4) are the configuration's own motor
  angles in degrees: theta1 base yaw, theta2 big arm (0 = horizontal, up positive),
  theta3 forearm (A: relative to the big arm; B-D: absolute, theta3 = thetaA3 + theta2),
  theta4 gripper (D: motor angle = gripper angle / bevel ratio). --host gives configuration
  A's angles instead. Workspace (host): theta2 in [-7.49, 37.40], thetaA3 in [18.03, 70],
  theta1 in [-180, 180], thetaA4 in [-60, 60] deg. Lengths m, masses kg, inertia kg*m^2.
"""


#: A value that starts with "-" but is a number or a comma-separated list of numbers (a
#: negative angle, offset or coefficient: ``-90,10,40,0``, ``-0.05,0,-0.2``, ``-1e-3``), which
#: argparse would otherwise take for an option ("expected one argument").
_NEGATIVE_VALUES = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(,\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)*$")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on standard error (exit status 2):
    the option, the bad value, what is allowed, and where the full usage is; a value that
    starts with a minus sign is read as the value it is (:data:`_NEGATIVE_VALUES`)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_VALUES  # argparse's rule accepts only a lone -N or -N.N

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def get_argument_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cmrobot`` command."""
    parser = _Parser(
        prog="cmrobot",
        description="Rigid-flexible analysis of the controllable-mechanism (CM) palletizing robot, configurations A-D.",
        epilog=CONVENTIONS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from cmrobot import __version__

    parser.add_argument("--version", action="version", version=f"cmrobot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    rigid.add_commands(sub, CONVENTIONS)
    inertia.add_commands(sub, CONVENTIONS)
    dynamics.add_commands(sub, CONVENTIONS)
    reproduce.add_commands(sub, CONVENTIONS)
    serve.add_commands(sub, CONVENTIONS)
    calibrate.add_commands(sub, CONVENTIONS)
    dynamics_map.add_commands(sub, CONVENTIONS)
    motion.add_commands(sub, CONVENTIONS)
    shaping.add_commands(sub, CONVENTIONS)
    design.add_commands(sub, CONVENTIONS)
    return parser


#: Options that name an output file or folder: checked before any work is done.
_OUTPUT_FILES = ("output", "report", "static")
_OUTPUT_DIRS = ("out", "state")


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 2 bad input or failure,
    130 interrupted, 141 when the reader of standard output went away, as Unix tools)."""
    parser = get_argument_parser()
    args = parser.parse_args(argv)
    try:
        for name in _OUTPUT_FILES:
            if getattr(args, name, None) is not None:
                check_output_file(getattr(args, name), what=f"--{name}")
        for name in _OUTPUT_DIRS:
            if getattr(args, name, None) is not None:
                check_output_dir(getattr(args, name), what=f"--{name}")
        return int(args.handler(args) or 0)
    except CMRobotError as exc:
        print(f"cmrobot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cmrobot {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of our output went away (e.g. `| head -1`): stop quietly, as Unix tools
        # do, and keep Python from complaining again when it flushes stdout at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141

