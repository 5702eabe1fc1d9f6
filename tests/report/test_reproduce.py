"""`cmrobot reproduce`: every published target gets a row whose number is recomputed here
by another path, verdicts follow the bands, and the report files say the same."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import cmrobot
from cmrobot.cli import main
from cmrobot.inertia.composite import composite_inertia
from cmrobot.paper import load_targets
from cmrobot.report import reproduce
from cmrobot.report.reproduction import STANDARD_POSE_HOST_DEG, VERDICTS

GRID = 21


@pytest.fixture(scope="module")
def rep():
    return reproduce(grid=GRID, progress=False)


def test_every_published_target_has_one_row(rep):
    assert [r.target.name for r in rep.rows] == [t.name for t in load_targets().targets]


def test_inertia_rows_are_the_composite_inertia_at_the_extreme_poses(rep):
    """Each range end equals composite_inertia at the pose the map found it (single-pose
    path, not the map's vectorised one): closure to 1e-10 m -> 1e-9 relative."""
    for row in (r for r in rep.rows if r.target.group == "inertia_range"):
        t = row.target
        stats = rep.maps[t.config].stats(t.quantity)
        theta2, theta3 = stats.argmin_host_deg if t.statistic == "min" else stats.argmax_host_deg
        robot = cmrobot.load(t.config)
        value = composite_inertia(robot, theta_rad=np.radians([0.0, theta2, theta3, 0.0]), host=True)
        np.testing.assert_allclose(row.model, getattr(value, f"{t.quantity}_kgm2"), rtol=1e-9)


def test_table5_rows_are_the_changes_of_the_map_statistics(rep):
    for row in (r for r in rep.rows if r.target.group == "inertia_change"):
        t = row.target
        def stat(config, t=t):
            values = getattr(rep.maps[config], f"{t.quantity}_kgm2")[rep.maps[config].grid.inside]
            return {"mean": np.mean, "max": np.max, "min": np.min}[t.statistic](values)
        np.testing.assert_allclose(row.model, 100 * (stat(t.config) / stat(t.baseline) - 1), rtol=1e-12)


def test_verdicts_follow_the_bands(rep):
    for row in rep.rows:
        t = row.target
        if t.band is None:
            assert row.verdict == VERDICTS[4]
        elif t.inconsistency:
            assert row.verdict == VERDICTS[2]
        elif t.limit:
            assert row.verdict == VERDICTS[3]
        else:
            inside = abs(row.model - t.value) <= t.band.half_width(t.value)
            assert row.verdict == (VERDICTS[0] if inside else VERDICTS[1]), t.name


def test_vibration_rows_and_claims_are_the_responses(rep):
    d = rep.vibration["D"].metrics
    for row in (r for r in rep.rows if r.target.group == "residual_vibration"):
        axis = "y" if row.target.quantity == "max_abs_y" else "z"
        np.testing.assert_allclose(row.model, 1e3 * d[axis].max_amplitude_m, rtol=1e-12)
        # the peak is the largest |displacement| of the recorded response
        trace = getattr(rep.vibration["D"], f"{axis}_m")
        np.testing.assert_allclose(row.model, 1e3 * np.abs(trace).max(), rtol=1e-6)
    claims = {c.name: c for c in rep.claims}
    assert claims["vibration.Y_below_Z"].holds == all(
        r.metrics["y"].max_amplitude_m < r.metrics["z"].max_amplitude_m for r in rep.vibration.values())
    ratio = next(r for r in rep.rows if r.target.group == "frequency_ratio")
    np.testing.assert_allclose(ratio.model, 100 * rep.first_in_plane_hz["D"] / rep.first_in_plane_hz["A"], rtol=1e-12)


def test_the_inconsistency_is_recomputed_from_the_papers_numbers(rep):
    text = dict((n, m) for n, _, m in rep.inconsistencies)["table5_jx_max"]
    assert "71.07" in text and "-13.33" in text  # 90 x (1 - 0.2103); 78 / 90 - 1


def test_the_layout_limit_is_measured_on_the_maps(rep):
    text = dict((n, m) for n, _, m in rep.limits)["c_jz_above_b"]
    low = float(re.search(r"min ([+-][0-9.]+)", text).group(1))
    diff = rep.maps["C"].Jz_kgm2 - rep.maps["B"].Jz_kgm2
    np.testing.assert_allclose(low, np.nanmin(diff[rep.maps["C"].grid.inside]), atol=5e-4)  # printed to 3 decimals
    assert low > 0


def test_cli_writes_a_self_contained_report(tmp_path):
    out = tmp_path / "rep"
    assert main(["reproduce", "--grid", str(GRID), "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["figures", "report.html", "report.json", "report.md"]
    html = (out / "report.html").read_text()
    assert not re.search(r"""(src|href)=['"](https?:|//|file:)""", html)  # nothing fetched: works offline
    assert html.count("data:image/png;base64,") == len(list((out / "figures").iterdir())) == 7
    doc = json.loads((out / "report.json").read_text())
    names = [t.name for t in load_targets().targets]
    assert [row["name"] for row in doc["targets"]] == names
    md = (out / "report.md").read_text()
    for row in doc["targets"]:
        assert row["name"] in md and row["name"] in html
    assert doc["settings"]["pose_host_deg"] == list(STANDARD_POSE_HOST_DEG)


def test_the_papers_calibration_procedure_is_recomputed(rep):
    """D calibrated to Table 6 by fIy, then applied: each number recomputed by simulate_vibration."""
    from cmrobot.dynamics.vibration import simulate_vibration

    c = rep.calibration
    host = np.radians(STANDARD_POSE_HOST_DEG)
    robot = cmrobot.load("D")
    check = simulate_vibration(robot, robot.solve(host, host=True), t_end_s=6.0, factors={c.parameter: c.value})
    # the calibration's window may be shorter; its peaks lie in the first periods (causal)
    np.testing.assert_allclose(c.achieved_mm, [1e3 * check.metrics["y"].max_amplitude_m, 1e3 * check.metrics["z"].max_amplitude_m],
                               rtol=1e-6)
    np.testing.assert_allclose(c.misses, [(a - t) / c.targets_mm[2] for a, t in zip(c.achieved_mm, c.targets_mm[:2])], rtol=1e-9)
    # the same call on a pose closed from another start: closure to 1e-10 m moves the peak by ~1e-10
    np.testing.assert_allclose(c.applied["D"][0], 1e3 * check.metrics["z"].max_amplitude_m, rtol=1e-9)
    assert abs(c.misses[1]) <= 2.0  # one parameter sets the overall size: Z is met
