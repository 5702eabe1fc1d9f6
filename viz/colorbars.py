"""Colour scales on round numbers: contour levels and colour-bar ticks of every map figure.

A colour bar whose ticks are ``linspace(min, max)`` reads 10.238, 11.375, ...; these helpers
put the levels and the ticks on multiples of 1, 2, 2.5 or 5 times a power of ten instead.

:func:`colorbar_panels` lays out a grid of map panels, each with its colour bar, on fixed
margins in inches: matplotlib's constrained layout measured every tick label of the 16
axes of a dynamics-map figure twice before drawing it (0.6 s of its 1.3 s of savefig), for
a layout that is the same for every map (the panels' axes are the same angles; only the
colour bars' numbers change, and their margin holds seven characters).
"""

from __future__ import annotations

import numpy as np

__all__ = ["NICE_STEPS", "PANEL_MARGINS_IN", "add_colorbar", "colorbar_panels", "nice_levels"]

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


def add_colorbar(fig, mappable, ax, label: str, *, cax=None):
    """``fig.colorbar(mappable, ax=ax, label=label)`` with its ticks on round values (in ``cax``
    when given, e.g. from :func:`colorbar_panels`)."""
    from matplotlib.ticker import MaxNLocator

    ticks = MaxNLocator(nbins=_COLORBAR_TICKS, steps=list(NICE_STEPS))
    if cax is not None:
        return fig.colorbar(mappable, cax=cax, label=label, ticks=ticks)
    return fig.colorbar(mappable, ax=ax, label=label, ticks=ticks)


#: Margins of :func:`colorbar_panels` [in]: left of a panel (its y tick labels and label),
#: between a panel and its colour bar, the colour bar's width, right of it (its tick labels,
#: up to seven characters, and its label), above a panel (its title), below it (x tick
#: labels and label), and the figure's title at the top.
PANEL_MARGINS_IN = {"left": 0.72, "gap": 0.1, "bar": 0.15, "right": 0.86, "top": 0.3, "bottom": 0.56, "suptitle": 0.32}


def colorbar_panels(fig, rows: int, cols: int, *, suptitle_in: float | None = None):
    """``(axes, colour-bar axes)``, each a (rows, cols) array: a grid of map panels filling
    ``fig`` on the fixed margins :data:`PANEL_MARGINS_IN` (the figure title's margin
    ``suptitle_in`` [in] when given), each panel with the axes of its colour bar to its right
    (for :func:`add_colorbar`'s ``cax``)."""
    import numpy as np

    m = dict(PANEL_MARGINS_IN, **({} if suptitle_in is None else {"suptitle": suptitle_in}))
    width_in, height_in = fig.get_size_inches()
    cell_w, cell_h = width_in / cols, (height_in - m["suptitle"]) / rows
    panel_w, panel_h = cell_w - m["left"] - m["gap"] - m["bar"] - m["right"], cell_h - m["top"] - m["bottom"]
    if panel_w <= 0 or panel_h <= 0:
        raise ValueError(f"a {width_in:g} x {height_in:g} in figure has no room for {rows} x {cols} panels with colour bars")
    axes, bars = np.empty((rows, cols), object), np.empty((rows, cols), object)
    for row in range(rows):
        bottom = (height_in - m["suptitle"] - (row + 1) * cell_h + m["bottom"]) / height_in
        for col in range(cols):
            left = col * cell_w + m["left"]
            axes[row, col] = fig.add_axes((left / width_in, bottom, panel_w / width_in, panel_h / height_in))
            bar_left = left + panel_w + m["gap"]
            bars[row, col] = fig.add_axes((bar_left / width_in, bottom, m["bar"] / width_in, panel_h / height_in))
    return axes, bars
