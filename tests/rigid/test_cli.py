"""The command line, in-process."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yourdfpy

import cmrobot
from cmrobot.cli.main import get_argument_parser, main


def test_help_explains_units_and_conventions(capsys):
    with pytest.raises(SystemExit):
        get_argument_parser().parse_args(["pose", "--help"])
    text = capsys.readouterr().out
    assert "degrees" in text and "thetaA3" in text and "--host" in text


def test_urdf_command_writes_a_loadable_file(tmp_path):
    out = tmp_path / "d.urdf"
    assert main(["urdf", "--config", "D", "-o", str(out)]) == 0
    text = out.read_text()
    assert "<closure" in text and 'config="D"' in text
    robot = yourdfpy.URDF.load(str(out), build_scene_graph=False, load_meshes=False)
    assert "d_crank1" in robot.link_map


def test_pose_json_matches_the_api(capsys):
    assert main(["pose", "--config", "D", "--theta", "0,10,40,0", "--host", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"config", "theta_deg", "host_theta_deg", "q", "points", "motors", "closure_residual_m"}
    np.testing.assert_allclose(doc["theta_deg"], [0, 10, 50, 0], atol=1e-12)
    np.testing.assert_allclose(doc["host_theta_deg"], [0, 10, 40, 0], atol=1e-12)
    robot = cmrobot.load("D")
    end = cmrobot.forward_kinematics(robot, np.radians([0, 10, 40, 0]), host=True)
    np.testing.assert_allclose(doc["points"]["A13"], end.position_m, atol=1e-12)
    np.testing.assert_allclose(doc["motors"]["motor4"], doc["points"]["D1"], atol=1e-12)
    assert doc["closure_residual_m"] <= 1e-10


def test_pose_text_and_errors(capsys):
    assert main(["pose", "--config", "A", "--theta", "0,10,40,0"]) == 0
    assert "A13" in capsys.readouterr().out
    assert main(["pose", "--config", "A", "--theta", "0,10,80,0"]) == 2
    assert "outside the workspace" in capsys.readouterr().err
    assert main(["pose", "--config", "Q"]) == 2
    assert "unknown configuration" in capsys.readouterr().err
    assert main(["pose", "--theta", "a,b,c,d"]) == 2
    assert "degrees" in capsys.readouterr().err


def test_schematic_and_models_commands(tmp_path):
    fig = tmp_path / "d.png"
    assert main(["schematic", "--config", "D", "--theta", "0,10,40,0", "--host", "-o", str(fig)]) == 0
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["models", "--out", str(tmp_path / "m")]) == 0
    names = sorted(p.name for p in (tmp_path / "m").iterdir())
    assert names == sorted([f"cm_robot_{c}.urdf" for c in "ABCD"] + [f"schematic_{c}.png" for c in "ABCD"] + ["schematics.png"])


def test_view_static_page(tmp_path):
    page = tmp_path / "d.html"
    assert main(["view", "--config", "D", "--theta", "0,10,40,0", "--host", "--static", str(page)]) == 0
    text = page.read_text()
    assert "<html" in text.lower() and len(text) > 10000


def test_view_serves_until_enter_then_stops(monkeypatch, capsys):
    seen = {}

    def fake_input():
        seen["url"] = capsys.readouterr().err
        raise EOFError  # the user closes standard input

    monkeypatch.setattr("builtins.input", fake_input)
    assert main(["view", "--config", "A", "--theta", "0,10,40,0", "--host"]) == 0
    assert "http://127.0.0.1:" in seen["url"]


def test_parameter_file_and_overrides_reach_every_command(tmp_path, capsys):
    params = tmp_path / "p.yaml"
    params.write_text("big_arm_length_m: 0.5\nmotor4_mass_kg: 3.0\n")
    assert main(["pose", "--config", "A", "--theta", "0,10,40,0", "--params", str(params), "--set", "forearm_length_m=0.9", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    points = {k: np.array(v) for k, v in doc["points"].items()}
    np.testing.assert_allclose(np.linalg.norm(points["A9"] - points["A6"]), 0.5, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(points["A12"] - points["A9"]), 0.9, rtol=1e-12)
    assert main(["inertia", "--config", "A", "--set", "motor4_mass_kg=3.0", "--json"]) == 0
    light = json.loads(capsys.readouterr().out)
    assert main(["inertia", "--config", "A", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mass_kg"] - light["mass_kg"] == pytest.approx(cmrobot.resolve_params()["motor4_mass_kg"] - 3.0, rel=1e-12)
    assert main(["pose", "--set", "bogus_m=1"]) == 2
    assert "valid names" in capsys.readouterr().err
    assert main(["modes", "--n", "0"]) == 2  # a FEM error reaches the user as a clean message
    assert "n_modes" in capsys.readouterr().err


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """``cmrobot urdf | head -1``: the pipe closes before the write, as Unix tools: no traceback."""
    import shutil
    import subprocess

    proc = subprocess.Popen([shutil.which("cmrobot"), "urdf", "--config", "D"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before anything is written
    _, err = proc.communicate(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err.decode()
    assert proc.returncode == 141


def test_version_is_the_installed_distributions(capsys):
    import importlib.metadata

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"cmrobot {importlib.metadata.version('cmrobot')}"


def test_params_lists_every_parameter_with_value_unit_and_range(capsys):
    from cmrobot.rigid.params import PARAMETERS, resolve_params

    assert main(["params", "--json", "--set", "motor3_mass_kg=12.5"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == list(PARAMETERS)
    expected = resolve_params({"motor3_mass_kg": 12.5})
    suffix_unit = {"_m": "m", "_kg": "kg", "_deg": "deg", "_pa": "Pa", "_kgm3": "kg/m^3", "_nm_per_rad": "N m/rad",
                   "_kgm2": "kg m^2", "_nm": "N m", "_rad_s": "rad/s", "_rad_s2": "rad/s^2", "_rad_s3": "rad/s^3"}
    for row in rows:
        assert row["value"] == expected[row["name"]] and row["lower"] <= row["value"] <= row["upper"]
        unit = next((u for s, u in sorted(suffix_unit.items(), key=lambda kv: -len(kv[0])) if row["name"].endswith(s)), "1")
        assert row["unit"] == unit, row
        assert row["description"]


@pytest.mark.parametrize("value", ["1e300", "-1e300", "inf"])
def test_extreme_parameter_values_are_refused_before_they_overflow(value, capsys):
    assert main(["params", "--set", f"big_arm_length_m={value}"]) == 2
    assert "big_arm_length_m" in capsys.readouterr().err


# -- every command that writes files says what it wrote ----------------------------------------
# On standard error, like the progress and warnings, so that standard output stays the
# command's result (a table or --json); one line per file, or per folder naming its files.

def _track_csv(path) -> str:
    """A 1 s marker track at 500 Hz: rest, then a decaying 10 Hz oscillation of 5 px."""
    t = np.arange(500) * 0.002
    x = np.where(t < 0.2, 0.0, 5.0 * np.exp(-3.0 * (t - 0.2)) * np.sin(2 * np.pi * 10.0 * (t - 0.2)))
    path.write_text("t_s,x_px,y_px\n" + "".join(f"{float(a)!r},{100 + float(b)!r},200.0\n" for a, b in zip(t, x)))
    return str(path)


POSE = ["--config", "D", "--theta", "0,10,40,0", "--host"]
WRITERS = {
    "urdf": lambda d: ["urdf", "--config", "B", "-o", str(d / "b.urdf")],
    "schematic": lambda d: ["schematic", *POSE, "-o", str(d / "d.png")],
    "view --static": lambda d: ["view", *POSE, "--static", str(d / "d.html")],
    "frame": lambda d: ["frame", *POSE, "-o", str(d / "frame.json")],
    "modes --static": lambda d: ["modes", *POSE, "--n", "3", "--static", str(d / "mode.html"), "--json"],
    "models": lambda d: ["models", "--config", "A,B", "--out", str(d / "models")],
    "vibration": lambda d: ["vibration", *POSE, "--t-end-s", "0.1", "--out", str(d / "vib"), "--json"],
    "inertia-map": lambda d: ["inertia-map", "--config", "A", "--grid", "2", "--quiet", "--out", str(d / "maps")],
    "dynamics-map": lambda d: ["dynamics-map", "--config", "A", "--grid", "2", "--n-modes", "4", "--quiet", "--json",
                               "--out", str(d / "dyn")],
    "measure": lambda d: ["measure", _track_csv(d / "track.csv"), "--mm-per-px", "0.1", "--no-model", "--json",
                          "--out", str(d / "measured")],
}


@pytest.mark.parametrize("name", WRITERS)
def test_a_command_that_writes_files_says_what_it_wrote(name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = WRITERS[name](tmp_path)  # (measure's track is written here)
    before = set(tmp_path.iterdir())
    assert main(argv) == 0
    captured = capsys.readouterr()
    if "--json" in argv:
        json.loads(captured.out)  # the report's line is not on standard output
    lines = [line for line in captured.err.splitlines() if line.startswith("wrote ")]
    assert len(lines) == 1, captured.err
    line = lines[0][len("wrote "):]
    made = set(tmp_path.iterdir()) - before
    assert len(made) == 1, made  # one file or one folder
    target = made.pop()
    if target.is_dir():
        folder, _, listed = line.partition("/: ")
        assert folder == str(target)
        names = [entry.split(" (")[0].rstrip("/") for entry in listed.split(", ")]
        assert sorted(names) == sorted(p.name for p in target.iterdir())  # every file named, none invented
    else:
        assert line.split(": ")[0] == str(target) and target.stat().st_size > 0
