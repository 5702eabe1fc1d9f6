"""Fuzz (hypothesis) of the command line's option grammar and of the Python API's entry
points: every input ends in a clean error of the project's own types (exit status 2 on the
command line) or a valid result -- never a traceback, never NaN/inf with exit status 0.

The option grammar is read from the argument parser itself, so that a new option is fuzzed
without editing this file. Values are drawn from a pool of the inputs that broke the first
release (NaN, inf, 1e300, negative, zero, a fraction for a count, words, empty strings) and
small valid ones, so that an accepted combination still runs in a fraction of a second.
Deterministic (``derandomize``): the same examples in every run.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import cmrobot
from cmrobot.cli import get_argument_parser, main

#: Commands left out: a live server or viewer waits for its user, and the whole
#: reproduction / fit runs for tens of seconds even at its smallest (they are tested elsewhere).
SKIP = {"serve", "view", "reproduce"}

#: Bad values for any option taking a value.
BAD = ["nan", "inf", "-inf", "1e300", "-1e300", "-1", "0", "0.5", "abc", "", "1,2", "nan,nan,nan,nan", "1e9"]

#: Small valid values per option (runs stay short); options absent here get only BAD values
#: and the parser's choices.
GOOD = {
    "--config": ["A", "D", "all", "B,C"], "--theta": ["0,10,40,0", "0,5,30,10"], "--host-theta": ["0,10,40,0"],
    "--grid": ["2", "3"], "--report-grid": ["3"], "--sobol": ["2"], "--starts": ["1"], "--max-evaluations": ["2"],
    "--seed": ["1"], "--about-point": ["0,0,0", "0.1,0.2,0.3"], "--theta1": ["0", "20"], "--theta4": ["0"],
    "--dt-s": ["0.001"], "--t-end-s": ["0.05"], "--pulse-s": ["0.01"], "--force-n": ["-50"], "--impulse-n": ["-50"], "--alpha": ["1"],
    "--beta": ["1e-4"], "--n": ["3"], "--mode": ["1"], "--n-modes": ["4"], "--truncation-target": ["0.01"],
    "--threshold": ["0.05"], "--max-hours": ["0.01"], "--set": ["motor3_mass_kg=12", "big_arm_length_m=0.5"],
    "--target": ["max_z=1mm+-0.1mm"], "--free": ["fIy"], "--max-time-s": ["5"], "--fps": ["1000"],
    "--mm-per-px": ["0.1"], "--lowpass-hz": ["40"], "--workers": ["1"],
}

#: Options naming files or folders: given paths under the test's own folder.
PATHS = {"--output": "out.dat", "--report": "report.md", "--static": "page.html", "--out": "outdir",
         "--params": "params.yaml", "--series": "series.csv", "--reference": "ref.csv", "--urdf": "robot.urdf",
         "--calibration": "cal.csv"}


def _grammar() -> dict:
    parser = get_argument_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    grammar = {}
    for name, subparser in sub.choices.items():
        if name in SKIP:
            continue
        options = []
        for action in subparser._actions:
            if not action.option_strings or action.dest == "help":
                continue
            flag = action.option_strings[-1]
            options.append((flag, action.nargs == 0, tuple(action.choices or ()), action.required))
        positionals = [a.dest for a in subparser._actions if not a.option_strings]
        grammar[name] = (options, positionals)
    return grammar


GRAMMAR = _grammar()


@st.composite
def command_lines(draw):
    name = draw(st.sampled_from(sorted(GRAMMAR)))
    options, positionals = GRAMMAR[name]
    argv = [name]
    for flag, is_switch, choices, required in options:
        if flag in ("--executor", "--scheduler", "--workers") or not (required or draw(st.booleans())):
            continue  # executors are tested with real workers elsewhere
        if is_switch:
            argv.append(flag)
        elif flag in PATHS:
            argv += [flag, draw(st.sampled_from([PATHS[flag], ".", "", "/dev/null", "missing/dir/x"]))]
        else:
            good = list(choices) + GOOD.get(flag, [])
            # mostly valid values (so that accepted combinations run), the rest from BAD
            pool = good if good and draw(st.integers(0, 9)) < 7 else BAD
            argv += [flag, draw(st.sampled_from(pool))]
    argv += [draw(st.sampled_from(["track.csv", "missing.csv", ""])) for _ in positionals]
    return argv


_NUMBER = re.compile(r"(?<![A-Za-z_])(nan|inf|-inf|NaN|Infinity)(?![A-Za-z_])")


@settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=command_lines())
def test_command_line_is_a_clean_error_or_a_valid_result(argv, tmp_path_factory, monkeypatch):
    folder = tmp_path_factory.mktemp("fuzz")
    monkeypatch.chdir(folder)
    (folder / "params.yaml").write_text("motor3_mass_kg: 12.0\n")
    (folder / "series.csv").write_text("t_s,f_n\n0,0\n0.005,-50\n0.01,0\n")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as stop:  # argparse: usage error (2) or --help/--version (0)
            code = stop.code
    event(f"{argv[0]}: exit {code}")  # shown by pytest --hypothesis-show-statistics
    assert "Traceback" not in err.getvalue(), (argv, err.getvalue())
    assert code in (0, 2, 3, 4), (argv, code, err.getvalue()[-2000:])
    if code == 2:
        assert err.getvalue().strip(), argv  # an error says what was wrong
    if code == 0:
        printed = out.getvalue()
        assert not _NUMBER.search(printed), (argv, printed[:2000])
        if "--json" in argv and printed.strip().startswith(("{", "[")):
            json.loads(printed, parse_constant=lambda c: pytest.fail(f"{argv}: {c} in the JSON output"))


# -- the Python API ---------------------------------------------------------------------------

NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e300, 1e-300, 0.3]))


def _finite(value) -> bool:
    if isinstance(value, (float, np.floating)):
        return math.isfinite(value)
    if isinstance(value, np.ndarray):
        return bool(np.isfinite(value[~np.isnan(value)] if value.dtype.kind == "f" else value).all())
    return True


@settings(max_examples=150, deadline=None, derandomize=True)
@given(config=st.sampled_from("ABCD"), theta=st.lists(NUMBERS, min_size=0, max_size=5), host=st.booleans(),
       name=st.sampled_from(["big_arm_length_m", "motor3_mass_kg", "leveling_crank_m", "link_young_pa", "no_such"]),
       value=NUMBERS)
def test_api_load_and_solve(config, theta, host, name, value):
    try:
        robot = cmrobot.load(config, **{name: value})
    except cmrobot.CMRobotError:
        return
    try:
        pose = robot.solve(theta, host=host)
    except cmrobot.CMRobotError:
        return
    assert np.isfinite(pose.q).all() and pose.residual_m <= 1e-10


@settings(max_examples=60, deadline=None, derandomize=True)
@given(point=st.lists(NUMBERS, min_size=3, max_size=3), grid=st.sampled_from([0, 1, 2, 3, -5, 2.5, True, 10**9]),
       n_modes=st.sampled_from([0, -1, 1, 3, 10**6, 2.5]), dt=NUMBERS, t_end=NUMBERS)
def test_api_analyses(point, grid, n_modes, dt, t_end):
    from cmrobot.dynamics import natural_frequencies, simulate_vibration
    from cmrobot.inertia import composite_inertia, inertia_map

    robot = cmrobot.load("B")
    pose = robot.solve(np.radians([0, 10, 40, 0]), host=True)
    for call in (lambda: composite_inertia(robot, pose, about_point_m=point).Jx_kgm2,
                 lambda: inertia_map(robot, grid, progress=False).Jz_kgm2,
                 lambda: natural_frequencies(robot, pose, n_modes=n_modes).frequencies_hz,
                 lambda: simulate_vibration(robot, pose, dt_s=dt, t_end_s=min(t_end, 0.2) if t_end == t_end else t_end,
                                            max_record_s=0.4).z_m):  # a short cap: bad input is the point, not settling
        try:
            result = call()
        except cmrobot.CMRobotError:
            continue
        assert _finite(np.asarray(result, dtype=float)), result


# -- the bad inputs a user types, one by one -------------------------------------------------
# The bar: every bad input at the command line ends in exit status 2 with one line on
# standard error that names the input (and what is allowed), no traceback, and no file or
# folder left behind. Each row was tried by hand first; the rows marked "fixed" failed the
# bar before (a NaN angle reported in rad without naming --theta, a multi-line YAML error,
# "got NoneType" for an empty file, "found []" for an empty CSV, an --out that could not be
# created named only its parent, a usage error printed the whole usage, --theta1 400 ended
# in "no node of the map has a value", an unsorted --series named an internal class).

_POSE_COMMANDS = {
    "pose": [], "view": ["--static", "page.html"], "schematic": ["-o", "s.png"], "inertia": [], "modes": [],
    "vibration": ["--out", "v"], "frame": ["-o", "f.json"], "calibrate": ["--target", "max_z=1mm", "--out", "c"],
    "measure": ["track.csv", "--mm-per-px", "0.1", "--out", "ms"],
}
_MODEL_COMMANDS = {**_POSE_COMMANDS, "urdf": [], "params": [], "models": ["--out", "m"],
                   "inertia-map": ["--grid", "2", "--out", "im"], "dynamics-map": ["--grid", "2", "--out", "dm"]}
_OUT_COMMANDS = {"models": [], "inertia-map": ["--grid", "2"], "vibration": [], "dynamics-map": ["--grid", "2"],
                 "reproduce": ["--grid", "2"], "calibrate": ["--target", "max_z=1mm"],
                 "measure": ["track.csv", "--mm-per-px", "0.1"]}
_OUTPUT_COMMANDS = {"urdf": ["-o"], "schematic": ["-o"], "frame": ["-o"], "fit-inertia": ["-o"], "view": ["--static"]}


def _bad_inputs():
    rows = []
    for name, base in _POSE_COMMANDS.items():
        rows += [
            ([name, *base, "--theta", "nan,0,0,0"], "--theta 'nan,0,0,0': theta1 = nan is not a finite number"),  # fixed
            ([name, *base, "--theta", "1,2"], "--theta '1,2' has 2 values; give 4"),
            ([name, *base, "--theta", "abc"], "--theta 'abc' must be 4 comma-separated numbers"),
            ([name, *base, "--theta", "0,200,40,0"], "[0.0, 200.0, 40.0, 0.0] deg are outside the workspace"),
        ]
    for name, base in _MODEL_COMMANDS.items():
        if name != "params":
            rows.append(([name, *base, "--config", "E"], "unknown configuration 'E'; choose one of A, B, C, D"))
        rows += [
            ([name, *base, "--params", "/nonexistent.yaml"], "'/nonexistent.yaml': No such file"),
            ([name, *base, "--params", "empty.yaml"], "parameter file 'empty.yaml' is empty"),  # fixed
            ([name, *base, "--params", "garbage.yaml"], "'garbage.yaml' is not valid YAML (expected ',' or ']'"),  # fixed
            ([name, *base, "--params", "list.yaml"], "'list.yaml' must hold a mapping of name: value lines, got a list"),
        ]
    for name, base in _OUT_COMMANDS.items():
        rows += [
            ([name, *base, "--out", "taken"], "--out 'taken' exists and is not a folder"),
            ([name, *base, "--out", "taken/x"], "--out 'taken/x' cannot be created: "),
        ]
    for name, flag in _OUTPUT_COMMANDS.items():
        rows += [
            ([name, *flag, "."], "'.' is a directory; give a file name inside it"),
            ([name, *flag, "missing/x.png"], "folder 'missing' of "),
        ]
    for name in ("inertia-map", "dynamics-map"):
        rows += [
            ([name, "--grid", "0", "--out", "g"], "--grid 0: the grid size must be an integer >= 2"),  # fixed
            ([name, "--grid", "-3", "--out", "g"], "--grid -3: the grid size must be an integer >= 2"),  # fixed
            ([name, "--grid", "abc", "--out", "g"], "argument --grid: 'abc' is not a number; give an integer"),  # fixed
            ([name, "--theta1", "400", "--out", "g"], "argument --theta1: '400' must be an angle in degrees in [-180, 180]"),  # fixed
            ([name, "--theta4", "nan", "--out", "g"], "argument --theta4: 'nan' must be an angle in degrees in [-60, 60]"),  # fixed
        ]
    for name in ("reproduce", "fit-inertia"):
        rows += [([name, "--grid", "0"], "grid = 0"), ([name, "--grid", "abc"], "argument --grid: 'abc' is not a number")]
    rows += [
        (["measure", "empty.csv", "--mm-per-px", "0.1"], "track 'empty.csv' is empty; it needs a header line"),  # fixed
        (["measure", "header.csv", "--mm-per-px", "0.1"], "track 'header.csv' has 0 samples; need at least 16"),
        (["measure", "/nonexistent.csv", "--mm-per-px", "0.1"], "cannot read track '/nonexistent.csv': No such file"),
        (["calibrate", "--reference", "empty.csv"], "reference 'empty.csv' is empty"),  # fixed
        (["calibrate", "--reference", "one_row.csv"], "reference 'one_row.csv' has 1 samples below its header"),  # fixed
        (["vibration", "--series", "empty.csv", "--out", "v"], "--series 'empty.csv' needs columns t_s,f_n; found an empty file"),
        (["vibration", "--series", "nan_series.csv", "--out", "v"], "--series 'nan_series.csv' row 3: f_n = 'nan'"),  # fixed
        (["vibration", "--series", "unsorted.csv", "--out", "v"], "row 4: t_s = 0.005 s after 0.01 s"),  # fixed
        (["pose", "--bogus"], "unrecognized arguments: --bogus (see cmrobot --help)"),  # fixed
    ]
    for target, needle in [("max_z", "target 'max_z' must read NAME=VALUE UNIT"), ("max_z=1", "target 'max_z=1' has no unit"),
                           ("max_z=abc mm", "target 'max_z=abc mm' must read"), ("max_z=1mm+-", "target 'max_z=1mm+-' must read"),
                           ("max_z=nanmm", "target 'max_z=nanmm' must read"), ("max_z=1 furlong", "unit 'furlong' is not a length unit"),
                           ("foo=1mm", "unknown name 'foo'"), ("max_z=-1mm", "max_z = -1.0 mm must be finite and > 0"),
                           ("max_z=1mm+-0mm", "uncertainty 0.0 mm must be finite and > 0")]:
        rows.append((["calibrate", "--target", target, "--out", "c"], needle))
    return rows


_FIXTURES = {
    "empty.yaml": "", "garbage.yaml": "a: [1, 2\n: : :\n", "list.yaml": "- 1\n- 2\n", "taken": "a file\n", "empty.csv": "",
    "header.csv": "t_s,x_px,y_px\n", "one_row.csv": "t_s,y_m,z_m\n0,0,0\n", "nan_series.csv": "t_s,f_n\n0,0\n0.01,nan\n0.02,0\n",
    "unsorted.csv": "t_s,f_n\n0,0\n0.01,-5\n0.005,0\n",
    "track.csv": "t_s,x_px,y_px\n" + "".join(f"{k * 0.002!r},{100 + 5 * math.sin(k / 5) * (k > 100)!r},200\n" for k in range(500)),
}


@pytest.mark.parametrize("argv, needle", _bad_inputs(), ids=lambda v: " ".join(v) if isinstance(v, list) else "")
def test_a_bad_input_is_one_line_naming_it_and_leaves_nothing(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for name, text in _FIXTURES.items():
        (tmp_path / name).write_text(text)
    try:
        code = main(argv)
    except SystemExit as stop:  # a usage error of argparse
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, (argv, err)
    assert needle in err, (argv, err)
    assert err.count("\n") == 1 and "Traceback" not in err, (argv, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(_FIXTURES), argv  # nothing left behind, not even hidden
