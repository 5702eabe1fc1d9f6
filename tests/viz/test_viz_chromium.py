"""The exported static page really draws the robot: render it in headless Chromium.

The page of configuration D is rendered twice with the same camera, background and grid:
once as exported, once with the robot deleted from the scene. The robot's link colours
(blue arms rgba 0.2 0.45 0.8, red motors 0.85 0.2 0.15 and chain B 0.85 0.25 0.25) must
cover a meaningful part of the first screenshot and be absent from the second, and the two
must differ where the robot is.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

import viz

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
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

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (CI installs the Debian package 'chromium')")


def render(html_path, png_path, profile, extra) -> np.ndarray:
    """Screenshot of ``html_path`` as an (H, W, 3) float array in [0, 1]."""
    cmd = [CHROMIUM, *BASE_FLAGS, *extra, f"--user-data-dir={profile}", f"--screenshot={png_path}", html_path.as_uri()]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert result.returncode == 0 and png_path.exists(), f"chromium failed ({result.returncode}): {result.stderr[-2000:]}"
    image = imread(png_path)
    return np.asarray(image[..., :3], float)


def colour_masks(img: np.ndarray) -> dict[str, np.ndarray]:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return {
        "blue": (b - r > 0.25) & (b - g > 0.1),  # host arms 0.2 0.45 0.8 (shaded)
        "red": (r - g > 0.35) & (r - b > 0.35),  # motors, chain B
    }


def test_static_page_draws_the_robot(tmp_path, robot_pose):
    robot, pose = robot_pose("D")
    page = viz.export_static_html(robot, pose, tmp_path / "robot.html")
    # the same scene without the robot: same camera / background / grid
    vis = viz.start_visualizer()
    try:
        viz.show_pose(robot, pose, vis=vis)
        vis["cmrobot"].delete()
        empty = viz.atomic_write_text(tmp_path / "empty.html", vis.static_html())
    finally:
        viz.close_visualizer(vis)

    attempts = []
    for extra in WEBGL_FLAGS:
        img = render(page, tmp_path / f"robot{len(attempts)}.png", tmp_path / f"profile{len(attempts)}", extra)
        counts = {k: int(v.sum()) for k, v in colour_masks(img).items()}
        attempts.append((extra, counts))
        if counts["blue"] > 3000:
            break
    else:
        pytest.fail(f"no WebGL rendering of the robot with any flag set: {attempts}")
    assert img.shape == (HEIGHT, WIDTH, 3)
    blank = render(empty, tmp_path / "empty.png", tmp_path / "profile_empty", extra)
    robot_px = {k: int(v.sum()) for k, v in colour_masks(img).items()}
    empty_px = {k: int(v.sum()) for k, v in colour_masks(blank).items()}
    changed = np.any(np.abs(img - blank) > 0.1, axis=-1)
    print(f"flags {extra}: robot page {robot_px}, empty page {empty_px}, changed pixels {int(changed.sum())}")

    total = WIDTH * HEIGHT
    assert robot_px["blue"] > 0.01 * total  # > 4800 px of arm blue
    assert robot_px["red"] > 0.002 * total  # > 960 px of motor / chain-B red
    assert empty_px["blue"] < 0.05 * robot_px["blue"]
    assert empty_px["red"] < 0.05 * robot_px["red"]
    assert changed.sum() > 0.03 * total
    # the camera is aimed at the robot: what changed is spread around the middle of the view
    rows, cols = np.nonzero(changed)
    assert 0.25 * HEIGHT < rows.mean() < 0.75 * HEIGHT
    assert 0.25 * WIDTH < cols.mean() < 0.75 * WIDTH
    assert np.ptp(cols) > 0.4 * WIDTH
