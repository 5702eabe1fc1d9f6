"""The Meshcat server listens on 127.0.0.1 only, is stopped after use, and pages are atomic.

The listening sockets of a process are read from /proc by the ``listening_sockets`` fixture
(conftest.py).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from cmrobot import viz
from cmrobot.viz import meshcat_view


def _port(url: str) -> int:
    return int(re.search(r":(\d+)(/|$)", url).group(1))


@pytest.fixture
def vis():
    v = viz.start_visualizer()
    yield v
    viz.close_visualizer(v)


def test_server_listens_on_loopback_only(vis, listening_sockets):
    web_url, zmq_url = vis.url(), vis.window.zmq_url
    assert web_url.startswith("http://127.0.0.1:") and web_url.endswith("/static/")
    assert zmq_url.startswith("tcp://127.0.0.1:")
    proc = vis.window.server_proc
    sockets = listening_sockets(proc.pid)
    assert {port for _, port in sockets} == {_port(web_url), _port(zmq_url)}
    assert {address for address, _ in sockets} == {"127.0.0.1"}, sockets  # no 0.0.0.0, no [::]


def test_close_stops_the_server(robot_pose, listening_sockets, server_children):
    robot, pose = robot_pose("A")
    v = viz.show_pose(robot, pose)  # starts its own server
    proc = v.window.server_proc
    ports = {p for _, p in listening_sockets(proc.pid)}
    assert proc.poll() is None and len(ports) == 2
    viz.close_visualizer(v)
    assert proc.returncode == 0  # exited by itself when its stdin closed
    viz.close_visualizer(v)  # idempotent
    assert proc.pid not in server_children()
    assert proc.pid not in meshcat_view._SERVERS


def test_show_pose_fills_the_scene(vis, robot_pose):
    robot, pose = robot_pose("D")
    assert viz.show_pose(robot, pose, vis=vis) is vis
    html = vis.static_html()
    assert html.count("viewer.handle_command_bytearray") > 50  # visuals + points + motors + camera
    with pytest.raises(ValueError, match="nq"):
        viz.show_pose(robot, np.zeros(3), vis=vis)


def test_static_html_is_self_contained_and_leaves_no_server(robot_pose, server_children):
    robot, pose = robot_pose("D")
    before = server_children()
    html = viz.static_html(robot, pose)
    assert html.lstrip().startswith("<!DOCTYPE html>")
    assert "MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", html)  # everything inline
    assert server_children() == before
    assert not meshcat_view._SERVERS


def test_export_static_html_is_atomic(tmp_path, robot_pose, server_children):
    robot, pose = robot_pose("D")
    path = viz.export_static_html(robot, pose, tmp_path / "pose.html")
    assert path == tmp_path / "pose.html"
    assert "MeshCat.Viewer" in path.read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pose.html"]
    # an error while building the page: the old file stays, nothing else is written, no server left
    with pytest.raises(ValueError):
        viz.export_static_html(robot, np.zeros(2), tmp_path / "pose.html")
    assert "MeshCat.Viewer" in path.read_text(encoding="utf-8")
    with pytest.raises(ValueError):
        viz.export_static_html(robot, np.zeros(2), tmp_path / "other.html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pose.html"]
    assert not meshcat_view._SERVERS and not server_children()


def test_server_exits_when_its_parent_dies(tmp_path):
    """A parent killed without cleanup (os._exit skips atexit) does not leave the server running."""
    import subprocess
    import sys
    import time

    code = "import os\nfrom cmrobot import viz\nv = viz.start_visualizer(quiet=True)\nprint(v.window.server_proc.pid, flush=True)\nos._exit(0)\n"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60, check=True)
    pid = int(out.stdout.split()[-1])
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            break  # gone
        if state in ("Z", "X"):
            break  # exited (a zombie waiting for its new parent to reap it)
        time.sleep(0.05)
    else:
        os.kill(pid, 9)
        pytest.fail(f"meshcat server {pid} still running after its parent died")
