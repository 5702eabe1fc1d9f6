"""Figures of the shaper comparison on the pallet cycle (:mod:`cmrobot.shaping.comparison`).

* :func:`plot_shaper_sensitivity_hz`: V [%] of the fixed, robust and scheduled shapers against
  the mode's frequency [Hz], one panel per configuration, the operating range of the first
  in-plane frequency (the mode map over the workspace, empty and loaded) shaded;
* :func:`plot_fixed_residual_map`: V [%] the fixed ZV (tuned empty at the pattern's centre)
  leaves over the workspace, one panel per configuration and payload;
* :func:`plot_shaping_rates`: cycles per hour of every strategy, per configuration.

Every function returns the figure and never calls ``show()``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["plot_fixed_residual_map", "plot_shaper_sensitivity_hz", "plot_shaping_rates"]


def _shaper(record: dict):
    from cmrobot.shaping import impulse_sequence

    return impulse_sequence(record["times_s"], record["amplitudes"])


def plot_shaper_sensitivity_hz(comparisons: dict, *, fig=None):
    """V [% of unshaped] against frequency [Hz] of the fixed ZV/ZVD, the robust and the
    scheduled ZV (at the loaded centre) shapers; shaded: the first in-plane frequency's range
    over the workspace, empty (light) and loaded (dark)."""
    import matplotlib.pyplot as plt

    from cmrobot.shaping.design import residual_at

    n = len(comparisons)
    fig = fig or plt.figure(figsize=(4.2 * n, 3.8), constrained_layout=True)
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, (config, comp) in zip(axes, comparisons.items()):
        mmap = comp.mode_map
        f = mmap.in_plane_hz
        lo, hi = float(np.nanmin(f)), float(np.nanmax(f))
        grid = np.linspace(0.5 * lo, 1.5 * hi, 600)
        zeta = mmap.damping_ratio(grid)
        for k, mass in enumerate(mmap.payloads_kg):
            ax.axvspan(float(f[k].min()), float(f[k].max()), color="tab:gray", alpha=0.15 + 0.2 * k / max(1, f.shape[0] - 1),
                       label=f"first in-plane, {mass:g} kg")
        records = {"fixed ZV": comp.fixed, "robust": comp.robust}
        fixed_zvd = next((r.shaper for r in comp.legs if r.strategy == "fixed_zvd"), None)
        if fixed_zvd is not None:
            records["fixed ZVD"] = fixed_zvd
        sched = [r for r in comp.legs if r.strategy == "scheduled_zv" and r.leg == "lower"]
        if sched:
            records["scheduled ZV (a loaded place)"] = sched[0].shaper
        for label, record in records.items():
            ax.plot(grid, 100 * residual_at(_shaper(record), grid, zeta), label=label)
        ax.axhline(5.0, color="k", lw=0.8, ls=":")
        ax.set_ylim(0, 100)
        ax.set_xlabel("mode frequency [Hz]")
        ax.set_ylabel("residual V [% of unshaped]")
        ax.set_title(f"{config}: shapers and the operating range")
        ax.legend(fontsize=7)
    return fig


def plot_fixed_residual_map(comparisons: dict, *, fig=None):
    """V [%] of the fixed ZV over the workspace (host theta2 x thetaA3 [deg]), per configuration
    (columns) and payload (rows)."""
    import matplotlib.pyplot as plt

    from cmrobot.shaping.comparison import workspace_residual

    first = next(iter(comparisons.values()))
    k = first.mode_map.payloads_kg.size
    n = len(comparisons)
    fig = fig or plt.figure(figsize=(3.6 * n, 3.0 * k), constrained_layout=True)
    axes = fig.subplots(k, n, squeeze=False)
    vmax = max(100 * float(workspace_residual(c).max()) for c in comparisons.values())
    image = None
    for j, (config, comp) in enumerate(comparisons.items()):
        mmap = comp.mode_map
        v = 100 * workspace_residual(comp)
        extent = [math.degrees(mmap.axis3_rad[0]), math.degrees(mmap.axis3_rad[-1]),
                  math.degrees(mmap.axis2_rad[0]), math.degrees(mmap.axis2_rad[-1])]
        for i, mass in enumerate(mmap.payloads_kg):
            ax = axes[i, j]
            image = ax.imshow(v[i], origin="lower", extent=extent, aspect="auto", vmin=0, vmax=vmax, cmap="viridis")
            ax.set_title(f"{config}, {mass:g} kg: fixed ZV leaves {v[i].min():.0f}-{v[i].max():.0f} %", fontsize=9)
            ax.set_xlabel("host thetaA3 [deg]")
            ax.set_ylabel("theta2 [deg]")
            centre = comp.fixed["centre_host_rad"]
            ax.plot(math.degrees(centre[2]), math.degrees(centre[1]), "r+", ms=10)
    fig.colorbar(image, ax=axes, label="residual V [% of unshaped]")
    return fig


def plot_shaping_rates(comparisons: dict, *, ax=None):
    """Cycles per hour (with the settle waits) of every strategy, grouped by configuration."""
    import matplotlib.pyplot as plt

    from cmrobot.shaping.comparison import STRATEGIES

    fig = ax.figure if ax is not None else plt.figure(figsize=(11, 4.2), constrained_layout=True)
    ax = ax or fig.add_subplot(1, 1, 1)
    strategies = [s for s in STRATEGIES if s in next(iter(comparisons.values())).box_time_s]
    width = 0.8 / len(strategies)
    x = np.arange(len(comparisons))
    top = 0.0
    for i, strategy in enumerate(strategies):
        values = [c.cycles_per_hour(strategy) for c in comparisons.values()]
        ax.bar(x + (i - (len(strategies) - 1) / 2) * width, values, width, label=STRATEGIES[strategy])
        top = max(top, max(values))
    ax.set_ylim(0, 1.3 * top)  # room for the legend above the bars
    ax.set_xticks(x, list(comparisons))
    ax.set_ylabel("boxes per hour (with settle waits)")
    ax.set_title("pallet cycle: cycles per hour by strategy")
    ax.legend(fontsize=7, ncol=4, loc="upper center")
    return fig
