"""Response figures and the metrics table: the drawn data and printed numbers are the results'."""

from __future__ import annotations

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from cmrobot.dynamics.vibration import Excitation, simulate_vibration  # noqa: E402
from cmrobot.viz import vibration_plots as vp  # noqa: E402
from cmrobot.viz.files import save_figure  # noqa: E402

CONFIGS = ("A", "D")


@pytest.fixture(scope="module")
def results(robot_pose):
    out = []
    for config in CONFIGS:
        robot, pose = robot_pose(config)
        out.append(simulate_vibration(robot, pose, t_end_s=0.3, dt_s=2e-4, extend_record=False))  # 0.3 s: not settled
    return out


@pytest.fixture(autouse=True)
def no_show(monkeypatch):
    """Fail if anything calls plt.show() / Figure.show(); close the figures afterwards."""

    def refuse(*args, **kwargs):
        raise AssertionError("show() must not be called")

    monkeypatch.setattr(plt, "show", refuse)
    monkeypatch.setattr(matplotlib.figure.Figure, "show", refuse)
    yield
    plt.close("all")


def _line(ax, label):
    found = [line for line in ax.get_lines() if line.get_label() == label]
    assert len(found) == 1, f"{len(found)} lines labelled {label!r}"
    return found[0]


def test_plot_responses_draws_the_results_in_mm(results, tmp_path):
    fig = vp.plot_responses(results)
    assert isinstance(fig, matplotlib.figure.Figure)
    ax_y, ax_z = fig.axes[:2]
    for ax, axis in ((ax_y, "y"), (ax_z, "z")):
        for result in results:
            line = _line(ax, result.config)
            np.testing.assert_array_equal(line.get_xdata(), result.t_s)
            np.testing.assert_allclose(line.get_ydata(), getattr(result, f"{axis}_m") * 1e3, rtol=1e-12)
        load_end = _line(ax, vp.LOAD_END_LABEL)
        t_end = results[0].metrics["z"].window_start_s
        assert t_end == pytest.approx(results[0].excitation.duration_s)
        np.testing.assert_allclose(load_end.get_xdata(), [t_end, t_end])
        assert ax.get_ylabel() == f"{axis.upper()} displacement [mm]"
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert legend == [*CONFIGS, vp.LOAD_END_LABEL]
    assert ax_z.get_xlabel() == "time [s]"
    # two different responses are overlaid, not one drawn twice
    a, d = (np.abs(r.z_m).max() for r in results)
    assert a != d
    # given axes and a mapping: the figure of those axes, labels from the keys
    fig2, axes = plt.subplots(1, 2)
    assert vp.plot_responses({"host": results[0]}, axes=axes, title=False) is fig2
    np.testing.assert_allclose(_line(axes[1], "host").get_ydata(), results[0].z_m * 1e3)
    assert axes[0].get_xlabel() == axes[1].get_xlabel() == "time [s]"  # not shared: both labelled
    path = save_figure(fig, tmp_path / "responses.png")
    assert path.stat().st_size > 10_000
    with pytest.raises(ValueError):
        vp.plot_responses([])
    # three panels when asked: X first
    fig3 = vp.plot_responses(results, directions=("x", "y", "z"))
    np.testing.assert_allclose(_line(fig3.axes[0], "D").get_ydata(), results[1].x_m * 1e3, rtol=1e-12)
    assert fig3.axes[0].get_ylabel() == "X displacement [mm]"
    with pytest.raises(ValueError, match="directions"):
        vp.plot_responses(results, directions=("w",))


def test_plot_reference_fit(results):
    r = results[1]
    rng = np.random.default_rng(1)
    ref_y = r.y_m + 2e-6 * rng.standard_normal(r.t_s.size)
    ref_z = 1.1 * r.z_m
    fig = vp.plot_reference_fit(r.t_s, ref_y, ref_z, r.y_m, r.z_m)
    ax_y, ax_z = fig.axes[:2]
    for ax, ref, fit, axis in ((ax_y, ref_y, r.y_m, "Y"), (ax_z, ref_z, r.z_m, "Z")):
        np.testing.assert_allclose(_line(ax, "measured").get_ydata(), ref * 1e3)
        np.testing.assert_allclose(_line(ax, "fitted model").get_ydata(), fit * 1e3)
        np.testing.assert_array_equal(_line(ax, "fitted model").get_xdata(), r.t_s)
        assert ax.get_ylabel() == f"{axis} displacement [mm]"
        rms_mm = np.sqrt(np.mean((fit - ref) ** 2)) * 1e3
        shown = float(re.search(r"RMS difference ([0-9.e+-]+) mm", ax.get_title()).group(1))
        assert shown == pytest.approx(rms_mm, rel=5e-3)
    assert ax_z.get_xlabel() == "time [s]"
    with pytest.raises(ValueError, match="samples"):
        vp.plot_reference_fit(r.t_s, ref_y[:-1], ref_z, r.y_m, r.z_m)


def _cells(row: str) -> list[str]:
    """Cells of a Markdown table row (escaped pipes \\| stay inside a cell)."""
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", row.strip())[1:-1]]


def _number(cell: str) -> float:
    return float(re.match(r"[-+0-9.eE]+", cell).group(0))


def test_metrics_table_matches_the_metrics(results, robot_pose):
    # a third result that settles within its record: a release with strong damping
    robot, pose = robot_pose("D")
    from cmrobot import fem

    settled = simulate_vibration(robot, pose, excitation=Excitation(kind="release"), t_end_s=0.4, dt_s=2e-4,
                                 damping=fem.RayleighDamping.from_ratios(5.0, 0.15, 60.0, 0.15))
    assert settled.metrics["z"].settled
    table = vp.metrics_table_markdown({"A": results[0], "D": results[1], "D released": settled})
    lines = table.strip().splitlines()
    header = _cells(lines[0])
    assert header == ["configuration", "max |X| [mm]", "max |Y| [mm]", "max |Z| [mm]", "Y period [s]", "Z period [s]",
                      "Z attenuation time [s]", "Z damping ratio", "first matched mode [Hz]"]
    assert set(lines[1].replace("|", "").replace(":", "")) == {"-"}
    rows = {cells[0]: dict(zip(header, cells)) for cells in map(_cells, lines[2:5])}
    assert list(rows) == ["A", "D", "D released"]
    for label, result in (("A", results[0]), ("D", results[1]), ("D released", settled)):
        row, mx, my, mz = rows[label], result.metrics["x"], result.metrics["y"], result.metrics["z"]
        assert _number(row["max |X| [mm]"]) == pytest.approx(mx.max_amplitude_m * 1e3, abs=5e-4)
        assert _number(row["max |Y| [mm]"]) == pytest.approx(my.max_amplitude_m * 1e3, abs=5e-4)
        assert _number(row["max |Z| [mm]"]) == pytest.approx(mz.max_amplitude_m * 1e3, abs=5e-4)
        assert _number(row["Y period [s]"]) == pytest.approx(my.dominant_period_s, abs=5e-4)
        assert _number(row["Z period [s]"]) == pytest.approx(mz.dominant_period_s, abs=5e-4)
        if mz.settled:
            assert _number(row["Z attenuation time [s]"]) == pytest.approx(mz.attenuation_time_s, abs=5e-4)
        else:
            assert row["Z attenuation time [s]"] == "not settled"
        assert _number(row["Z damping ratio"]) == pytest.approx(mz.damping_ratio, abs=5e-5)
        matched = [(m.matched_mode_frequency_hz, m.matched_mode) for m in (my, mz) if m.matched_mode_frequency_hz is not None]
        freq, mode = min(matched)
        assert _number(row["first matched mode [Hz]"]) == pytest.approx(freq, abs=5e-3)
        assert row["first matched mode [Hz]"].endswith(f"(mode {mode + 1})")
        assert freq == pytest.approx(result.frequencies_hz[mode])
    assert rows["A"]["Z attenuation time [s]"] == "not settled"  # 0.3 s with 2 % damping
    assert lines[-1] == "Attenuation threshold: 5 % of the maximum amplitude in the window, measured after the load ends (t = 0, 0.01 s)."
    # a sequence is labelled by config
    assert _cells(vp.metrics_table_markdown(results).splitlines()[2])[0] == "A"


def test_responses_show_a_readable_window_the_load_and_the_whole_record(results, robot_pose):
    """The detail panels show the load and the first periods (not the whole record); the
    load is a shaded span of its duration; the envelope panels hold every response's peak
    |x| per dominant period over the whole record and mark where a settled one settles."""
    from cmrobot import fem

    robot, pose = robot_pose("D")
    settled = simulate_vibration(robot, pose, excitation=Excitation(kind="rectangular"), t_end_s=1.2, dt_s=2e-4,
                                 damping=fem.RayleighDamping.from_ratios(5.0, 0.06, 60.0, 0.06))
    assert settled.metrics["z"].settled
    fig = vp.plot_responses({"A": results[0], "D": settled})
    detail_y, detail_z, whole_y, whole_z = fig.axes[:4]
    periods = [m.dominant_period_s for r in (results[0], settled) for m in r.metrics.values() if np.isfinite(m.dominant_period_s)]
    t_load = settled.excitation.duration_s
    expected_end = min(settled.t_s[-1], t_load + vp.DETAIL_PERIODS * max(periods))
    for ax in (detail_y, detail_z):
        assert ax.get_xlim() == pytest.approx((0.0, expected_end), abs=1e-12)
        assert ax.get_xlim()[1] < 0.5 * settled.t_s[-1]  # a window, not the 1.2 s record
        (span,) = [p for p in ax.patches if p.get_gid() == "load"]
        xs = [span.get_x(), span.get_x() + span.get_width()]  # axvspan: x in data coordinates [s]
        np.testing.assert_allclose([min(xs), max(xs)], [0.0, t_load], atol=1e-12)
        assert "-50 N, 10 ms" in " ".join(t.get_text() for t in ax.texts)
    for ax, axis in ((whole_y, "y"), (whole_z, "z")):
        assert ax.get_xlim()[1] == pytest.approx(settled.t_s[-1])
        for label, result in (("A", results[0]), ("D", settled)):
            (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"envelope:{label}"]
            np.testing.assert_allclose(line.get_ydata().max(), np.abs(getattr(result, f"{axis}_m")).max() * 1e3, rtol=1e-12)
            assert np.all(np.diff(line.get_xdata()) > 0)
        (mark,) = [ln for ln in ax.get_lines() if ln.get_gid() == "settled:D"]
        metric = settled.metrics[axis]
        if metric.settled:
            np.testing.assert_allclose(mark.get_xdata(), [metric.window_start_s + metric.attenuation_time_s], rtol=1e-12)
        assert not [ln for ln in ax.get_lines() if ln.get_gid() == "settled:A"]  # A (0.3 s, 2 %) has not settled
    # an explicit window
    fig2 = vp.plot_responses(results, detail_s=0.1)
    assert fig2.axes[0].get_xlim() == pytest.approx((0.0, 0.1))
    with pytest.raises(ValueError, match="detail_s"):
        vp.plot_responses(results, detail_s=-1.0)


@pytest.mark.parametrize("directions", [("y", "z"), ("x", "y", "z")])
def test_the_response_figure_is_laid_out_once_and_nothing_overlaps_or_leaves_the_canvas(results, directions, check_layout):
    """Fixed margins (no layout engine measuring every label again at each save); drawn,
    every panel (ticks, labels, title and legend included) and the figure's title lie inside
    the canvas, none over another."""
    fig = vp.plot_responses(results, directions=directions)
    check_layout(fig)
