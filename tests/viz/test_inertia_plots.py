"""The inertia figures say what grid they show and keep their labels readable."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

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
