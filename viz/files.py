"""Atomic file output: figures and text pages appear complete or not at all.

Each writer puts the content in a temporary file in the *same* folder as the target
(so the final ``os.replace`` is an atomic rename on one file system), flushes and fsyncs
it, then renames it over the target. On any error the temporary file is removed and an
existing target is left as it was.
"""

from __future__ import annotations

from pathlib import Path

from cmrobot.errors import InputError
from cmrobot.io import atomic_path

__all__ = ["atomic_write_bytes", "atomic_write_text", "save_figure"]


def _atomic_write(path, write) -> Path:
    """Call ``write(binary_file)`` on a temporary file next to ``path``, then rename it to
    ``path`` (:func:`cmrobot.io.atomic_path`: nothing is left behind on error)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as handle:
            write(handle)
    return path


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path`` as a :class:`~pathlib.Path`."""
    return _atomic_write(path, lambda handle: handle.write(data))


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns ``path`` as a :class:`~pathlib.Path`."""
    data = text.encode(encoding)
    return _atomic_write(path, lambda handle: handle.write(data))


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
    return _atomic_write(path, lambda handle: fig.savefig(handle, format=fmt, dpi=dpi, **savefig_kwargs))
