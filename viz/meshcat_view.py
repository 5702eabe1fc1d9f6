"""3-D views of a robot pose in Meshcat (Pinocchio's ``MeshcatVisualizer``).

Every Meshcat server this module starts listens on ``127.0.0.1`` only: meshcat 0.3.2's
own ``meshcat.Visualizer()`` binds its web server to every interface (``0.0.0.0`` and
``[::]``) whatever URL it prints, so the server is run through
:mod:`viz._meshcat_server` instead, which is the same bridge bound to loopback.

Typical use::

    vis = viz.show_pose(robot, pose, open_browser=True)   # interactive; server stays up
    ...
    viz.close_visualizer(vis)                             # stop the server

    viz.export_static_html(robot, pose, "pose_D.html")    # self-contained page, no server left
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import queue
import subprocess
import sys
import tempfile
import threading
import warnings
from pathlib import Path

import numpy as np

from cmrobot.errors import InputError, ViewerError
from cmrobot.io import write_text

__all__ = [
    "close_visualizer",
    "export_static_html",
    "show_pose",
    "start_visualizer",
    "static_html",
]

#: Root node of the robot in the Meshcat scene tree.
ROOT_NODE = "cmrobot"
#: Radius [m] of the spheres marking the named points.
POINT_RADIUS_M = 0.018
#: Radius [m] of the translucent red spheres around the motors.
MOTOR_RADIUS_M = 0.095
POINT_COLOR = 0x202020
MOTOR_COLOR = 0xD9331F  # rgb(0.85, 0.2, 0.12), the URDF motor colour

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_SERVERS: dict[int, subprocess.Popen] = {}
_SERVERS_LOCK = threading.Lock()


# -- the server ---------------------------------------------------------------------------
def _import_meshcat():
    """``import meshcat`` without its import-time DeprecationWarning (pyzmq's old ioloop)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"zmq\.eventloop\.ioloop is deprecated", category=DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver  # noqa: F401  (imported by meshcat.visualizer)
    return meshcat


def _read_lines(stream, out: queue.Queue, count: int) -> None:
    for _ in range(count):
        out.put(stream.readline().decode("utf-8", "replace").strip())


def _stop_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    """Stop a Meshcat server and reap it.

    Ours exits by itself when its stdin is closed; a server without that pipe (meshcat's
    own, from a bare ``meshcat.Visualizer()``) is terminated. Either is killed if it is
    still running after ``timeout_s``.
    """
    if proc.poll() is None:
        if proc.stdin is not None:
            try:
                proc.stdin.close()
            except OSError:
                pass
        else:
            proc.terminate()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        try:
            if stream is not None:
                stream.close()
        except OSError:
            pass
    with _SERVERS_LOCK:
        _SERVERS.pop(proc.pid, None)


@atexit.register
def _stop_all_servers() -> None:
    with _SERVERS_LOCK:
        procs = list(_SERVERS.values())
    for proc in procs:
        _stop_process(proc, timeout_s=2.0)


def start_visualizer(*, timeout_s: float = 30.0, quiet: bool = False):
    """Start a Meshcat server on 127.0.0.1 and return a ``meshcat.Visualizer`` connected to it.

    The server is a subprocess (``vis.window.server_proc``); stop it with
    :func:`close_visualizer` (it is also stopped at interpreter exit, and exits by itself
    when this process dies).

    Args:
        timeout_s: How long to wait for the server to report its URLs [s].
        quiet: Do not print meshcat's "You can open the visualizer ..." banner.

    Raises:
        RuntimeError: the server did not start (its stderr is included).
    """
    meshcat = _import_meshcat()
    from meshcat.visualizer import ViewerWindow

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(_PACKAGE_ROOT), env.get("PYTHONPATH", "")) if p)
    stderr_file = tempfile.TemporaryFile()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "viz._meshcat_server"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=stderr_file,
            cwd=str(_PACKAGE_ROOT),
            env=env,
        )
    except BaseException:
        stderr_file.close()
        raise
    with _SERVERS_LOCK:
        _SERVERS[proc.pid] = proc
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_read_lines, args=(proc.stdout, lines, 2), daemon=True).start()
    urls = {}
    with stderr_file:
        try:
            for _ in range(2):
                line = lines.get(timeout=timeout_s)
                key, _, value = line.partition("=")
                if key not in ("zmq_url", "web_url") or not value:
                    raise ViewerError(f"unexpected line from the meshcat server: {line!r}")
                urls[key] = value
        except (queue.Empty, RuntimeError) as exc:
            _stop_process(proc, timeout_s=1.0)
            stderr_file.seek(0)
            err = stderr_file.read().decode("utf-8", "replace").strip()
            reason = "did not report its URLs in time" if isinstance(exc, queue.Empty) else str(exc)
            raise ViewerError(f"the meshcat server {reason} (exit code {proc.returncode}); stderr:\n{err}") from None
    for key, value in urls.items():
        if "://127.0.0.1:" not in value:
            _stop_process(proc, timeout_s=1.0)
            raise ViewerError(f"the meshcat server reported {key}={value!r}, not a 127.0.0.1 address")
    try:
        with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
            window = ViewerWindow(zmq_url=urls["zmq_url"], start_server=False, server_args=[])
    except BaseException:
        _stop_process(proc, timeout_s=1.0)
        raise
    window.server_proc = proc
    return meshcat.Visualizer(window=window)


def close_visualizer(vis) -> None:
    """Disconnect ``vis`` and stop its Meshcat server subprocess, if it has one. Idempotent.

    Works for visualizers from :func:`start_visualizer` and for a bare
    ``meshcat.Visualizer()`` (meshcat 0.3.2's ``Visualizer.close()`` itself is broken:
    ``ViewerWindow`` has no ``close``).
    """
    window = vis.window
    socket = getattr(window, "zmq_socket", None)
    if socket is not None and not socket.closed:
        socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        _stop_process(proc)


# -- the scene ----------------------------------------------------------------------------
def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = np.asarray(p, float)
    return T


def _set_camera(vis, points: np.ndarray, yaw_rad: float) -> None:
    """Aim the default camera at the bounding box of ``points``, looking at the arm plane.

    meshcat 0.3.2 has no camera-target command: its orbit controls always look at the
    scene origin. The target is emulated by translating the scene (``/meshcat``, the grid
    and the axes together, so the objects keep their world coordinates relative to each
    other and to the grid) by minus the box centre, and placing the camera at an offset
    from the origin.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    size = float(max(np.linalg.norm(hi - lo), 0.5))
    normal = np.array([np.cos(yaw_rad), np.sin(yaw_rad), 0.0])  # arm plane normal
    along = np.array([-np.sin(yaw_rad), np.cos(yaw_rad), 0.0])  # reach direction
    offset = size * (0.72 * normal - 0.22 * along + 0.16 * np.array([0.0, 0.0, 1.0]))
    shift = _translation(-center)
    for node in ("/meshcat", "/Grid", "/Axes"):
        vis[node].set_transform(shift)
    # The camera sits in the frame "rotated" (three.js, y up): meshcat coordinates (x, z, -y).
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])


def _set_background(vis) -> None:
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.78, 0.8, 0.84])


def show_pose(
    robot,
    pose,
    *, vis=None,
    open_browser: bool = False,
    package_dirs=None,
    points: bool = True,
    motors: bool = True,
    camera: bool = True,
    background: bool = True,
):
    """Display ``robot`` at ``pose`` in Meshcat and return the ``meshcat.Visualizer``.

    The bodies are the URDF visuals (``pin.buildGeomFromUrdfString``) placed by Pinocchio's
    ``MeshcatVisualizer``; the named points are small dark spheres and the motors
    translucent red spheres (under ``/meshcat/cmrobot``).

    Args:
        robot: A :class:`cmrobot.Robot` (any URDF robot works; meshes need ``package_dirs``).
        pose: A :class:`cmrobot.Pose` of ``robot`` (or a full configuration vector ``q``).
        vis: An existing ``meshcat.Visualizer``; default: start one with
            :func:`start_visualizer` (stop it with :func:`close_visualizer`).
        open_browser: Open the viewer URL in a web browser.
        package_dirs: Folders searched for ``package://`` meshes.
        points, motors: Mark the named points / the motors.
        camera: Aim the default camera at the robot, looking at the arm plane (this
            translates the whole scene by minus the robot's centre, see ``_set_camera``).
        background: Replace meshcat's blue gradient by a light grey one.
    """
    import pinocchio as pin

    _import_meshcat()
    from meshcat import geometry as mg
    from pinocchio.visualize import MeshcatVisualizer

    q = np.asarray(getattr(pose, "q", pose), dtype=float)
    if q.shape != (robot.model.nq,):
        raise InputError(f"pose has {q.size} coordinates, the model needs nq = {robot.model.nq}")
    if package_dirs is None:
        visual_model = pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.GeometryType.VISUAL)
    else:
        dirs = [str(package_dirs)] if isinstance(package_dirs, (str, os.PathLike)) else [str(d) for d in package_dirs]
        visual_model = pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.GeometryType.VISUAL, package_dirs=dirs)
    started = vis is None
    if started:
        vis = start_visualizer()
    try:
        vis[ROOT_NODE].delete()
        viewer = MeshcatVisualizer(robot.model, None, visual_model)
        viewer.initViewer(viewer=vis, open=False, loadModel=False)
        viewer.loadViewerModel(rootNodeName=ROOT_NODE)
        viewer.display(q)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q)
        marked = [data.oMi[j].translation.copy() for j in range(robot.model.njoints)]
        point_names = robot.point_names() if hasattr(robot, "point_names") else []
        if points:
            for name in point_names:
                node = vis[f"{ROOT_NODE}/points/{name}"]
                node.set_object(mg.Sphere(POINT_RADIUS_M), mg.MeshLambertMaterial(color=POINT_COLOR))
                node.set_transform(_translation(data.oMf[robot.model.getFrameId(name)].translation))
        marked += [data.oMf[robot.model.getFrameId(n)].translation.copy() for n in point_names]
        motor_links = [a.motor for a in getattr(getattr(robot, "spec", None), "actuators", ()) if a.motor and robot.model.existFrame(a.motor)]
        if motors:
            for name in motor_links:
                node = vis[f"{ROOT_NODE}/motors/{name}"]
                material = mg.MeshPhongMaterial(color=MOTOR_COLOR, opacity=0.35, transparent=True)
                node.set_object(mg.Sphere(MOTOR_RADIUS_M), material)
                node.set_transform(_translation(data.oMf[robot.model.getFrameId(name)].translation))
        if camera:
            theta = getattr(pose, "host_theta_rad", None)
            yaw = float(theta[0]) if theta is not None and len(theta) else 0.0
            _set_camera(vis, np.array(marked), yaw)
        if background:
            _set_background(vis)
        if open_browser:
            vis.open()
    except BaseException:
        if started:
            close_visualizer(vis)
        raise
    return vis


def static_html(robot, pose, package_dirs=None, **show_kwargs) -> str:
    """A self-contained HTML page (three.js viewer and scene inline) of ``robot`` at ``pose``.

    Starts a private Meshcat server, fills the scene with :func:`show_pose`, asks the
    server for the page and stops the server again (also on error).
    """
    vis = start_visualizer(quiet=True)
    try:
        show_pose(robot, pose, vis=vis, package_dirs=package_dirs, **show_kwargs)
        return vis.static_html()
    finally:
        close_visualizer(vis)


def export_static_html(robot, pose, path, package_dirs=None, **show_kwargs) -> Path:
    """Write :func:`static_html` to ``path`` atomically and return the path.

    The page is built in memory first and written to a temporary file in the same folder
    that is renamed over ``path``: on any error ``path`` is untouched and no partial file
    is left.
    """
    html = static_html(robot, pose, package_dirs=package_dirs, **show_kwargs)
    return write_text(path, html)
