"""Dynamics-map figures draw the map's own numbers, label their units and never show()."""

from __future__ import annotations

import dataclasses

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import cmrobot  # noqa: E402
from cmrobot import viz  # noqa: E402
from cmrobot.dynamics.maps import compare_dynamics_maps, dynamics_map  # noqa: E402


@pytest.fixture(scope="module")
def two_maps():
    return {c: dynamics_map(cmrobot.load(c), 3) for c in "AD"}


@pytest.fixture(autouse=True)
def no_show(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("show() must not be called")

    monkeypatch.setattr(plt, "show", refuse)
    yield
    plt.close("all")


def _levels(ax) -> np.ndarray:
    """Levels of the filled contours drawn in ``ax``."""
    return next(c for c in ax.get_children() if hasattr(c, "levels")).levels


def test_map_figure_has_every_quantity_with_its_unit(two_maps):
    dmap = two_maps["D"]
    fig = viz.plot_dynamics_map(dmap)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    for label in viz.dynamics_plots.QUANTITY_LABELS.values():
        assert any(label in t for t in titles), label
    panel = next(ax for ax in fig.axes if "max |Z|" in ax.get_title())
    levels = _levels(panel)  # the filled contours span the map's values
    shown_mm = 1e3 * dmap.max_z_m  # the figure shows the map's metres in mm, as labelled
    assert levels.min() <= np.nanmin(shown_mm) and levels.max() >= np.nanmax(shown_mm)
    assert levels.max() - levels.min() < 2.0 * (np.nanmax(shown_mm) - np.nanmin(shown_mm))  # in mm, not m


def test_overview_has_one_scale_per_panel(two_maps):
    """Each panel's colours span its own map (A's in-plane frequency varies by ~0.4 Hz around
    10.3 Hz: on a scale shared with D's 17 Hz it was one flat colour), each has its colour
    bar, and the title says the scales differ."""
    fig = viz.plot_dynamics_overview(two_maps)
    for quantity, label, factor in (("in_plane_hz", "first in-plane mode [Hz]", 1.0), ("max_z_m", "max |Z| after the pulse [mm]", 1e3)):
        axes = [ax for ax in fig.axes if ax.get_title().endswith(label)]
        assert [ax.get_title().split(":")[0] for ax in axes] == ["A", "D"]
        for ax, config in zip(axes, "AD"):
            levels = _levels(ax)
            values = factor * getattr(two_maps[config], quantity)  # as labelled
            lo, hi = np.nanmin(values), np.nanmax(values)
            assert levels[0] <= lo and levels[-1] >= hi  # covers the map
            assert levels[-1] - levels[0] < 2.0 * (hi - lo)  # and no more than its own range (round ends)
        assert not np.array_equal(_levels(axes[0]), _levels(axes[1]))
    assert sum(getattr(ax, "_colorbar", None) is not None for ax in fig.axes) == 4
    assert "own colour scale" in fig._suptitle.get_text()
    with pytest.raises(cmrobot.InputError, match="unknown"):
        viz.plot_dynamics_overview(two_maps, quantities=("Jz",))


def test_comparison_bars_are_the_statistics(two_maps):
    comparison = compare_dynamics_maps(two_maps)
    fig = viz.plot_dynamics_comparison(comparison)
    panel = next(ax for ax in fig.axes if ax.get_ylabel().startswith("max |Z|"))
    heights = sorted(round(p.get_height(), 12) for p in panel.patches)
    # the bars are the map's statistics in mm, as labelled (the comparison is SI)
    expected = sorted(round(1e3 * getattr(two_maps[c].stats("max_z_m"), s), 12) for c in "AD" for s in ("mean", "max", "min"))
    assert heights == expected
    texts = [t.get_text() for t in panel.texts]
    assert f"{comparison.change_percent['D']['max_z_m']['mean']:+.1f}%" in texts
    assert len(fig.legends) == 1 and [t.get_text() for t in fig.legends[0].get_texts()] == ["A", "D"]


def test_comparison_text_is_readable_and_small_bars_show(two_maps):
    """Every text of the comparison figure is >= 9 pt; a quantity whose bars span more than
    LOG_SPREAD (here: a made-up compliance whose minimum is 1000 x below its maximum) is on a
    logarithmic axis, so that its smallest bar is taller than a sliver."""
    comparison = compare_dynamics_maps(two_maps)
    row = comparison.stats["D"]["compliance_y_m_per_n"]
    made_up = {**comparison.stats, "D": {**comparison.stats["D"], "compliance_y_m_per_n": dataclasses.replace(row, min=row.max / 1000.0)}}
    fig = viz.plot_dynamics_comparison(dataclasses.replace(comparison, stats=made_up))
    fig.canvas.draw()
    for ax in fig.axes:
        texts = [ax.xaxis.label, ax.yaxis.label, *ax.texts, *ax.get_xticklabels(), *ax.get_yticklabels()]
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_text() and t.get_fontsize() < 9]
        assert not small, small
    legend = fig.legends[0]
    assert min(t.get_fontsize() for t in legend.get_texts()) >= 9
    panel = next(ax for ax in fig.axes if ax.get_ylabel().startswith("compliance Y"))
    assert panel.get_yscale() == "log" and "logarithmic" in panel.get_title()
    smallest = min(panel.patches, key=lambda p: p.get_height())
    height_px = np.diff(panel.transData.transform([[0, panel.get_ylim()[0]], [0, smallest.get_height()]])[:, 1])[0]
    assert height_px > 0.05 * panel.bbox.height  # visible (on a linear axis: 0.1 % of it, a sliver)
    linear = next(ax for ax in fig.axes if ax.get_ylabel().startswith("first in-plane"))
    assert linear.get_yscale() == "linear"


@pytest.mark.parametrize("figure", ["map", "overview", "comparison"])
def test_figures_are_laid_out_once_and_nothing_overlaps_or_leaves_the_canvas(two_maps, figure):
    """The map figures are laid out on fixed margins when made (no layout engine measuring
    every label again at each save: half of a 41 x 41 map figure's time); with the labels
    drawn, every panel and colour bar (ticks, labels and title included), the legend and the
    figure's title lie inside the canvas and none overlaps another."""
    make = {"map": lambda: viz.plot_dynamics_map(two_maps["D"]), "overview": lambda: viz.plot_dynamics_overview(two_maps),
            "comparison": lambda: viz.plot_dynamics_comparison(compare_dynamics_maps(two_maps))}[figure]
    fig = make()
    assert fig.get_layout_engine() is None
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes] + [fig._suptitle.get_window_extent(renderer)]
    boxes += [legend.get_window_extent(renderer) for legend in fig.legends]
    canvas = fig.bbox
    for k, box in enumerate(boxes):
        assert canvas.x0 - 0.5 <= box.x0 and box.x1 <= canvas.x1 + 0.5 and canvas.y0 - 0.5 <= box.y0 and box.y1 <= canvas.y1 + 0.5, (k, box)
        for other in boxes[k + 1:]:
            overlap_w = min(box.x1, other.x1) - max(box.x0, other.x0)
            overlap_h = min(box.y1, other.y1) - max(box.y0, other.y0)
            assert overlap_w <= 0.5 or overlap_h <= 0.5, (box, other)  # half a pixel: rounding of touching edges
