"""Fixtures of the viz tests: robots A-D (compiled once per session) and a pose of each,
headless-Chromium screenshots (``chromium``) and the live Meshcat server processes
(``server_children``); the /proc listening-socket check (``listening_sockets``) is in
tests/conftest.py.

Test modules cannot ``import conftest`` reliably under ``--import-mode=importlib``, so the
shared helpers reach them only as fixtures.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import cmrobot

#: Host angles [deg] of the test pose (inside the workspace of every configuration).
HOST_DEG = (0.0, 10.0, 40.0, 0.0)


@functools.cache
def _robot(config: str):
    return cmrobot.load(config)


@functools.cache
def _pose(config: str, host_deg: tuple):
    robot = _robot(config)
    return robot.solve(np.radians(host_deg), host=True)


@pytest.fixture(scope="session")
def robot_pose():
    """``robot_pose(config, host_deg=HOST_DEG) -> (robot, pose)``, cached."""

    def make(config: str, host_deg=HOST_DEG):
        return _robot(config), _pose(config, tuple(float(v) for v in host_deg))

    return make


@pytest.fixture(scope="session")
def all_robot_poses(robot_pose):
    """[(robot, pose)] of A, B, C, D at :data:`HOST_DEG`."""
    return [robot_pose(c) for c in cmrobot.CONFIGURATIONS]


# -- headless Chromium ----------------------------------------------------------------------
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
CHROMIUM_MISSING = "chromium is not installed (CI installs the Debian package 'chromium')"
WIDTH, HEIGHT = 800, 600
BASE_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    f"--window-size={WIDTH},{HEIGHT}",
    "--virtual-time-budget=10000",
]
#: WebGL without a GPU: SwiftShader through ANGLE, opted in explicitly (recent Chromium no
#: longer falls back to it silently); the bare flags are the fallback for older builds.
#: (--use-gl=swiftshader renders no WebGL at all with Chromium 156.)
WEBGL_FLAGS = [["--use-angle=swiftshader", "--enable-unsafe-swiftshader"], []]


@dataclasses.dataclass(frozen=True)
class Chromium:
    """A headless Chromium and the window size / flags its screenshots are taken with."""

    executable: str
    width: int = WIDTH
    height: int = HEIGHT
    base_flags: tuple = tuple(BASE_FLAGS)
    #: flag sets to try in turn until WebGL draws something
    webgl_flags: tuple = tuple(tuple(f) for f in WEBGL_FLAGS)

    def render(self, html_path, png_path, profile, extra) -> np.ndarray:
        """Screenshot of ``html_path`` as an (H, W, 3) float array in [0, 1]."""
        from matplotlib.image import imread

        cmd = [self.executable, *self.base_flags, *extra, f"--user-data-dir={profile}", f"--screenshot={png_path}", html_path.as_uri()]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
        assert result.returncode == 0 and png_path.exists(), f"chromium failed ({result.returncode}): {result.stderr[-2000:]}"
        return np.asarray(imread(png_path)[..., :3], float)


@pytest.fixture(scope="session")
def chromium() -> Chromium:
    """The :class:`Chromium` screenshot helper; skips the test when chromium is not installed.

    Session-scoped, so it is set up (and skips) before any module-scoped fixture of the test.
    """
    if CHROMIUM is None:
        pytest.skip(CHROMIUM_MISSING)
    return Chromium(CHROMIUM)


def _server_children() -> list[int]:
    """PIDs of live viz Meshcat server processes started by this process."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == os.getpid() and "viz._meshcat_server" in cmdline and state != "Z":
            pids.append(int(entry.name))
    return pids


@pytest.fixture(scope="session")
def server_children():
    """``server_children() -> [pid]`` of the live Meshcat servers this process started."""
    return _server_children


def _check_layout(fig) -> None:
    """Fixed margins (no layout engine); drawn, every axes (ticks, labels, titles and legends
    included) and the figure's title lie inside the canvas, none over another (half a pixel:
    rounding of touching edges)."""
    assert fig.get_layout_engine() is None
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes] + [fig._suptitle.get_window_extent(renderer)]
    for k, box in enumerate(boxes):
        assert fig.bbox.x0 - 0.5 <= box.x0 and box.x1 <= fig.bbox.x1 + 0.5 and fig.bbox.y0 - 0.5 <= box.y0 and box.y1 <= fig.bbox.y1 + 0.5
        for other in boxes[k + 1:]:
            assert min(box.x1, other.x1) - max(box.x0, other.x0) <= 0.5 or min(box.y1, other.y1) - max(box.y0, other.y0) <= 0.5


@pytest.fixture()
def check_layout():
    """``check_layout(fig)``: the figure laid out once, nothing over another or off the canvas."""
    return _check_layout
