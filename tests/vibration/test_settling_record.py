"""simulate_vibration / cmrobot vibration extend the record until the response settles
(fem.settling_time's rule), take an absolute tolerance beside the relative one, and say
"not settled within the record" with the record and residual when the cap is reached.

The checks read the written time series (the CSVs) or the returned histories, never the
metric that produced the number under test."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import cmrobot
from cmrobot.cli.main import main
from cmrobot.dynamics.vibration import simulate_vibration

HOST = np.radians([0.0, 10.0, 40.0, 0.0])
LOAD_END_S = 0.01  # the default pulse: 10 ms


def _stays_within(t, x, start_s, settle_s, threshold, period_s):
    """|x| stays within ``threshold`` from ``settle_s`` after ``start_s`` to the end, which is at least one period later."""
    after = t >= start_s + settle_s + 1e-12
    return bool(np.abs(x[after]).max() <= threshold) and t[-1] - (start_s + settle_s) >= period_s


def test_vibration_cli_settles_every_configuration_in_its_written_series(tmp_path, capsys):
    """The issue's bar: `cmrobot vibration --config all --theta 0,10,40,0 --host` reports, for
    every configuration, either "not settled within the record" or a settling time after which
    the written series stays within the tolerance for at least one period. With the default
    2 s start the old rule said A settled at 1.988 s with 21 % of the peak still in its last
    0.1 s; the record now grows until it settles (A at ~3.7 s)."""
    out = tmp_path / "vib"
    assert main(["vibration", "--config", "all", "--theta", "0,10,40,0", "--host", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["settling"]["extend_record"] and doc["settling"]["max_record_s"] == 30.0
    for config in "ABCD":
        rows = np.loadtxt(out / f"response_{config}.csv", delimiter=",", skiprows=1)
        entry = doc["configs"][config]
        assert entry["record_s"] == pytest.approx(rows[-1, 0], abs=1e-9)  # the record the CSV holds
        for k, axis in ((2, "y"), (3, "z")):
            m = entry["metrics"][axis]
            assert m["settled"], (config, axis)  # 2 % damping settles well inside the 30 s cap
            # the written series, not the metric: within the threshold from the settling time on,
            # for at least one (in fact two) dominant periods
            assert _stays_within(rows[:, 0], rows[:, k], m["window_start_s"], m["attenuation_time_s"], m["threshold_m"],
                                 m["dominant_period_s"]), (config, axis)
            # and not before: one sample earlier the series is outside the threshold (the time is
            # the crossing, interpolated within a sample)
            before = rows[:, 0] <= m["window_start_s"] + m["attenuation_time_s"]
            assert abs(rows[np.flatnonzero(before)[-1], k]) > m["threshold_m"], (config, axis)
        assert entry["settled"] and entry["record_s"] > 2.0  # 2 s was too short for every one of them
    assert "Z settled" in err


def test_a_fixed_2s_record_is_not_settled_and_says_why(robots):
    """The issue's example, A at host 0,10,40,0 over the old default 2 s: not settled, with the
    record and a residual that the written series shows (max |z| over its last period)."""
    robot = robots["A"]
    result = simulate_vibration(robot, robot.solve(HOST, host=True), extend_record=False)
    z = result.metrics["z"]
    assert not z.settled and math.isnan(z.attenuation_time_s) and result.t_end_s == 2.0
    last = result.t_s >= result.t_s[-1] - z.dominant_period_s
    np.testing.assert_allclose(z.residual_amplitude_m, np.abs(result.z_m[last]).max(), rtol=1e-12)  # the same samples
    assert z.residual_amplitude_m > 2 * z.threshold_m  # ~0.09 mm against a 5 % threshold of ~0.04 mm
    assert not result.settled


def test_absolute_tolerance_and_cap(robots):
    """settle_tolerance_m: an absolute threshold [m] for every axis; a cap below the settling
    time gives "not settled within the record" at the cap."""
    robot = robots["D"]
    pose = robot.solve(HOST, host=True)
    result = simulate_vibration(robot, pose, settle_tolerance_m=1e-4, dt_s=2e-4)
    z = result.metrics["z"]
    assert z.threshold_kind == "absolute" and z.threshold_m == 1e-4 and z.threshold_ratio is None
    assert z.settled and result.settle_tolerance_m == 1e-4
    assert _stays_within(result.t_s, result.z_m, z.window_start_s, z.attenuation_time_s, 1e-4, z.dominant_period_s)
    capped = simulate_vibration(robot, pose, t_end_s=0.5, max_record_s=1.0, dt_s=2e-4)
    cz = capped.metrics["z"]
    assert not cz.settled and capped.t_end_s == pytest.approx(1.0, abs=2e-4)  # the cap, to a step
    assert capped.requested_t_end_s == 0.5 and capped.max_record_s == 1.0
    assert cz.residual_amplitude_m > cz.threshold_m


def test_extension_grows_geometrically_from_the_start(robots, monkeypatch):
    """The runs are bounded: each at least 1.5 x the last, so a 0.2 s start needs few runs."""
    from cmrobot import fem

    robot = robots["D"]
    pose = robot.solve(HOST, host=True)
    calls = []
    real = fem.simulate

    def counting(*args, **kwargs):
        calls.append(kwargs["duration_s"])
        return real(*args, **kwargs)

    monkeypatch.setattr(fem, "simulate", counting)
    result = simulate_vibration(robot, pose, t_end_s=0.2, dt_s=2e-4)
    assert result.settled and calls[0] == 0.2 and len(calls) <= 6
    assert all(b >= 1.5 * a - 1e-12 for a, b in zip(calls, calls[1:]))


def test_bad_record_and_tolerance_options_are_named(robots):
    robot = robots["D"]
    pose = robot.solve(HOST, host=True)
    with pytest.raises(cmrobot.InputError, match="settle_tolerance_m"):
        simulate_vibration(robot, pose, settle_tolerance_m=-1.0)
    with pytest.raises(cmrobot.InputError, match="max_record_s"):
        simulate_vibration(robot, pose, max_record_s=float("nan"))
    with pytest.raises(cmrobot.InputError, match="max_record_s = 30 s"):  # 3e7 steps: refused before any run
        simulate_vibration(robot, pose, dt_s=1e-6)
    with pytest.raises(cmrobot.InputError, match="threshold_ratio"):
        simulate_vibration(robot, pose, threshold_ratio=1.5)
    with pytest.raises(cmrobot.InputError, match="extend_record"):
        simulate_vibration(robot, pose, extend_record="yes")


def test_cli_settle_tolerance_and_fixed_record(tmp_path, capsys):
    out = tmp_path / "vib"
    assert main(["vibration", "--config", "D", "--theta", "0,10,40,0", "--host", "--settle-tolerance-mm", "0.1", "--dt-s", "2e-4",
                 "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    z = doc["configs"]["D"]["metrics"]["z"]
    assert z["threshold_kind"] == "absolute" and z["threshold_m"] == pytest.approx(1e-4, rel=1e-15)  # 0.1 mm in m
    assert doc["settling"]["settle_tolerance_m"] == pytest.approx(1e-4, rel=1e-15)
    rows = np.loadtxt(out / "response_D.csv", delimiter=",", skiprows=1)
    assert _stays_within(rows[:, 0], rows[:, 3], z["window_start_s"], z["attenuation_time_s"], 1e-4, z["dominant_period_s"])
    fixed = tmp_path / "fixed"
    assert main(["vibration", "--config", "D", "--t-end-s", "0.5", "--fixed-record", "--dt-s", "2e-4", "--out", str(fixed)]) == 0
    doc = json.loads((fixed / "metrics.json").read_text())
    assert doc["configs"]["D"]["record_s"] == 0.5 and doc["configs"]["D"]["metrics"]["z"]["settled"] is False
    assert "not settled within the record" in capsys.readouterr().err
    assert "Not settled within the record: D (0.5 s record" in (fixed / "metrics.md").read_text()
    for bad, name in ((["--settle-tolerance-mm", "-0.1"], "--settle-tolerance-mm"), (["--max-record-s", "0"], "--max-record-s"),
                      (["--threshold", "2"], "--threshold")):
        assert main(["vibration", "--config", "D", "--out", str(tmp_path / "bad"), *bad]) == 2
        assert name in capsys.readouterr().err and not (tmp_path / "bad").exists()
