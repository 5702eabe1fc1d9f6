"""Every colour bar of the map figures has its ticks on round values, and its contour
levels are round too: multiples of 1, 2, 2.5 or 5 times a power of ten."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import cmrobot  # noqa: E402
from cmrobot import viz  # noqa: E402
from cmrobot.viz.colorbars import NICE_STEPS, nice_levels  # noqa: E402


@pytest.fixture(autouse=True)
def close_all():
    yield
    plt.close("all")


def assert_round(values, what: str) -> None:
    """``values`` are evenly spaced multiples of a step in NICE_STEPS x 10^k."""
    values = np.asarray(values, float)
    assert values.size >= 2, f"{what}: {values}"
    steps = np.diff(values)
    step = float(steps[0])
    np.testing.assert_allclose(steps, step, rtol=1e-9, err_msg=what)  # evenly spaced (to rounding)
    mantissa = step / 10.0 ** np.floor(np.log10(step))
    assert any(abs(mantissa - s) < 1e-9 for s in NICE_STEPS), f"{what}: step {step!r} of {values}"
    multiples = values / step
    np.testing.assert_allclose(multiples, np.round(multiples), rtol=0, atol=1e-6, err_msg=what)  # on the step's grid


def colorbars(fig) -> list:
    return [ax._colorbar for ax in fig.axes if getattr(ax, "_colorbar", None) is not None]


def check_figure(fig, n_expected: int) -> None:
    bars = colorbars(fig)
    assert len(bars) == n_expected
    fig.canvas.draw()
    for bar in bars:
        low, high = sorted(bar.ax.get_ylim())
        ticks = [t for t in bar.get_ticks() if low - 1e-12 <= t <= high + 1e-12]  # the ticks shown
        assert_round(ticks, f"colour bar {bar.ax.get_ylabel()!r}")
        assert_round(bar.mappable.levels, f"levels of {bar.ax.get_ylabel()!r}")


def test_nice_levels_cover_the_values_on_round_steps():
    values = np.array([10.238, 10.31, 17.86, np.nan])
    levels = nice_levels(values)
    assert_round(levels, "nice_levels")
    assert levels[0] <= 10.238 and levels[-1] >= 17.86
    assert 10 <= len(levels) <= 25
    assert nice_levels([1.0, 1.0, np.nan]) is None  # nothing to contour


@pytest.fixture(scope="module")
def inertia_maps():
    from cmrobot.inertia import inertia_map

    return {c: inertia_map(cmrobot.load(c), 7) for c in "AD"}


@pytest.fixture(scope="module")
def dynamics_maps():
    from cmrobot.dynamics.maps import dynamics_map

    return {c: dynamics_map(cmrobot.load(c), 3) for c in "AD"}


def test_inertia_figures_have_round_colour_bars(inertia_maps):
    check_figure(viz.plot_inertia_overview(inertia_maps), 2)
    check_figure(viz.plot_inertia_map(inertia_maps["D"]), 2)


def test_dynamics_figures_have_round_colour_bars(dynamics_maps):
    check_figure(viz.plot_dynamics_overview(dynamics_maps), 4)
    check_figure(viz.plot_dynamics_map(dynamics_maps["D"]), 8)
