"""Figures of pallet cycles: joint and torque profiles with the limits, A13's residual after
each place, and the cycles per hour of A-D.

Every function takes optional axes (or a figure), returns the figure, and never calls ``show()``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_cycle_profiles", "plot_cycle_rates", "plot_place_residuals"]

_MOTORS = ("M1 base yaw", "M2 big arm", "M3 forearm", "M4 gripper")


def _box_window(cycle, box: int) -> tuple[float, float]:
    """Start and end time [s] of box ``box`` (its grip dwell to the end of its approach)."""
    ends = np.cumsum(cycle.box_time_s)
    return float(ends[box] - cycle.box_time_s[box]), float(ends[box])


def plot_cycle_profiles(cycle, *, box: int | None = None, limits=None, fig=None):
    """Motor angles, joint speeds and joint torques of one box's cycle with the limits drawn.

    Args:
        cycle: A :class:`cmrobot.motion.cycle.CycleResult`.
        box: Which box (place order; default: the slowest box).
        limits: Drive limits (default: the shipped drive limits).
        fig: A matplotlib figure to draw in (a new one when omitted).
    """
    import matplotlib.pyplot as plt

    from cmrobot.motion.limits import drive_limits
    from cmrobot.rigid.params import resolve_params

    limits = drive_limits(resolve_params({})) if limits is None else limits
    box = int(np.argmax(cycle.box_time_s)) if box is None else box
    t0, t1 = _box_window(cycle, box)
    sel = (cycle.t_s >= t0 - 1e-12) & (cycle.t_s <= t1 + 1e-12)
    t = cycle.t_s[sel] - t0
    theta = cycle.theta_rad[sel]
    speed = np.gradient(theta, cycle.t_s[sel], axis=0) if t.size > 1 else np.zeros_like(theta)
    torque = cycle.torque_nm[sel]
    if fig is None:
        fig = plt.figure(figsize=(13, 8), constrained_layout=True)
    axes = fig.subplots(3, 4, sharex=True)
    vmax, tpeak, trated = limits.joint_max_speed_rad_s, limits.joint_peak_torque_nm, limits.joint_rated_torque_nm
    for i in range(4):
        axes[0, i].plot(t, np.degrees(theta[:, i]), color="C0")
        axes[0, i].set_title(_MOTORS[i], fontsize=9)
        axes[1, i].plot(t, np.degrees(speed[:, i]), color="C1")
        for sign in (-1, 1):
            axes[1, i].axhline(sign * np.degrees(vmax[i]), color="r", ls="--", lw=0.8)
            axes[2, i].axhline(sign * tpeak[i], color="r", ls="--", lw=0.8, label="peak rating" if sign > 0 else None)
            axes[2, i].axhline(sign * trated[i], color="orange", ls=":", lw=0.8, label="rated (RMS)" if sign > 0 else None)
        axes[2, i].plot(t, torque[:, i], color="C2")
        span = max(np.abs(torque[:, i]).max(), tpeak[i]) * 1.08
        axes[2, i].set_ylim(-span, span)
        axes[1, i].set_ylim(-1.1 * np.degrees(vmax[i]), 1.1 * np.degrees(vmax[i]))
        axes[2, i].set_xlabel("time in the box's cycle [s]")
    axes[0, 0].set_ylabel("motor angle [deg]")
    axes[1, 0].set_ylabel("joint speed [deg/s]\n(dashed: limit)")
    axes[2, 0].set_ylabel("joint torque [N m]\n(link side)")
    axes[2, 3].legend(fontsize=7, loc="lower right")
    for m in cycle.moves:
        if m.box == cycle.moves[6 * box].box:
            for ax in axes[:, :].ravel():
                ax.axvline(m.start_s - t0, color="0.8", lw=0.5, zorder=0)
    row, col, layer = cycle.moves[6 * box].box
    fig.suptitle(f"{cycle.config}: box (row {row}, column {col}, layer {layer}), {cycle.payload_kg:g} kg - legs "
                 "lift, travel, lower, wait + release, retreat, return, approach (grey lines)", fontsize=10)
    return fig


def plot_place_residuals(cycles, *, axes=None):
    """A13's |deflection| after each place (the lower leg's end) for each configuration, with
    the tolerance: the gripper releases where a curve last leaves the band.

    Args:
        cycles: ``{config: CycleResult}``.
        axes: Matplotlib axes, one per configuration (new ones when omitted).
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, len(cycles), figsize=(4 * len(cycles), 3.6), constrained_layout=True, squeeze=False,
                                 sharey=True)
        axes = axes[0]
    fig = axes[0].figure
    for ax, (config, cycle) in zip(axes, cycles.items()):
        for k, (t, d) in enumerate(cycle.residuals):
            ax.semilogy(t, np.maximum(1e3 * d, 1e-4 * cycle.tolerance_m), lw=0.6,
                        color=plt.cm.viridis(k / max(1, len(cycle.residuals) - 1)))
        ax.axhline(1e3 * cycle.tolerance_m, color="r", ls="--", lw=0.8, label=f"tolerance {1e3 * cycle.tolerance_m:g} mm")
        ax.plot(cycle.wait_s, np.full(cycle.wait_s.size, 1e3 * cycle.tolerance_m), "k|", ms=8, label="release (settle wait)")
        ax.set_ylim(1e2 * cycle.tolerance_m, None)
        ax.set_title(f"{config}: mean wait {cycle.wait_s.mean():.3f} s, max {cycle.wait_s.max():.3f} s", fontsize=9)
        ax.set_xlabel("time after the lower leg [s]")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("A13 |deflection| [mm]\n(colour: box in place order)")
    return fig


def plot_cycle_rates(cycles, *, ax=None):
    """Cycles (boxes) per hour of each configuration, with and without the settle waits.

    Args:
        cycles: ``{config: CycleResult}``.
        ax: Matplotlib axes (new ones when omitted).
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.8), constrained_layout=True)
    names = list(cycles)
    x = np.arange(len(names))
    with_wait = [cycles[c].cycles_per_hour for c in names]
    without = [cycles[c].cycles_per_hour_without_waits for c in names]
    bars = ax.bar(x - 0.2, with_wait, 0.4, label="with the settle waits")
    ax.bar(x + 0.2, without, 0.4, label="releasing at once (no wait)", color="0.7")
    for b, v in zip(bars, with_wait):
        ax.annotate(f"{v:.0f}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, names)
    ax.set_xlabel("configuration")
    ax.set_ylabel("cycles (boxes) per hour")
    ax.set_ylim(0, 1.3 * max(without))
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax.set_title(f"pallet cycle, {next(iter(cycles.values())).payload_kg:g} kg boxes", fontsize=9)
    return ax.figure
