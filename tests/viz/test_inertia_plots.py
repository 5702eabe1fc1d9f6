"""The inertia figures say what grid they show and keep their labels readable."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from cmrobot.viz import plot_comparison  # noqa: E402


def _comparison():
    configs = {}
    for k, config in enumerate("ABCD"):
        jx = {"mean": 85.0 - 3 * k, "max": 98.0 - 4 * k, "min": 67.0 - k}
        jz = {"mean": 28.0 - 4 * k, "max": 32.0 - 4 * k, "min": 16.0 - 2 * k}
        change = {q: {s: 0.0 if config == "A" else -5.0 * k for s in ("mean", "max", "min")} for q in ("Jx", "Jz")}
        configs[config] = {"Jx": jx, "Jz": jz, "change_percent": change}
    return {"baseline": "A", "configs": configs}


def test_the_legend_of_the_comparison_hides_no_bar_and_no_label():
    fig = plot_comparison(_comparison())
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend().get_window_extent(renderer)
        for artist in list(ax.patches) + list(ax.texts):
            box = artist.get_window_extent(renderer)
            assert not legend.overlaps(box), (ax.get_title(), artist)


def test_motor_angle_maps_are_not_labelled_as_host_grids(robot_pose):
    from cmrobot.inertia import inertia_map
    from cmrobot.viz import plot_inertia_map, plot_inertia_overview

    maps = {c: inertia_map(robot_pose(c)[0], 5, kind="motor") for c in "AD"}
    overview = plot_inertia_overview(maps)
    assert "motor-angle" in overview._suptitle.get_text() and "host" not in overview._suptitle.get_text()
    single = plot_inertia_map(maps["D"])
    assert "motor angles" in single._suptitle.get_text()


def _by_gid(ax, prefix):
    """{target name: artist} of the artists of ``ax`` whose gid starts with ``prefix``."""
    found = {}
    for artist in list(ax.get_lines()) + list(ax.collections):
        gid = artist.get_gid() or ""
        if gid.startswith(prefix):
            found[gid[len(prefix):]] = artist
    return found


def test_the_table5_figure_draws_the_papers_values_with_their_bands():
    from matplotlib.colors import to_rgba

    from cmrobot.paper import load_targets
    from cmrobot.viz.inertia_plots import PAPER_INCONSISTENT_LABEL, PAPER_LABEL

    targets = load_targets()
    comparison = _comparison()
    fig = plot_comparison(comparison)
    values_jx, values_jz, change_jx, change_jz = fig.axes[:4]
    panels = {("inertia_range", "Jx"): values_jx, ("inertia_range", "Jz"): values_jz,
              ("inertia_change", "Jx"): change_jx, ("inertia_change", "Jz"): change_jz}
    drawn = 0
    for (group, quantity), ax in panels.items():
        marks, bands = _by_gid(ax, "paper:"), _by_gid(ax, "paper-band:")
        expected = [t for t in targets.group(group) if t.quantity == quantity]
        assert sorted(marks) == sorted(t.name for t in expected)  # every published value of this panel, nothing else
        for target in expected:
            mark = marks[target.name]
            np.testing.assert_array_equal(mark.get_ydata(), [target.value])  # the published number as typed
            (segment,) = bands[target.name].get_segments()
            np.testing.assert_allclose(segment[:, 1], [target.value - target.half_width, target.value + target.half_width],
                                       rtol=1e-12)  # the band, exactly
            # on our bar of the same configuration and statistic
            x = mark.get_xdata()[0]
            (owner,) = [c for c in ax.containers if hasattr(c, "patches") and any(p.get_x() <= x <= p.get_x() + p.get_width() for p in c)]
            assert owner.get_label() == target.config
            assert round(x) == ("mean", "max", "min").index(target.statistic)
            face = to_rgba(mark.get_markerfacecolor())
            assert (face == to_rgba("white")) == (not target.consistent), target.name  # Table 5's Jx max: open
            drawn += 1
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert PAPER_LABEL in legend
        assert (PAPER_INCONSISTENT_LABEL in legend) == any(not t.consistent for t in expected)
    assert drawn == 16 + 6
    # ours without the paper: no paper marks at all
    plain = plot_comparison(comparison, paper=False)
    assert not any(_by_gid(ax, "paper") for ax in plain.axes)


def test_the_table5_changes_are_the_comparisons():
    comparison = _comparison()
    fig = plot_comparison(comparison, paper=False)
    change_jz = fig.axes[3]
    heights = sorted(round(p.get_height(), 12) for p in change_jz.patches)
    expected = sorted(round(comparison["configs"][c]["change_percent"]["Jz"][s], 12) for c in "BCD" for s in ("mean", "max", "min"))
    assert heights == expected
    texts = {t.get_text() for t in change_jz.texts}
    assert {f"{v:+.1f}%" for v in expected} <= texts


def test_a_comparison_of_one_configuration_draws_its_bars_and_no_change():
    """`inertia-map --config D` compares D with itself: the change panels stay empty (no
    legend with no entry: matplotlib refused ncol = 0)."""
    one = _comparison()
    one["configs"] = {"D": one["configs"]["D"]}
    one["baseline"] = "D"
    fig = plot_comparison(one)
    top, bottom = fig.axes[:2], fig.axes[2:]
    assert all(len(ax.patches) == 3 for ax in top)  # mean, max, min of D
    assert all(ax.get_legend() is None and not ax.patches for ax in bottom)


def test_the_map_figure_is_laid_out_once_and_nothing_overlaps_or_leaves_the_canvas(check_layout):
    """Fixed margins (no layout engine measuring every label again at each save); drawn,
    the two panels, their colour bars and the title lie inside the canvas, none over another."""
    import cmrobot
    from cmrobot.inertia import inertia_map
    from cmrobot.viz import plot_inertia_map

    fig = plot_inertia_map(inertia_map(cmrobot.load("D"), 5, progress=False))
    check_layout(fig)
