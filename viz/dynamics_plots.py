"""Figures of the dynamics maps: one configuration's quantities, the overview of several,
and the Table-5-style comparison bars.

Every function takes optional axes (or a figure), returns the figure, and never calls ``show()``.
"""

from __future__ import annotations

import numpy as np

from cmrobot.dynamics.maps import shown_name
from cmrobot.errors import InputError

from .colorbars import PANEL_MARGINS_IN, add_colorbar, colorbar_panels, nice_levels
from .inertia_plots import _axes_labels

__all__ = ["QUANTITY_LABELS", "plot_dynamics_by_payload", "plot_dynamics_comparison", "plot_dynamics_map", "plot_dynamics_overview"]

#: Axis / colour-bar label of each mapped quantity (keys: the map's SI arrays; the figures
#: show the lengths in mm, :func:`cmrobot.dynamics.maps.shown_name`).
QUANTITY_LABELS = {
    "lateral_hz": "first lateral mode [Hz]",
    "in_plane_hz": "first in-plane mode [Hz]",
    "compliance_y_m_per_n": "compliance Y [mm/N]",
    "compliance_z_m_per_n": "compliance Z [mm/N]",
    "max_y_m": "max |Y| after the pulse [mm]",
    "max_z_m": "max |Z| after the pulse [mm]",
    "period_s": "period [s]",
    "attenuation_s": "attenuation time [s]",
}


def _panel(ax, dmap, quantity: str, levels=None):
    """Filled contours of one quantity (NaN masked), mechanism poses marked with crosses."""
    x, y, xlabel, ylabel = _axes_labels(dmap)
    values = np.ma.masked_invalid(shown_name(quantity)[2] * getattr(dmap, quantity).T)  # as labelled: lengths in mm
    if values.count() < 2 or np.ma.ptp(values) == 0:
        filled = ax.pcolormesh(x, y, values, shading="nearest", cmap="viridis")
    else:
        filled = ax.contourf(x, y, values, levels=levels if levels is not None else nice_levels(values.compressed()), cmap="viridis")
        ax.contour(x, y, values, levels=filled.levels[::4], colors="k", linewidths=0.5)
    if dmap.mechanism.any():
        i, j = np.nonzero(dmap.mechanism)
        ax.plot(x[i], y[j], "rx", markersize=5, label="mechanism")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f"{dmap.config}: {QUANTITY_LABELS[quantity]}", fontsize=9)
    return filled


def plot_dynamics_map(dmap, fig=None):
    """Eight panels (2 x 4) of one configuration: both first frequencies, both compliances,
    both peaks, the period and the attenuation time over the host-angle grid.

    Args:
        dmap: A :class:`cmrobot.dynamics.maps.DynamicsMap`.
        fig: A matplotlib figure to draw in (a new one when omitted).
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(18, 7.5))
    axes, bars = colorbar_panels(fig, 2, 4)
    for ax, bar, quantity in zip(axes.ravel(), bars.ravel(), QUANTITY_LABELS):
        filled = _panel(ax, dmap, quantity)
        add_colorbar(fig, filled, ax, QUANTITY_LABELS[quantity], cax=bar)
    e = dmap.excitation
    _suptitle(fig, f"Configuration {dmap.config} over the workspace (host angles: the same poses in every configuration); "
                   f"{e.force_n:g} N for {e.duration_s * 1e3:g} ms along {e.direction.upper()} at A13, {dmap.n_modes} modes")
    return fig


def _suptitle(fig, text: str, margin_in: float = PANEL_MARGINS_IN["suptitle"]) -> None:
    """The figure's title, centred in the top margin [in] of :func:`colorbar_panels`."""
    height_in = fig.get_size_inches()[1]
    fig.suptitle(text, fontsize=10, y=1.0 - 0.5 * margin_in / height_in, va="center")


#: Top margin of the overview [in]: its title takes two lines when the figure is narrow.
_OVERVIEW_TITLE_IN = 0.5


def plot_dynamics_overview(maps: dict, quantities=("in_plane_hz", "max_z_m"), fig=None):
    """Rows: ``quantities`` (default the first in-plane frequency and max |Z|); columns:
    the configurations; each panel has its own colour scale and colour bar (on round
    values), so that every configuration's variation over the workspace shows: A's in-plane
    frequency (about 10.3 Hz) would be one flat colour on a scale shared with D's (17 Hz).
    Compare the configurations' levels by the colour bars' numbers (or the comparison bars)."""
    import matplotlib.pyplot as plt

    configs = list(maps)
    if not configs:
        raise InputError("no maps to plot")
    unknown = [q for q in quantities if q not in QUANTITY_LABELS]
    if unknown:
        raise InputError(f"unknown quantities {unknown}; choose among {', '.join(QUANTITY_LABELS)}")
    if fig is None:
        fig = plt.figure(figsize=(4 * len(configs), 3.75 * len(quantities)))
    axes, bars = colorbar_panels(fig, len(quantities), len(configs), suptitle_in=_OVERVIEW_TITLE_IN)
    for row, quantity in enumerate(quantities):
        for col, config in enumerate(configs):
            filled = _panel(axes[row, col], maps[config], quantity)
            add_colorbar(fig, filled, axes[row, col], QUANTITY_LABELS[quantity], cax=bars[row, col])
    _suptitle(fig, f"Configurations {', '.join(configs)} over the same end-effector workspace (host-angle grid);"
                   + (" " if len(configs) > 2 else "\n") + "each panel has its own colour scale: read the values on its colour bar",
              _OVERVIEW_TITLE_IN)
    return fig


#: Spread (largest / smallest bar) above which a comparison panel's value axis is logarithmic.
LOG_SPREAD = 20.0
_TEXT_PT = 9.0  # every label and annotation of the comparison figure [pt] at the saved size


def plot_dynamics_comparison(comparison, fig=None):
    """Bar charts (2 x 4) of the mean, max and min of every quantity per configuration
    (a :class:`cmrobot.dynamics.maps.DynamicsComparison`, shown as its document: lengths in
    mm), each bar of a configuration other than the baseline annotated with its change [%];
    the legend sits outside the bars.

    Every text is at least 9 pt at the saved size. A panel whose bars span more than
    :data:`LOG_SPREAD` (e.g. the compliance along Y, near zero at some poses) has a
    logarithmic value axis, so that its smallest bars show; its title says so.
    """
    import matplotlib.pyplot as plt

    comparison = comparison.to_dict()
    if fig is None:
        fig = plt.figure(figsize=(18, 8.5))
    axes = fig.subplots(2, 4, gridspec_kw=_bar_grid(fig, 2, 4))
    configs = list(comparison["configs"])
    stats = ("mean", "max", "min")
    width = 0.8 / len(configs)
    for ax, quantity in zip(axes.ravel(), QUANTITY_LABELS):
        key = shown_name(quantity)[0]  # the comparison document's key (lengths in mm)
        heights = [comparison["configs"][c][key][s] for c in configs if comparison["configs"][c].get(key) is not None
                   for s in stats]
        positive = [h for h in heights if np.isfinite(h) and h > 0]
        log = bool(positive) and len(positive) == len(heights) and max(positive) / min(positive) > LOG_SPREAD
        if log:
            ax.set_yscale("log")
        for k, config in enumerate(configs):
            row = comparison["configs"][config]
            if row.get(key) is None:
                continue
            xs = np.arange(len(stats)) + (k - (len(configs) - 1) / 2) * width
            bars = ax.bar(xs, [row[key][s] for s in stats], width, label=config)
            if config != comparison["baseline"]:
                for bar, s in zip(bars, stats):
                    if row["change_percent"][key][s] is None:  # a zero baseline: no relative change
                        continue
                    ax.annotate(f"{row['change_percent'][key][s]:+.1f}%", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                                xytext=(0, 2), textcoords="offset points", ha="center", va="bottom", fontsize=_TEXT_PT, rotation=90)
        ax.set_xticks(np.arange(len(stats)), stats)
        ax.tick_params(labelsize=_TEXT_PT)
        ax.set_ylabel(QUANTITY_LABELS[quantity], fontsize=_TEXT_PT + 1)
        ax.grid(True, axis="y", alpha=0.3)
        ax.set_axisbelow(True)
        if log:
            ax.set_title("logarithmic axis: the bars span " + f"{max(positive) / min(positive):.0f} x", fontsize=_TEXT_PT)
            ax.set_ylim(min(positive) / 3.0, max(positive) * 12.0)  # room above for the rotated labels
        elif positive:
            ax.set_ylim(0.0, 1.4 * max(positive))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, title="configuration", loc="center right", fontsize=_TEXT_PT + 1, title_fontsize=_TEXT_PT + 1)
    fig.suptitle(f"Mean, max and min over the workspace; change relative to {comparison['baseline']} annotated", fontsize=12,
                 y=1.0 - 0.5 * _BAR_MARGINS_IN["suptitle"] / fig.get_size_inches()[1], va="center")
    return fig


#: Fixed margins of the comparison figure [in] (instead of the constrained layout, which
#: measured every label twice: half of the figure's time): left of each panel (its value
#: label and tick labels), below it (the statistics' names), above it (its title), the
#: figure's title, and the legend's column at the right.
_BAR_MARGINS_IN = {"left": 0.85, "bottom": 0.4, "top": 0.3, "suptitle": 0.45, "legend": 1.3}


def _bar_grid(fig, rows: int, cols: int) -> dict:
    """``gridspec_kw`` of ``rows x cols`` panels on :data:`_BAR_MARGINS_IN`."""
    m = _BAR_MARGINS_IN
    width_in, height_in = fig.get_size_inches()
    panel_w = (width_in - m["legend"] - cols * m["left"]) / cols
    panel_h = (height_in - m["suptitle"] - rows * (m["top"] + m["bottom"])) / rows
    return {"left": m["left"] / width_in, "right": 1.0 - m["legend"] / width_in, "bottom": m["bottom"] / height_in,
            "top": 1.0 - (m["suptitle"] + m["top"]) / height_in, "wspace": m["left"] / panel_w,
            "hspace": (m["top"] + m["bottom"]) / panel_h}


def plot_dynamics_by_payload(by_payload: dict, quantities=("in_plane_hz", "lateral_hz", "max_z_m"), fig=None):
    """One panel per quantity against the payload mass [kg]: per configuration the mean over
    the workspace (line and markers) and its min-max range (band).

    Args:
        by_payload: ``{mass_kg: {config: DynamicsMap}}`` (the same configurations at every mass).
        quantities: Keys of :data:`QUANTITY_LABELS`.
        fig: A matplotlib figure to draw in (a new one when omitted).
    """
    import matplotlib.pyplot as plt

    masses = sorted(by_payload)
    if not masses:
        raise InputError("no maps to plot")
    unknown = [q for q in quantities if q not in QUANTITY_LABELS]
    if unknown:
        raise InputError(f"unknown quantities {unknown}; choose among {', '.join(QUANTITY_LABELS)}")
    configs = list(by_payload[masses[0]])
    if fig is None:
        fig = plt.figure(figsize=(5 * len(quantities), 4.2), constrained_layout=True)
    axes = fig.subplots(1, len(quantities), squeeze=False)[0]
    for ax, quantity in zip(axes, quantities):
        for config in configs:
            stats = [by_payload[m][config].shown_stats(quantity) for m in masses]  # as labelled: lengths in mm
            line, = ax.plot(masses, [s.mean for s in stats], "o-", label=config)
            ax.fill_between(masses, [s.min for s in stats], [s.max for s in stats], color=line.get_color(), alpha=0.15)
        ax.set_xlabel("payload [kg]")
        ax.set_ylabel(QUANTITY_LABELS[quantity])
        ax.grid(True, alpha=0.3)
    axes[0].legend(title="mean (band: min-max)", fontsize=8)
    fig.suptitle("Dynamics over the workspace against the payload on the gripper", fontsize=10)
    return fig
