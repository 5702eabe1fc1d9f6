"""Atomic output: save_figure and atomic_write_text leave a complete file or nothing."""

from __future__ import annotations

import os
import stat

import pytest
from matplotlib.figure import Figure

import cmrobot
from cmrobot import viz


def _figure():
    fig = Figure(figsize=(2, 1.5))
    fig.add_subplot().plot([0, 1], [0, 1])
    return fig


def _entries(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_save_figure_writes_the_format_of_the_suffix(tmp_path, suffix, magic):
    path = tmp_path / f"fig{suffix}"
    out = viz.save_figure(_figure(), path, dpi=50)
    assert out == path
    assert path.read_bytes().startswith(magic)
    assert _entries(tmp_path) == [path.name]  # no temporary file left


def test_save_figure_accepts_an_axes_and_str_path(tmp_path):
    ax = _figure().axes[0]
    viz.save_figure(ax, str(tmp_path / "ax.png"), dpi=40)
    assert _entries(tmp_path) == ["ax.png"]


def test_save_figure_gives_default_permissions(tmp_path):
    path = viz.save_figure(_figure(), tmp_path / "mode.png", dpi=40)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask


def test_save_figure_replaces_an_existing_file(tmp_path):
    path = tmp_path / "fig.png"
    path.write_bytes(b"old")
    viz.save_figure(_figure(), path, dpi=40)
    assert path.read_bytes().startswith(b"\x89PNG")
    assert _entries(tmp_path) == ["fig.png"]


@pytest.mark.parametrize("name", ["fig.unknownext", "fig"])
def test_save_figure_bad_suffix_creates_nothing(tmp_path, name):
    with pytest.raises(ValueError):
        viz.save_figure(_figure(), tmp_path / name)
    assert _entries(tmp_path) == []


def test_save_figure_error_while_writing_leaves_nothing_and_keeps_the_old_file(tmp_path):
    path = tmp_path / "fig.png"
    path.write_bytes(b"old")
    with pytest.raises(TypeError):
        viz.save_figure(_figure(), path, not_a_savefig_option=1)
    assert path.read_bytes() == b"old"
    assert _entries(tmp_path) == ["fig.png"]


def test_save_figure_missing_folder(tmp_path):
    with pytest.raises(cmrobot.InputError, match="does not exist"):
        viz.save_figure(_figure(), tmp_path / "missing" / "fig.png")
    assert _entries(tmp_path) == []


def test_png_bytes_draws_and_closes_each_figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmrobot.viz import png_bytes

    figs = {"a.png": plt.figure(figsize=(2, 1)), "b.png": plt.figure(figsize=(1, 1))}
    before = len(plt.get_fignums())
    out = png_bytes(figs, dpi=50)
    assert list(out) == ["a.png", "b.png"] and all(v.startswith(b"\x89PNG\r\n\x1a\n") for v in out.values())
    assert len(plt.get_fignums()) == before - 2  # closed once drawn
    # the size in pixels is the figure's inches x dpi (a PNG's IHDR holds width and height)
    assert int.from_bytes(out["a.png"][16:20], "big") == 100 and int.from_bytes(out["a.png"][20:24], "big") == 50
