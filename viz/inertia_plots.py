"""Figures of the inertia maps: per-configuration maps, the 2 x 4 overview, Table-5 bars.

Every function takes optional axes, returns the figure, and never calls ``show()``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_comparison", "plot_inertia_map", "plot_inertia_overview"]

_LABEL = {"Jx": "J$_x$ [kg m$^2$]", "Jz": "J$_z$ [kg m$^2$]"}


def _axes_labels(imap) -> tuple[np.ndarray, np.ndarray, str, str]:
    g = imap.grid
    x = np.degrees(g.axis2_rad)
    y = np.degrees(g.axis3_rad)
    ylabel = "host $\\theta_{A3}$ [deg]" if g.kind == "host" else f"$\\theta_{{{imap.config}3}}$ [deg]"
    return x, y, f"$\\theta_{{{imap.config}2}}$ [deg]", ylabel


def _panel(ax, imap, quantity: str, levels=None):
    x, y, xlabel, ylabel = _axes_labels(imap)
    values = getattr(imap, f"{quantity}_kgm2")
    z = np.ma.masked_invalid(values.T)
    filled = ax.contourf(x, y, z, levels=levels if levels is not None else 20, cmap="viridis")
    lines = ax.contour(x, y, z, levels=filled.levels[::4], colors="k", linewidths=0.6)
    ax.clabel(lines, fmt="%.1f", fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f"configuration {imap.config}: {quantity}")
    return filled


def plot_inertia_map(imap, axes=None):
    """Two panels (Jx, Jz) of one configuration: filled contours with contour lines.

    Args:
        imap: A :class:`cmrobot.inertia.maps.InertiaMap`.
        axes: Two matplotlib axes; a new 1 x 2 figure when omitted.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    fig = axes[0].figure
    for ax, quantity in zip(axes, ("Jx", "Jz")):
        filled = _panel(ax, imap, quantity)
        fig.colorbar(filled, ax=ax, label=_LABEL[quantity])
    kind = "host angles (same end-effector poses in every configuration)" if imap.grid.kind == "host" else "motor angles (outside A's workspace masked)"
    fig.suptitle(f"Moment of inertia of configuration {imap.config} over the workspace, {kind}; "
                 f"fixed base {'included' if imap.include_fixed else 'excluded'}", fontsize=9)
    return fig


def plot_inertia_overview(maps: dict, fig=None):
    """2 x 4 overview: rows Jx, Jz; columns the configurations; one colour scale per row."""
    import matplotlib.pyplot as plt

    configs = list(maps)
    if fig is None:
        fig = plt.figure(figsize=(4 * len(configs), 7.5), constrained_layout=True)
    axes = fig.subplots(2, len(configs), squeeze=False)
    for row, quantity in enumerate(("Jx", "Jz")):
        values = np.concatenate([getattr(m, f"{quantity}_kgm2")[np.isfinite(getattr(m, f"{quantity}_kgm2"))] for m in maps.values()])
        levels = np.linspace(values.min(), values.max(), 21)
        for col, config in enumerate(configs):
            filled = _panel(axes[row, col], maps[config], quantity, levels=levels)
        fig.colorbar(filled, ax=list(axes[row]), label=_LABEL[quantity])
    kinds = {m.grid.kind for m in maps.values()}
    grid = ("host-angle grid: the same end-effector poses in every configuration" if kinds == {"host"}
            else "motor-angle grids: each configuration's own motor angles, outside A's workspace masked")
    fig.suptitle(f"Jx and Jz of configurations {', '.join(configs)} ({grid})", fontsize=10)
    return fig


def plot_comparison(comparison: dict, axes=None):
    """Bar chart of the Table-5 statistics (mean, max, min of Jx and Jz per configuration),
    annotated with the change relative to the baseline [%]."""
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    fig = axes[0].figure
    configs = list(comparison["configs"])
    stats = ("mean", "max", "min")
    width = 0.8 / len(configs)
    for ax, quantity in zip(axes, ("Jx", "Jz")):
        for k, config in enumerate(configs):
            row = comparison["configs"][config]
            heights = [row[quantity][s] for s in stats]
            xs = np.arange(len(stats)) + (k - (len(configs) - 1) / 2) * width
            bars = ax.bar(xs, heights, width, label=config)
            if config != comparison["baseline"]:
                for bar, s in zip(bars, stats):
                    pct = row["change_percent"][quantity][s]
                    ax.annotate(f"{pct:+.1f}%", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                                ha="center", va="bottom", fontsize=7, rotation=90)
        ax.set_xticks(np.arange(len(stats)), stats)
        ax.set_ylabel(_LABEL[quantity])
        ax.set_title(f"{quantity}: change relative to {comparison['baseline']} annotated")
        top = max(comparison["configs"][c][quantity]["max"] for c in configs)
        ax.set_ylim(0.0, 1.35 * top)  # head-room for the rotated labels above the bars
        # the legend in a row above the axes, where it cannot hide a bar or its label
        ax.legend(title="configuration", loc="lower center", bbox_to_anchor=(0.5, 1.08), ncol=len(configs),
                  fontsize=8, title_fontsize=8, frameon=False)
    return fig
