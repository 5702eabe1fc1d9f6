"""Figures written atomically (through :func:`cmrobot.io.atomic_path`): a figure file
appears complete or not at all, and an existing one is left as it was on error; and
figures turned into PNG bytes for the reports (:func:`png_bytes`)."""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

from cmrobot.errors import InputError
from cmrobot.io import atomic_path

__all__ = ["png_bytes", "save_figure"]


def save_figure(fig, path, dpi: float = 150, **savefig_kwargs) -> Path:
    """Save a matplotlib figure to ``path`` atomically; the format comes from the suffix.

    Args:
        fig: A ``matplotlib.figure.Figure`` (an ``Axes`` is accepted: its figure is saved).
        path: Target file; its suffix (``.png``, ``.pdf``, ``.svg``, ...) picks the format.
        dpi: Resolution [dots per inch] of raster formats.
        **savefig_kwargs: Passed to ``Figure.savefig`` (e.g. ``bbox_inches="tight"``).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        ValueError: no suffix, or a format matplotlib cannot write (nothing is created).
    """
    if not hasattr(fig, "savefig"):
        fig = fig.figure
    path = Path(path)
    fmt = path.suffix[1:].lower()
    if not fmt:
        raise InputError(f"cannot tell the figure format of {str(path)!r}: give the file a suffix such as .png or .pdf")
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise InputError(f"unknown figure format {fmt!r} of {str(path)!r}; matplotlib writes: {', '.join(sorted(supported))}")
    if "format" in savefig_kwargs:
        raise TypeError("save_figure takes the format from the file suffix; do not pass format=")
    with atomic_path(path, what="figure file") as tmp:
        with open(tmp, "wb") as handle:
            fig.savefig(handle, format=fmt, dpi=dpi, **savefig_kwargs)
    return path


def png_bytes(figures: Mapping, *, dpi: float) -> dict[str, bytes]:
    """``{name: PNG bytes}`` of ``{name: matplotlib figure}`` at ``dpi`` [dots per inch]; each
    figure is closed once drawn (a report's figures do not pile up in pyplot's registry)."""
    import matplotlib.pyplot as plt

    out = {}
    for name, fig in figures.items():
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=dpi)
        plt.close(fig)
        out[name] = buffer.getvalue()
    return out
