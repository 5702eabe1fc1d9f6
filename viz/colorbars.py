"""Colour scales on round numbers: contour levels and colour-bar ticks of every map figure.

A colour bar whose ticks are ``linspace(min, max)`` reads 10.238, 11.375, ...; these helpers
put the levels and the ticks on multiples of 1, 2, 2.5 or 5 times a power of ten instead.
"""

from __future__ import annotations

import numpy as np

__all__ = ["NICE_STEPS", "add_colorbar", "nice_levels"]

#: Tick and level steps allowed, times a power of ten.
NICE_STEPS = (1, 2, 2.5, 5, 10)
#: Colour-bar ticks asked for (at most; MaxNLocator may give fewer).
_COLORBAR_TICKS = 6


def nice_levels(values, n_levels: int = 20) -> np.ndarray | None:
    """Contour levels on round numbers covering the finite ``values`` (about ``n_levels`` of them).

    Returns ``None`` when fewer than two distinct finite values are given (then the caller
    lets matplotlib choose, or draws cells instead of contours).
    """
    from matplotlib.ticker import MaxNLocator

    finite = np.asarray(values, float)
    finite = finite[np.isfinite(finite)]
    if finite.size < 2 or np.ptp(finite) == 0:
        return None
    levels = MaxNLocator(nbins=n_levels, steps=list(NICE_STEPS)).tick_values(float(finite.min()), float(finite.max()))
    # MaxNLocator may stop one step short of the extremes: extend to cover them
    step = float(levels[1] - levels[0])
    while levels[0] > finite.min():
        levels = np.concatenate([[levels[0] - step], levels])
    while levels[-1] < finite.max():
        levels = np.concatenate([levels, [levels[-1] + step]])
    return levels


def add_colorbar(fig, mappable, ax, label: str):
    """``fig.colorbar(mappable, ax=ax, label=label)`` with its ticks on round values."""
    from matplotlib.ticker import MaxNLocator

    return fig.colorbar(mappable, ax=ax, label=label, ticks=MaxNLocator(nbins=_COLORBAR_TICKS, steps=list(NICE_STEPS)))
