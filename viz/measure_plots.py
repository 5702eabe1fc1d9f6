"""A measured (camera-tracked) response of A13 against the model.

:func:`plot_measured` draws Y and Z [mm] against the time since the start of the residual
vibration [s]: the unfiltered and filtered measurement, the attenuation thresholds and,
optionally, a simulated response aligned at its own start of residual vibration (the same
definition, :func:`cmrobot.dynamics.signals.residual_start_s`). Takes optional axes,
returns the figure, never calls ``show()``.
"""

from __future__ import annotations

import numpy as np

from cmrobot.dynamics.signals import residual_start_s
from cmrobot.errors import InputError

__all__ = ["START_LABEL", "plot_measured"]

#: Label of the vertical line at the start of the residual vibration.
START_LABEL = "residual vibration starts"
_MM = 1e3


def plot_measured(measured, model=None, *, axes=None, title: bool = True):
    """Measured Y and Z of A13 [mm] against time since the residual vibration starts [s].

    Args:
        measured: A :class:`cmrobot.dynamics.measure.MeasuredResponse`.
        model: Optional :class:`cmrobot.dynamics.vibration.VibrationResult`, shifted so that
            its residual vibration starts at 0 too.
        axes: Two matplotlib axes (Y, Z); a new 2 x 1 figure when omitted.
        title: Title the panels with the measured metrics.

    Returns:
        The ``matplotlib.figure.Figure``: lines ``"unfiltered"``, ``"filtered"`` and
        ``"model <config>"``, a dotted vertical line :data:`START_LABEL` at 0 and dashed
        lines at +- the attenuation threshold.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    if len(axes) != 2:
        raise InputError(f"plot_measured needs two axes (Y, Z), got {len(axes)}")
    fig = axes[0].figure
    t = np.asarray(measured.t_s, float) - measured.start_s
    shift = None
    if model is not None:
        shift, _ = residual_start_s(model.t_s, model.y_m, model.z_m)
    for ax, axis in zip(axes, ("y", "z")):
        ax.plot(t, np.asarray(getattr(measured, f"unfiltered_{axis}_m")) * _MM, color="0.75", linewidth=0.7, label="unfiltered")
        ax.plot(t, np.asarray(getattr(measured, f"{axis}_m")) * _MM, color="0.15", linewidth=1.1, label="filtered")
        if model is not None:
            tm = np.asarray(model.t_s) - shift
            keep = (tm >= t[0]) & (tm <= t[-1])
            ax.plot(tm[keep], np.asarray(getattr(model, f"{axis}_m"))[keep] * _MM, color="#d62728", linewidth=1.1,
                    label=f"model {model.config}")
        metric = measured.metrics[axis]
        for sign in (1, -1):
            ax.axhline(sign * metric.threshold_m * _MM, color="0.5", linestyle="--", linewidth=0.7,
                       label="attenuation threshold" if sign == 1 else "_nolegend_")
        ax.axvline(0.0, color="0.35", linestyle=":", linewidth=1.0, label=START_LABEL)
        ax.set_ylabel(f"{axis.upper()} displacement [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
        if title:
            settle = f"{metric.attenuation_time_s:.3f} s" if metric.settled else "not settled within the record"
            ax.set_title(f"{axis.upper()} of A13: max {metric.max_amplitude_m * _MM:.3f} mm, period "
                         f"{metric.dominant_period_s:.4f} s, attenuation {settle}", fontsize=10)
    axes[-1].set_xlabel("time since the residual vibration starts [s]")
    if not axes[0].get_shared_x_axes().joined(axes[0], axes[-1]):
        axes[0].set_xlabel("time since the residual vibration starts [s]")
    return fig
