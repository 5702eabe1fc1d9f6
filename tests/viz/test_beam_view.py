"""Animated beam mode shapes in Meshcat: the numbers, the page, the server, the pixels.

* :func:`viz.beam_view.mode_node_positions` is checked against ``modal.modes_full`` directly.
* The exported page of configuration D is written atomically, holds the animation (decoded
  from its msgpack commands) and the animation's keys equal the computed node positions.
* The visualizer's server listens on 127.0.0.1 only (from /proc) and is gone afterwards.
* Rendered in headless Chromium (the ``chromium`` fixture of conftest.py, also used by
  test_viz_chromium.py) the page shows the magenta beam tubes, which the same scene without
  the beam does not.
"""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

import cmrobot
from cmrobot import viz
from cmrobot.dynamics.vibration import natural_frequencies
from cmrobot.io import write_text
from cmrobot.viz import beam_view, meshcat_view

N_MODES = 4


@pytest.fixture(scope="module")
def robot_modes(robot_pose):
    robot, pose = robot_pose("D")
    return robot, natural_frequencies(robot, pose, n_modes=N_MODES)


# -- helpers --------------------------------------------------------------------------------


def page_commands(html: str) -> list[dict]:
    """The Meshcat commands embedded in a static page, decoded from base64 msgpack."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def animation_tracks(html: str) -> dict[str, dict[str, np.ndarray]]:
    """path -> track name ("position", ...) -> (n_keys, k) values, plus "time" -> (n_keys,)."""
    anims = [c for c in page_commands(html) if c.get("type") == "set_animation"]
    assert len(anims) == 1, f"{len(anims)} set_animation commands"
    out = {}
    for entry in anims[0]["animations"]:
        tracks = {}
        for track in entry["clip"]["tracks"]:
            keys = track["keys"]
            tracks[track["name"].lstrip(".")] = np.array([k["value"] for k in keys], float)
            tracks["time"] = np.array([k["time"] for k in keys], float)
        tracks["fps"] = entry["clip"]["fps"]
        out[entry["path"]] = tracks
    return out


# -- the numbers ----------------------------------------------------------------------------
def test_mode_node_positions_scale_the_mode_shape(robot_modes):
    _, modes = robot_modes
    beam = modes.beam
    xyz = np.array([n.xyz_m for n in beam.frame.nodes])
    full = np.asarray(modes.modal.modes_full)
    assert full.shape == (6 * len(beam.frame.nodes), N_MODES)
    for k in range(N_MODES):
        u = full[:, k].reshape(-1, 6)[:, :3]  # ux, uy, uz of every node
        peak = np.linalg.norm(u, axis=1).max()
        for scale in (0.15, 0.02):
            at0 = beam_view.mode_node_positions(modes, k, scale, 0.0)
            disp = at0 - xyz
            norms = np.linalg.norm(disp, axis=1)
            assert norms.max() == pytest.approx(scale, rel=1e-12)
            # the node of largest |u| in modes_full (a hinge's two nodes tie) moves exactly scale_m
            assert norms[np.argmax(np.linalg.norm(u, axis=1))] == pytest.approx(scale, rel=1e-12)
            np.testing.assert_allclose(disp, u * (scale / peak), rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(beam_view.mode_node_positions(modes, k, scale, np.pi) - xyz, -disp, atol=1e-12)
            np.testing.assert_allclose(beam_view.mode_node_positions(modes, k, scale, np.pi / 2), xyz, atol=1e-12)
            np.testing.assert_allclose(beam_view.mode_node_positions(modes, k, scale, np.pi / 3) - xyz, 0.5 * disp, atol=1e-12)
    np.testing.assert_array_equal(beam_view.mode_translations(modes, 1), full[:, 1].reshape(-1, 6)[:, :3])
    for bad in (-1, N_MODES, 1.0, True):
        with pytest.raises(ValueError, match="mode_index"):
            beam_view.mode_node_positions(modes, bad)
    for bad in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="scale_m"):
            beam_view.mode_node_positions(modes, 0, bad)


# -- the page -------------------------------------------------------------------------------
def test_export_writes_the_animated_mode_page(tmp_path, robot_modes, server_children):
    robot, modes = robot_modes
    beam = modes.beam
    before = server_children()
    frames, fps, scale, mode = 12, 24, 0.1, 1
    path = beam_view.export_beam_mode_html(modes, tmp_path / "mode.html", mode, robot=robot, scale_m=scale, frames=frames, fps=fps)
    assert path == tmp_path / "mode.html"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mode.html"]  # no temporary file left
    html = path.read_text(encoding="utf-8")
    assert html.lstrip().startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", html)  # self-contained
    freq = float(modes.modal.frequencies_hz[mode])
    assert f"<title>Configuration D, mode {mode + 1}: {freq:.2f} Hz</title>" in html
    assert f"mode {mode + 1}: {freq:.2f} Hz</div>" in html
    assert server_children() == before and not meshcat_view._SERVERS

    tracks = animation_tracks(html)
    n_el = len(beam.frame.elements)
    prefix = f"/meshcat/{beam_view.BEAM_NODE}"
    element_paths = [f"{prefix}/elements/{k:03d}" for k in range(n_el)]
    assert set(tracks) == set(element_paths) | {f"{prefix}/end"}
    phases = 2 * np.pi * np.arange(frames + 1) / frames
    expected = np.stack([beam_view.mode_node_positions(modes, mode, scale, ph) for ph in phases])
    end = tracks[f"{prefix}/end"]
    assert end["fps"] == fps
    np.testing.assert_array_equal(end["time"], np.arange(frames + 1))
    np.testing.assert_allclose(end["position"], expected[:, beam.end_node], atol=1e-12)
    rest_end = beam.frame.nodes[beam.end_node].xyz_m
    # the end point swings through +-its share of the scale, back where it started after one period
    np.testing.assert_allclose(end["position"][0], end["position"][-1], atol=1e-12)
    np.testing.assert_allclose(end["position"][frames // 2] - rest_end, -(end["position"][0] - rest_end), atol=1e-12)
    # every tube sits on its element's nodes: midpoint, length, direction
    largest = 0.0
    for k, element in enumerate(beam.frame.elements):
        tr = tracks[element_paths[k]]
        assert tr["position"].shape == (frames + 1, 3) and tr["quaternion"].shape == (frames + 1, 4)
        p, q = expected[:, element.node_i], expected[:, element.node_j]
        np.testing.assert_allclose(tr["position"], 0.5 * (p + q), atol=1e-12)
        np.testing.assert_allclose(tr["scale"][:, 1], np.linalg.norm(q - p, axis=1), atol=1e-12)
        x, y, z, w = tr["quaternion"].T  # rotated +y axis = second column of R(q)
        axis = np.stack([2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)], axis=1)
        np.testing.assert_allclose(axis, (q - p) / np.linalg.norm(q - p, axis=1)[:, None], atol=1e-9)
        rest = np.array([beam.frame.nodes[element.node_i].xyz_m, beam.frame.nodes[element.node_j].xyz_m])
        largest = max(largest, np.linalg.norm(p - rest[0], axis=1).max(), np.linalg.norm(q - rest[1], axis=1).max())
    assert largest == pytest.approx(scale, rel=1e-9)  # the node that moves most moves scale_m
    # the robot visuals are in the scene, translucent
    commands = page_commands(html)
    colours = [c for c in commands if c.get("type") == "set_property" and c.get("property") == "color"]
    assert colours and all(c["path"].startswith(f"/meshcat/{meshcat_view.ROOT_NODE}/visuals/") for c in colours)
    assert all(c["value"][3] == beam_view.ROBOT_OPACITY for c in colours)
    drawn = {c["path"] for c in commands if c.get("type") == "set_object"}
    assert {c["path"] for c in colours} <= drawn  # the translucency is set on the visuals themselves


def test_export_error_leaves_nothing(tmp_path, robot_modes, server_children):
    robot, modes = robot_modes
    path = beam_view.export_beam_mode_html(modes, tmp_path / "mode.html", show_robot=False, frames=4)
    old = path.read_bytes()
    with pytest.raises(ValueError, match="mode_index"):
        beam_view.export_beam_mode_html(modes, path, mode_index=N_MODES, show_robot=False)
    with pytest.raises(ValueError, match="frames"):
        beam_view.export_beam_mode_html(modes, tmp_path / "other.html", frames=1, show_robot=False)
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mode.html"]
    assert not meshcat_view._SERVERS and not server_children()


def test_live_visualizer_binds_loopback_only(robot_modes, listening_sockets, server_children):
    robot, modes = robot_modes
    with pytest.raises(cmrobot.InputError, match="needs robot="):  # not reloaded from the name (its parameters would be lost)
        beam_view.show_beam_mode(modes)
    vis = beam_view.show_beam_mode(modes, robot=robot)  # its own server
    try:
        proc = vis.window.server_proc
        web_url, zmq_url = vis.url(), vis.window.zmq_url
        assert web_url.startswith("http://127.0.0.1:") and zmq_url.startswith("tcp://127.0.0.1:")
        sockets = listening_sockets(proc.pid)
        ports = {int(re.search(r":(\d+)(/|$)", u).group(1)) for u in (web_url, zmq_url)}
        assert {port for _, port in sockets} == ports
        assert {address for address, _ in sockets} == {"127.0.0.1"}, sockets  # no 0.0.0.0, no [::]
        html = vis.static_html()
        assert len(animation_tracks(html)) == len(modes.beam.frame.elements) + 1
        assert any(c.get("type") == "set_object" and "/visuals/" in c.get("path", "") for c in page_commands(html))
    finally:
        viz.close_visualizer(vis)
    assert proc.returncode == 0 and proc.pid not in server_children()


def test_response_animation_follows_the_history(robot_modes):
    _, modes = robot_modes
    beam = modes.beam
    t = np.linspace(0.0, 0.2, 201)
    shape = np.asarray(modes.modal.modes_full)[:, 0]
    history = np.outer(np.exp(-5 * t) * np.cos(2 * np.pi * 10 * t), 0.01 * shape / np.abs(shape).max())
    vis = viz.start_visualizer(quiet=True)
    try:
        beam_view.show_beam_response(beam, history, t, vis=vis, magnification=20.0, fps=25, slowdown=4.0, max_frames=51)
        tracks = animation_tracks(vis.static_html())
        with pytest.raises(ValueError, match="shape"):
            beam_view.show_beam_response(beam, history[:, :-6], t, vis=vis)
    finally:
        viz.close_visualizer(vis)
    end = tracks[f"/meshcat/{beam_view.BEAM_NODE}/end"]
    keys = np.arange(0, 201, 4)  # 51 evenly spaced samples of 201
    np.testing.assert_allclose(end["time"], t[keys] * 4.0 * 25, atol=1e-9)
    rest = beam.frame.nodes[beam.end_node].xyz_m
    expected = rest + 20.0 * history[keys].reshape(len(keys), -1, 6)[:, beam.end_node, :3]
    np.testing.assert_allclose(end["position"], expected, atol=1e-12)


# -- the pixels -----------------------------------------------------------------------------
def magenta(img: np.ndarray) -> np.ndarray:
    """The beam tubes' colour (0.8, 0.1, 0.85), also seen through the translucent robot."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r - g > 0.25) & (b - g > 0.25)


def test_mode_page_draws_the_beam_in_chromium(chromium, tmp_path, robot_modes):
    WIDTH, HEIGHT = chromium.width, chromium.height
    robot, modes = robot_modes
    page = beam_view.export_beam_mode_html(modes, tmp_path / "mode.html", 0, robot=robot, play=False)
    vis = viz.start_visualizer(quiet=True)  # the same scene without the beam
    try:
        beam_view.show_beam_mode(modes, 0, vis=vis, robot=robot, play=False)
        vis[beam_view.BEAM_NODE].delete()
        empty = write_text(tmp_path / "empty.html", vis.static_html())
    finally:
        viz.close_visualizer(vis)

    attempts = []
    for extra in chromium.webgl_flags:
        img = chromium.render(page, tmp_path / f"mode{len(attempts)}.png", tmp_path / f"profile{len(attempts)}", extra)
        attempts.append((extra, int(magenta(img).sum())))
        if attempts[-1][1] > 2000:
            break
    else:
        pytest.fail(f"no WebGL rendering of the beam with any flag set: {attempts}")
    blank = chromium.render(empty, tmp_path / "empty.png", tmp_path / "profile_empty", extra)
    beam_px, empty_px = int(magenta(img).sum()), int(magenta(blank).sum())
    print(f"flags {extra}: beam page {beam_px} magenta px, empty page {empty_px}")
    total = WIDTH * HEIGHT
    assert img.shape == (HEIGHT, WIDTH, 3)
    assert beam_px > 0.01 * total
    assert empty_px < 0.02 * beam_px
    # the robot is drawn in both (its blue arms), the beam only in the first
    blue = lambda im: (im[..., 2] - im[..., 0] > 0.2) & (im[..., 2] - im[..., 1] > 0.1)  # noqa: E731
    assert blue(blank).sum() > 0.005 * total
    rows, cols = np.nonzero(magenta(img))
    assert np.ptp(cols) > 0.3 * WIDTH and np.ptp(rows) > 0.3 * HEIGHT  # the frame, not a speck
