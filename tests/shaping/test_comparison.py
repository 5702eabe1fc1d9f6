"""The shapers compared on a (two-box) pallet cycle, and the `cmrobot shaping` command."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml

from cmrobot.shaping.schedule import CACHE_ENV

TWO_BOXES = {"rows": 1, "columns": 2, "layers": 1}


def _two_boxes() -> dict:
    from cmrobot.motion.pattern import SHIPPED_PATTERNS

    with open(SHIPPED_PATTERNS["pallet_4x3x4"]) as handle:
        return {**yaml.safe_load(handle), **TWO_BOXES}


@pytest.fixture(scope="module")
def pattern():
    from cmrobot.motion.pattern import pattern_from_dict

    return pattern_from_dict(_two_boxes())


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One cache folder for the module: the command reads the maps the comparison computed."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def comparison(pattern, cache):
    from cmrobot.shaping.comparison import compare_config

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(cache))
        return compare_config("A", pattern, payloads_kg=(0.0, 20.0), grid=3, boxes="all", rate_hz=250.0, n_modes=12)


def test_unshaped_strategy_is_the_cycle_of_cmrobot_motion(comparison, pattern):
    """Legs, dwells and durations against pallet_cycle (cmrobot.motion.cycle, its own code)."""
    from cmrobot.motion.cycle import pallet_cycle

    cycle = pallet_cycle("A", pattern, payload_kg=20.0, residual_legs="lower", rate_hz=250.0, n_modes=12, progress=False)
    lower = [r for r in comparison.legs if r.strategy == "unshaped" and r.leg == "lower"]
    assert [r.box for r in lower] == [m.box for m in cycle.moves if m.leg == "lower"]
    # the same legs: box time without the wait is the cycle's. The cycle finds its waypoints by
    # continuation (Broyden) and the comparison by its own IK, both to 1e-9 m on legs of ~0.1 m:
    # their time-optimal durations agree to that relative precision, 1e-8
    without = comparison.box_time_s["unshaped"] - np.mean([r.settle_s for r in lower])
    assert without == pytest.approx(float((cycle.box_time_s - cycle.wait_s).mean()), rel=1e-8)
    # the same residual: peak after the lower leg (uniform grid vs the planner's last step: ~1 %)
    peaks = [m.peak_residual_m for m in cycle.moves if m.leg == "lower"]
    np.testing.assert_allclose([r.peak_residual_m for r in lower], peaks, rtol=0.03)
    # the settling rule on the record is within the cycle's envelope bound
    assert all(r.settle_s <= m.settle_s + 1e-9 for r, m in zip(lower, [m for m in cycle.moves if m.leg == "lower"]))


def test_box_time_adds_the_delays_and_the_waits(comparison):
    base = comparison.box_time_s["unshaped"] - comparison.summary("unshaped")["loaded_mean_settle_s"]
    for strategy in comparison.box_time_s:
        d = comparison.summary(strategy)
        assert d["box_time_s"] == pytest.approx(base + d["delay_per_box_s"] + d["loaded_mean_settle_s"], rel=1e-12)
        assert d["cycles_per_hour"] == pytest.approx(3600.0 / d["box_time_s"], rel=1e-12)
    # every leg's delay is its shaper's duration rounded up to the step
    for r in comparison.legs:
        assert r.delay_s == pytest.approx(np.ceil(r.shaper["duration_s"] * 250.0 - 1e-9) / 250.0, abs=1e-12)


def test_scheduled_shaper_meets_the_bars_on_a(comparison):
    unshaped, scheduled = comparison.summary("unshaped"), comparison.summary("scheduled_zv")
    assert unshaped["loaded_mean_settle_s"] - scheduled["loaded_mean_settle_s"] >= 1.0  # the bar
    assert scheduled["loaded_peak_residual_m"] <= 0.05 * unshaped["loaded_peak_residual_m"]
    # the fixed shaper, tuned empty, is off under the box: it misses the bar the scheduled one meets
    # (its closed form at A's 20 kg mode, 0.69 x its design frequency: V ~ 0.47 on one leg)
    assert comparison.summary("fixed_zv")["loaded_peak_residual_m"] > 0.05 * unshaped["loaded_peak_residual_m"]


def test_the_robust_shaper_reports_its_residual_between_its_design_points_too(comparison):
    """The minimax covers the pattern's poses x payloads: two clusters of frequencies (empty,
    20 kg), not the band between them. Its record (and the report) said "over f_min-f_max Hz:
    worst V 0.18 %" (D) while V reaches ~7 % at 13-14 Hz, where a 10 kg box's mode is; found
    by recomputing V of the reported impulses. Checked here against V written out
    (Singer-Seering: |sum A_i exp(-zeta w (t_N - t_i)) exp(i w_d t_i)|) on a grid of its own
    (the same formula; 1e-3 relative: the record's 401 points and these 2001 differ by the grid
    only, and V is smooth on the 1 / duration scale, 0.5 % of the band at 401 points)."""
    robust = comparison.robust
    t, a = np.asarray(robust["times_s"]), np.asarray(robust["amplitudes"])
    f = np.linspace(*robust["frequency_range_hz"], 2001)
    w, zeta = 2 * np.pi * f, comparison.mode_map.damping_ratio(f)
    v = np.abs((a * np.exp(-np.outer(zeta * w, t[-1] - t)) * np.exp(1j * np.outer(w * np.sqrt(1 - zeta**2), t))).sum(axis=1))
    assert robust["worst_v_between"] == pytest.approx(v.max(), rel=1e-3)
    assert robust["worst_v_between_hz"] == pytest.approx(f[np.argmax(v)], rel=0.01)
    assert robust["worst_v_between"] > robust["worst_v"]  # between the clusters it is not minimax
    assert robust["worst_v_between"] >= v.max() * (1 - 1e-3) and v.max() > 2 * robust["worst_v"]


def test_schedule_check_on_the_finer_grid(comparison, pattern, monkeypatch, tmp_path):
    from cmrobot.shaping import residual_vibration, zv
    from cmrobot.shaping.comparison import schedule_check

    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    check = schedule_check(comparison.mode_map, kind="zv", box_m=tuple(pattern.box_m.tolist()))
    assert check.residual.shape == (2, 5, 5)
    # at the coarse nodes (every other fine node) the map is exact: V of a ZV at its own mode is 0
    assert check.residual[:, ::2, ::2].max() < 1e-9
    assert check.worst <= 0.05  # the bar at every point of the workspace x payloads
    # a ZV lasts half the damped period of the mode it cancels
    np.testing.assert_allclose(check.delay_ratio, 0.5, rtol=0.05)
    f = comparison.mode_map.in_plane_hz[1, 1, 1]
    assert residual_vibration(zv(f, damping_ratio=float(comparison.mode_map.damping_ratio(f))), f,
                              float(comparison.mode_map.damping_ratio(f))) < 1e-12


def test_cli_writes_the_report(comparison, cache, tmp_path, monkeypatch, capsys):
    from cmrobot.cli.main import main

    monkeypatch.setenv(CACHE_ENV, str(cache))
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(_two_boxes()))
    out = tmp_path / "report"
    assert main(["shaping", "--config", "A", "--pattern", str(path), "--payload-kg", "0,20", "--out", str(out), "--grid", "3",
                 "--rate-hz", "250", "--modes", "12", "--no-check"]) == 0
    assert {p.name for p in out.iterdir()} == {"report.md", "report.html", "report.json", "legs.csv", "figures"}
    assert {p.name for p in (out / "figures").iterdir()} == {"sensitivity.png", "fixed_residual_map.png", "cycles_per_hour.png"}
    doc = json.loads((out / "report.json").read_text())
    assert doc["kind"] == "shaping" and set(doc["configs"]) == {"A"}
    rows = list(csv.DictReader((out / "legs.csv").open()))
    assert len(rows) == 8 * 3  # 8 strategies x (2 lower legs + 1 approach)
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "scheduled ZV" in html
    assert "of the unshaped residual at 20 kg (the payload change)" in (out / "report.md").read_text()
    assert "between them, where it is not designed for (e.g. an intermediate payload), up to" in (out / "report.md").read_text()
    capsys.readouterr()
    assert main(["shaping", "--config", "A", "--pattern", str(path), "--payload-kg", "0,x", "--out", str(tmp_path / "r2")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--payload-kg" in err and not (tmp_path / "r2").exists()
