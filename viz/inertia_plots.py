"""Figures of the inertia maps: per-configuration maps, the 2 x 4 overview, Table-5 bars.

Every function takes optional axes, returns the figure, and never calls ``show()``.
"""

from __future__ import annotations

import numpy as np

from .colorbars import PANEL_MARGINS_IN, add_colorbar, colorbar_panels, nice_levels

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
    filled = ax.contourf(x, y, z, levels=levels if levels is not None else nice_levels(values), cmap="viridis")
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

    bars = [None, None]
    if axes is None:  # fixed margins: laid out once, not measured again at each save (colorbars.colorbar_panels)
        fig = plt.figure(figsize=(11, 4.5))
        axes, bars = (a[0] for a in colorbar_panels(fig, 1, 2))
    fig = axes[0].figure
    for ax, bar, quantity in zip(axes, bars, ("Jx", "Jz")):
        filled = _panel(ax, imap, quantity)
        add_colorbar(fig, filled, ax, _LABEL[quantity], cax=bar)
    kind = "host angles (same end-effector poses in every configuration)" if imap.grid.kind == "host" else "motor angles (outside A's workspace masked)"
    fig.suptitle(f"Moment of inertia of configuration {imap.config} over the workspace, {kind}; "
                 f"fixed base {'included' if imap.include_fixed else 'excluded'}", fontsize=9,
                 y=1.0 - 0.5 * PANEL_MARGINS_IN["suptitle"] / fig.get_size_inches()[1], va="center")
    return fig


def plot_inertia_overview(maps: dict, fig=None):
    """2 x 4 overview: rows Jx, Jz; columns the configurations; one colour scale per row."""
    import matplotlib.pyplot as plt

    configs = list(maps)
    if fig is None:
        fig = plt.figure(figsize=(4 * len(configs), 7.5), constrained_layout=True)
    axes = fig.subplots(2, len(configs), squeeze=False)
    for row, quantity in enumerate(("Jx", "Jz")):
        levels = nice_levels(np.concatenate([np.ravel(getattr(m, f"{quantity}_kgm2")) for m in maps.values()]))
        for col, config in enumerate(configs):
            filled = _panel(axes[row, col], maps[config], quantity, levels=levels)
        add_colorbar(fig, filled, list(axes[row]), _LABEL[quantity])
    kinds = {m.grid.kind for m in maps.values()}
    grid = ("host-angle grid: the same end-effector poses in every configuration" if kinds == {"host"}
            else "motor-angle grids: each configuration's own motor angles, outside A's workspace masked")
    fig.suptitle(f"Jx and Jz of configurations {', '.join(configs)} ({grid})", fontsize=10)
    return fig


#: Legend texts of the paper's marks in the Table-5 figure.
PAPER_LABEL = "paper ± band"
PAPER_INCONSISTENT_LABEL = "paper, contradicts itself"
_STATS = ("mean", "max", "min")
_TEXT_PT = 9.0  # every label and annotation of the Table-5 figure [pt] at the saved size


def _paper_marks(targets, group: str, baseline: str) -> dict:
    """(config, quantity, statistic) -> Target of the paper's ``group`` (Figures 8-11 ranges or Table 5 changes)."""
    marks = {}
    for target in targets.group(group):
        if group == "inertia_change" and target.baseline != baseline:
            continue
        marks[(target.config, target.quantity, target.statistic)] = target
    return marks


def _draw_paper(ax, x: float, target) -> None:
    """The paper's value at ``x`` as a diamond with its band as an error bar (gid ``paper:<name>``)."""
    consistent = target.consistent
    container = ax.errorbar([x], [target.value], yerr=[[target.half_width], [target.half_width]], fmt="D", ms=6.5,
                            color="k", mfc="k" if consistent else "white", mec="k", mew=1.2, elinewidth=1.3, capsize=4,
                            zorder=5, label=PAPER_LABEL if consistent else PAPER_INCONSISTENT_LABEL)
    container.lines[0].set_gid(f"paper:{target.name}")
    for bar in container.lines[2]:
        bar.set_gid(f"paper-band:{target.name}")


def _legend_and_title(ax, title: str, n_configs: int) -> None:
    """The legend in rows above the axes, where it cannot hide a bar or its label (the
    configurations first, then the paper's marks), and the title above the legend."""
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    order = [lab for lab in unique if lab not in (PAPER_LABEL, PAPER_INCONSISTENT_LABEL)]
    order += [lab for lab in (PAPER_LABEL, PAPER_INCONSISTENT_LABEL) if lab in unique]
    if not order:  # nothing drawn (one configuration: no change against the baseline)
        ax.set_title(title, fontsize=_TEXT_PT + 1)
        return
    ncol = len(order)
    ax.legend([unique[lab] for lab in order], order, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=ncol,
              fontsize=_TEXT_PT, frameon=False, handletextpad=0.4, columnspacing=1.0, borderaxespad=0.3)
    rows = -(-len(order) // ncol)
    ax.set_title(title, fontsize=_TEXT_PT + 1, pad=6.0 + rows * 1.5 * _TEXT_PT)


def plot_comparison(comparison: dict, axes=None, *, paper: bool = True, targets=None):
    """The Table-5 figure: mean, max and min of Jx and Jz per configuration, and their change
    relative to the baseline [%], with the paper's published values beside ours.

    Top row: the statistics [kg m^2], one bar per configuration, and the paper's range ends
    of its Figures 8-11 (the ``inertia_range`` targets: max and min of each configuration) as
    black diamonds whose error bars are the targets' bands. Bottom row: the change of every
    configuration but the baseline [%] (bars annotated with it) and the paper's Table 5
    (D against A, the ``inertia_change`` targets) with their bands; a target the paper
    contradicts (its Table 5 Jx max) is an open diamond. Every text is 9 pt.

    Args:
        comparison: :func:`cmrobot.inertia.maps.compare_maps` output (``baseline``, ``configs``).
        axes: Two axes (Jx, Jz: the statistics only) or four (Jx, Jz statistics, then Jx, Jz
            changes); a new 2 x 2 figure when omitted.
        paper: Draw the paper's values (only those of configurations, and for the changes the
            baseline, present in ``comparison``).
        targets: A :class:`cmrobot.paper.PaperTargets` to draw instead of the shipped
            ``cmrobot/paper/targets.yaml``.

    Returns:
        The figure. The paper's marks carry ``gid`` ``"paper:<target name>"`` (the marker
        line, data = the target's value) and ``"paper-band:<target name>"`` (the error bar).
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(2, 2, figsize=(11, 8.4), constrained_layout=True)
    axes = np.ravel(np.asarray(axes, dtype=object))
    if len(axes) not in (2, 4):
        from cmrobot.errors import InputError

        raise InputError(f"plot_comparison needs 2 axes (Jx, Jz) or 4 (with the changes), got {len(axes)}")
    fig = axes[0].figure
    configs = list(comparison["configs"])
    baseline = comparison["baseline"]
    if paper and targets is None:
        from cmrobot.paper import load_targets

        targets = load_targets()
    ranges = _paper_marks(targets, "inertia_range", baseline) if paper else {}
    changes = _paper_marks(targets, "inertia_change", baseline) if paper else {}
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = {config: cycle[k % len(cycle)] for k, config in enumerate(configs)}
    groups = np.arange(len(_STATS))

    _statistics_row(axes[:2], comparison, configs, colors, groups, ranges)
    _change_row(axes[2:], comparison, configs, baseline, colors, groups, changes)
    return fig


def _statistics_row(axes, comparison: dict, configs: list, colors: dict, groups, ranges: dict) -> None:
    """The top row of :func:`plot_comparison`: the statistics [kg m^2] and the paper's range ends."""
    width = 0.8 / len(configs)
    for ax, quantity in zip(axes, ("Jx", "Jz")):
        for k, config in enumerate(configs):
            row = comparison["configs"][config]
            xs = groups + (k - (len(configs) - 1) / 2) * width
            ax.bar(xs, [row[quantity][s] for s in _STATS], width, color=colors[config], label=config)
            for x, s in zip(xs, _STATS):
                if (config, quantity, s) in ranges:
                    _draw_paper(ax, x, ranges[(config, quantity, s)])
        ax.set_xticks(groups, _STATS, fontsize=_TEXT_PT)
        ax.tick_params(axis="y", labelsize=_TEXT_PT)
        ax.set_ylabel(_LABEL[quantity], fontsize=_TEXT_PT)
        ax.set_ylim(0.0, 1.12 * max([comparison["configs"][c][quantity]["max"] for c in configs]
                                    + [t.value + t.half_width for (c, q, _), t in ranges.items() if q == quantity and c in configs]))
        ax.grid(True, axis="y", alpha=0.3)
        ax.set_axisbelow(True)
        _legend_and_title(ax, f"{quantity} over the workspace" + (" (paper: Figures 8-11's range ends)" if ranges else ""), len(configs))


def _change_row(axes, comparison: dict, configs: list, baseline: str, colors: dict, groups, changes: dict) -> None:
    """The bottom row of :func:`plot_comparison`: the change relative to the baseline [%] and the paper's Table 5."""
    others = [c for c in configs if c != baseline]
    width = 0.8 / max(len(others), 1)
    for ax, quantity in zip(axes, ("Jx", "Jz")):
        extent = [0.0]
        for k, config in enumerate(others):
            row = comparison["configs"][config]
            xs = groups + (k - (len(others) - 1) / 2) * width
            pct = [row["change_percent"][quantity][s] for s in _STATS]
            bars = ax.bar(xs, pct, width, color=colors[config], label=config)
            for bar, value in zip(bars, pct):
                # on the other side of the zero line: clear of the bar's end and the paper's mark
                ax.annotate(f"{value:+.1f}%", (bar.get_x() + bar.get_width() / 2, 0.0), xytext=(0, -3 if value >= 0 else 3),
                            textcoords="offset points", ha="center", va="top" if value >= 0 else "bottom", fontsize=_TEXT_PT,
                            rotation=90)
            extent += pct
            for x, s in zip(xs, _STATS):
                target = changes.get((config, quantity, s))
                if target is not None:
                    _draw_paper(ax, x, target)
                    extent += [target.value - target.half_width, target.value + target.half_width]
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_xticks(groups, _STATS, fontsize=_TEXT_PT)
        ax.tick_params(axis="y", labelsize=_TEXT_PT)
        ax.set_ylabel(f"change of {quantity} relative to {baseline} [%]", fontsize=_TEXT_PT)
        low, high = min(extent), max(extent)
        span = high - low or 1.0
        label_room = 0.3 * span  # the rotated labels beside the zero line
        ax.set_ylim(min(low - 0.06 * span, -label_room if high > 0 else low),
                    max(high + 0.06 * span, label_room if low < 0 else high))
        ax.grid(True, axis="y", alpha=0.3)
        ax.set_axisbelow(True)
        _legend_and_title(ax, f"{quantity}: change relative to {baseline}" + (" (paper: Table 5, D against A)" if changes else ""), len(others))
