"""Figures of the dynamics maps: one configuration's quantities, the overview of several,
and the Table-5-style comparison bars.

Every function takes optional axes (or a figure), returns the figure, and never calls ``show()``.
"""

from __future__ import annotations

import numpy as np

from cmrobot.errors import InputError

from .inertia_plots import _axes_labels

__all__ = ["QUANTITY_LABELS", "plot_dynamics_comparison", "plot_dynamics_map", "plot_dynamics_overview"]

#: Axis / colour-bar label of each mapped quantity (units included).
QUANTITY_LABELS = {
    "lateral_hz": "first lateral mode [Hz]",
    "in_plane_hz": "first in-plane mode [Hz]",
    "compliance_y_mm_per_n": "compliance Y [mm/N]",
    "compliance_z_mm_per_n": "compliance Z [mm/N]",
    "max_y_mm": "max |Y| after the pulse [mm]",
    "max_z_mm": "max |Z| after the pulse [mm]",
    "period_s": "period [s]",
    "attenuation_s": "attenuation time [s]",
}


def _panel(ax, dmap, quantity: str, levels=None):
    """Filled contours of one quantity (NaN masked), mechanism poses marked with crosses."""
    x, y, xlabel, ylabel = _axes_labels(dmap)
    values = np.ma.masked_invalid(getattr(dmap, quantity).T)
    if values.count() < 2 or np.ma.ptp(values) == 0:
        filled = ax.pcolormesh(x, y, values, shading="nearest", cmap="viridis")
    else:
        filled = ax.contourf(x, y, values, levels=levels if levels is not None else 20, cmap="viridis")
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
        fig = plt.figure(figsize=(18, 7.5), constrained_layout=True)
    axes = fig.subplots(2, 4)
    for ax, quantity in zip(axes.ravel(), QUANTITY_LABELS):
        filled = _panel(ax, dmap, quantity)
        fig.colorbar(filled, ax=ax, label=QUANTITY_LABELS[quantity])
    e = dmap.excitation
    fig.suptitle(f"Configuration {dmap.config} over the workspace (host angles: the same poses in every configuration); "
                 f"{e.force_n:g} N for {e.duration_s * 1e3:g} ms along {e.direction.upper()} at A13, {dmap.n_modes} modes", fontsize=10)
    return fig


def plot_dynamics_overview(maps: dict, quantities=("in_plane_hz", "max_z_mm"), fig=None):
    """Rows: ``quantities`` (default the first in-plane frequency and max |Z|); columns:
    the configurations; one colour scale per row."""
    import matplotlib.pyplot as plt

    configs = list(maps)
    if not configs:
        raise InputError("no maps to plot")
    unknown = [q for q in quantities if q not in QUANTITY_LABELS]
    if unknown:
        raise InputError(f"unknown quantities {unknown}; choose among {', '.join(QUANTITY_LABELS)}")
    if fig is None:
        fig = plt.figure(figsize=(4 * len(configs), 3.75 * len(quantities)), constrained_layout=True)
    axes = fig.subplots(len(quantities), len(configs), squeeze=False)
    for row, quantity in enumerate(quantities):
        values = np.concatenate([np.ravel(getattr(m, quantity)) for m in maps.values()])
        values = values[np.isfinite(values)]
        levels = np.linspace(values.min(), values.max(), 21) if values.size and np.ptp(values) > 0 else None
        for col, config in enumerate(configs):
            filled = _panel(axes[row, col], maps[config], quantity, levels=levels)
        fig.colorbar(filled, ax=list(axes[row]), label=QUANTITY_LABELS[quantity])
    fig.suptitle("Configurations A-D over the same end-effector workspace (host-angle grid)", fontsize=10)
    return fig


def plot_dynamics_comparison(comparison: dict, fig=None):
    """Bar charts (2 x 4) of the mean, max and min of every quantity per configuration
    (:func:`cmrobot.dynamics.maps.compare_dynamics_maps`), each bar of a configuration other
    than the baseline annotated with its change [%]; the legend sits outside the bars."""
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(18, 7.5), constrained_layout=True)
    axes = fig.subplots(2, 4)
    configs = list(comparison["configs"])
    stats = ("mean", "max", "min")
    width = 0.8 / len(configs)
    for ax, quantity in zip(axes.ravel(), QUANTITY_LABELS):
        for k, config in enumerate(configs):
            row = comparison["configs"][config]
            if row.get(quantity) is None:
                continue
            xs = np.arange(len(stats)) + (k - (len(configs) - 1) / 2) * width
            bars = ax.bar(xs, [row[quantity][s] for s in stats], width, label=config)
            if config != comparison["baseline"]:
                for bar, s in zip(bars, stats):
                    ax.annotate(f"{row['change_percent'][quantity][s]:+.1f}%", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                                ha="center", va="bottom", fontsize=6, rotation=90)
        ax.set_xticks(np.arange(len(stats)), stats)
        ax.set_ylabel(QUANTITY_LABELS[quantity], fontsize=8)
        ax.margins(y=0.25)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, title="configuration", loc="outside right center")
    fig.suptitle(f"Mean, max and min over the workspace; change relative to {comparison['baseline']} annotated", fontsize=10)
    return fig
