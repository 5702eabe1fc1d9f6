"""Dynamics-map figures draw the map's own numbers, label their units and never show()."""

from __future__ import annotations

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
    assert levels.min() <= np.nanmin(dmap.max_z_mm) and levels.max() >= np.nanmax(dmap.max_z_mm)


def test_overview_shares_one_scale_per_row(two_maps):
    fig = viz.plot_dynamics_overview(two_maps)
    for quantity, label in (("in_plane_hz", "first in-plane mode [Hz]"), ("max_z_mm", "max |Z| after the pulse [mm]")):
        axes = [ax for ax in fig.axes if ax.get_title().endswith(label)]
        assert [ax.get_title().split(":")[0] for ax in axes] == ["A", "D"]
        np.testing.assert_array_equal(_levels(axes[0]), _levels(axes[1]))
        values = np.concatenate([getattr(m, quantity).ravel() for m in two_maps.values()])
        np.testing.assert_allclose([_levels(axes[0])[0], _levels(axes[0])[-1]], [values.min(), values.max()], rtol=1e-12)
    with pytest.raises(cmrobot.InputError, match="unknown"):
        viz.plot_dynamics_overview(two_maps, quantities=("Jz",))


def test_comparison_bars_are_the_statistics(two_maps):
    comparison = compare_dynamics_maps(two_maps)
    fig = viz.plot_dynamics_comparison(comparison)
    panel = next(ax for ax in fig.axes if ax.get_ylabel().startswith("max |Z|"))
    heights = sorted(round(p.get_height(), 12) for p in panel.patches)
    expected = sorted(round(comparison["configs"][c]["max_z_mm"][s], 12) for c in "AD" for s in ("mean", "max", "min"))
    assert heights == expected
    texts = [t.get_text() for t in panel.texts]
    assert f"{comparison['configs']['D']['change_percent']['max_z_mm']['mean']:+.1f}%" in texts
    assert len(fig.legends) == 1 and [t.get_text() for t in fig.legends[0].get_texts()] == ["A", "D"]
