"""The exported static page really draws the robot: render it in headless Chromium.

The page of configuration D is rendered twice with the same camera, background and grid:
once as exported, once with the robot deleted from the scene. The robot's link colours
(blue arms rgba 0.2 0.45 0.8, red motors 0.85 0.2 0.15 and chain B 0.85 0.25 0.25) must
cover a meaningful part of the first screenshot and be absent from the second, and the two
must differ where the robot is.

Chromium, its window size and flags come from the ``chromium`` fixture (conftest.py), which
skips the test when chromium is not installed.
"""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot import viz
from cmrobot.io import write_text


def colour_masks(img: np.ndarray) -> dict[str, np.ndarray]:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return {
        "blue": (b - r > 0.25) & (b - g > 0.1),  # host arms 0.2 0.45 0.8 (shaded)
        "red": (r - g > 0.35) & (r - b > 0.35),  # motors, chain B
    }


def test_static_page_draws_the_robot(chromium, tmp_path, robot_pose):
    WIDTH, HEIGHT = chromium.width, chromium.height
    robot, pose = robot_pose("D")
    page = viz.export_static_html(robot, pose, tmp_path / "robot.html")
    # the same scene without the robot: same camera / background / grid
    vis = viz.start_visualizer()
    try:
        viz.show_pose(robot, pose, vis=vis)
        vis["cmrobot"].delete()
        empty = write_text(tmp_path / "empty.html", vis.static_html())
    finally:
        viz.close_visualizer(vis)

    attempts = []
    for extra in chromium.webgl_flags:
        img = chromium.render(page, tmp_path / f"robot{len(attempts)}.png", tmp_path / f"profile{len(attempts)}", extra)
        counts = {k: int(v.sum()) for k, v in colour_masks(img).items()}
        attempts.append((extra, counts))
        if counts["blue"] > 3000:
            break
    else:
        pytest.fail(f"no WebGL rendering of the robot with any flag set: {attempts}")
    assert img.shape == (HEIGHT, WIDTH, 3)
    blank = chromium.render(empty, tmp_path / "empty.png", tmp_path / "profile_empty", extra)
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
