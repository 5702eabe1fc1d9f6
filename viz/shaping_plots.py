"""Sensitivity curves of input shapers (:mod:`cmrobot.shaping`).

* :func:`plot_sensitivity`: residual vibration V [%] against the frequency ratio
  omega / omega_design, several shapers overlaid, the tolerance drawn and each curve's
  insensitive band (V <= tolerance) marked under the curves and quoted in the legend.

Optional axes, returns the figure, never calls ``show()``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cmrobot.errors import InputError

__all__ = ["plot_sensitivity"]


def _labelled(curves) -> list[tuple[str, object]]:
    if isinstance(curves, Mapping):
        items = [(str(k), v) for k, v in curves.items()]
    else:
        if hasattr(curves, "frequency_ratios"):
            curves = [curves]
        items = [(str(c.kind), c) for c in curves]
    if not items:
        raise InputError("plot_sensitivity: no curves to plot; pass cmrobot.shaping.sensitivity_curve(...) results")
    for label, curve in items:
        if not (hasattr(curve, "frequency_ratios") and hasattr(curve, "residual")):
            raise InputError(f"plot_sensitivity: {label!r} is a {type(curve).__name__}, not a SensitivityCurve "
                             "(make one with cmrobot.shaping.sensitivity_curve(shaper))")
    return items


def plot_sensitivity(curves, ax=None, *, title: str | None = None, operating_range_ratio=None,
                     max_percent: float = 100.0, legend: bool = True):
    """Sensitivity curves: V [% of unshaped] against omega / omega_design.

    Args:
        curves: A :class:`cmrobot.shaping.SensitivityCurve`, a sequence of them (labelled
            by their shaper's kind) or a mapping label -> curve.
        ax: Axes to draw in (default: a new figure).
        title: Title (default: the damping ratio and tolerance of the curves).
        operating_range_ratio: Optional (low, high) frequency ratios shaded as the range
            the mode's frequency is expected in (poses, payloads).
        max_percent: Top of the V axis [%] (e.g. 12 to see the humps of EI shapers).
        legend: Draw the legend (label, delay in design periods T, band half-width).

    Returns:
        The ``matplotlib.figure.Figure``.
    """
    import matplotlib.pyplot as plt

    items = _labelled(curves)
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    else:
        fig = ax.figure
    if operating_range_ratio is not None:
        low, high = (float(x) for x in operating_range_ratio)
        ax.axvspan(low, high, color="#dddddd", zorder=0, label=f"operating range {low:.2f}-{high:.2f}")
    tolerances = sorted({float(c.tolerance) for _, c in items})
    for tol in tolerances:
        ax.axhline(100 * tol, color="0.3", lw=0.9, ls="--", zorder=1)
        ax.annotate(f"{100 * tol:g} %", (1.0, 100 * tol), xycoords=("axes fraction", "data"), xytext=(-4, 3),
                    textcoords="offset points", ha="right", va="bottom", fontsize=9, color="0.3")
    n = len(items)
    top = float(max_percent)
    if not top > 0:
        raise InputError(f"plot_sensitivity: max_percent = {max_percent!r} must be > 0 (the top of the V axis [%])")
    step = 0.035 * top
    for i, (label, curve) in enumerate(items):
        r, v = np.asarray(curve.frequency_ratios), 100 * np.asarray(curve.residual)
        width = float(curve.insensitivity)
        text = f"{label}: delay {curve.shaper.duration_s * curve.reference_frequency_hz:.2g} T, band ±{50 * width:.1f} %" \
            if width > 0 else f"{label}: no band"
        (line,) = ax.plot(r, v, lw=1.8, label=text, zorder=3)
        if width > 0:  # the band as a bar under the curves, one row per curve
            y = -step * (i + 1)
            ax.plot([curve.band_low_ratio, curve.band_high_ratio], [y, y], color=line.get_color(), lw=4,
                    solid_capstyle="butt", zorder=3)
    ax.set_xlim(float(min(np.min(c.frequency_ratios) for _, c in items)), float(max(np.max(c.frequency_ratios) for _, c in items)))
    ax.set_ylim(-step * (n + 0.8), 1.02 * top)
    ax.set_yticks([t for t in ax.get_yticks() if 0 <= t <= top])  # none under the band bars
    ax.set_xlabel("mode frequency / design frequency  [-]")
    ax.set_ylabel("residual vibration V [% of unshaped]")
    ax.grid(True, lw=0.4, alpha=0.6)
    if title is None:
        zetas = sorted({float(c.damping_ratio) for _, c in items})
        title = "Sensitivity of input shapers (ζ = " + ", ".join(f"{z:g}" for z in zetas) + \
            "; bars: band where V ≤ " + ", ".join(f"{100 * t:g} %" for t in tolerances) + ")"
    ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(loc="upper center", fontsize=9, ncol=2, framealpha=0.95)
    return fig
