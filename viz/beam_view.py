"""3-D views of the beam frame in Meshcat: animated mode shapes and responses.

The beam frame of a :class:`cmrobot.bridge.beam_model.BeamModel` is drawn as one thin magenta
tube per element (node ``i`` to node ``j``) and a grey line drawing of the undeformed
frame, optionally inside a translucent copy of the robot's URDF visuals at the same pose
(:func:`viz.show_pose`). A mode shape is animated with ``meshcat.animation.Animation``:
frame ``k`` of ``frames`` shows the nodes at

    x_n(phase) = x_n + cos(phase) * (scale_m / max_m |u_m|) * u_n,   phase = 2 pi k / frames,

with ``u_n`` the translation (ux, uy, uz; world axes) of node ``n`` in
``modal.modes_full[:, mode]`` (see :func:`mode_node_positions`). Each tube is a unit
cylinder in its own scene node whose position, orientation and length follow its two
nodes. Every Meshcat server started here listens on 127.0.0.1 only
(:func:`viz.start_visualizer`).

Typical use::

    modes = natural_frequencies(robot, pose, n_modes=6)
    vis = viz.beam_view.show_beam_mode(modes, 0, robot=robot)   # live; server stays up
    viz.close_visualizer(vis)
    viz.beam_view.export_beam_mode_html(modes, "mode1_D.html", 0, robot=robot)
"""

from __future__ import annotations

import html as _html
from pathlib import Path

import numpy as np

from cmrobot.errors import InputError
from cmrobot.io import write_text

from .meshcat_view import (
    ROOT_NODE,
    _import_meshcat,
    _set_background,
    _set_camera,
    _translation,
    close_visualizer,
    show_pose,
    start_visualizer,
)

__all__ = [
    "BEAM_NODE",
    "beam_mode_html",
    "export_beam_mode_html",
    "mode_node_positions",
    "mode_translations",
    "show_beam_mode",
    "show_beam_response",
]

#: Root node of the beam frame in the Meshcat scene tree (under ``/meshcat``).
BEAM_NODE = "cmrobot_beam"
#: Radius [m] of the tubes drawn for the beam elements.
TUBE_RADIUS_M = 0.009
#: Radius [m] of the sphere marking the end node (A13).
END_RADIUS_M = 0.02
TUBE_COLOR = 0xCC1AD9  # magenta: no URDF link has this colour
END_COLOR = 0x6A0DAD
REST_COLOR = 0x404040
#: Opacity of the robot visuals drawn around the beam (the beam stays visible inside).
ROBOT_OPACITY = 0.3
#: Repetitions of a looping animation (meshcat 0.3.2 takes a count, not "forever").
_LOOP_REPETITIONS = 1_000_000
_Y = np.array([0.0, 1.0, 0.0])


# -- numbers ------------------------------------------------------------------------------
def _node_xyz(beam) -> np.ndarray:
    """(n_nodes, 3) undeformed node positions [m]."""
    return np.array([node.xyz_m for node in beam.frame.nodes], dtype=float).reshape(-1, 3)


def _element_nodes(beam) -> np.ndarray:
    """(n_elements, 2) node indices of every element."""
    return np.array([(e.node_i, e.node_j) for e in beam.frame.elements], dtype=int).reshape(-1, 2)


def _check_mode(modes, mode_index: int) -> np.ndarray:
    shapes = np.asarray(modes.modal.modes_full, dtype=float)
    n_nodes = len(modes.beam.frame.nodes)
    if shapes.ndim != 2 or shapes.shape[0] != 6 * n_nodes:
        raise InputError(f"modes_full has shape {shapes.shape}, expected (6 * {n_nodes}, n_modes)")
    if isinstance(mode_index, bool) or not isinstance(mode_index, (int, np.integer)) or not 0 <= mode_index < shapes.shape[1]:
        raise InputError(f"mode_index = {mode_index!r} must be an integer in [0, {shapes.shape[1]})")
    return shapes[:, int(mode_index)]


def mode_translations(modes, mode_index: int = 0) -> np.ndarray:
    """Nodal translations of one mode shape, as stored (arbitrary normalisation).

    Args:
        modes: A :class:`cmrobot.dynamics.vibration.ModesResult`.
        mode_index: Mode number, 0-based (0 = lowest frequency).

    Returns:
        (n_nodes, 3) array: ux, uy, uz (world axes) of every node in
        ``modes.modal.modes_full[:, mode_index]`` (the rotations are dropped).

    Raises:
        ValueError: ``mode_index`` out of range or ``modes_full`` of the wrong size.
    """
    return _check_mode(modes, mode_index).reshape(-1, 6)[:, :3].copy()


def mode_node_positions(modes, mode_index: int = 0, scale_m: float = 0.15, phase_rad: float = 0.0) -> np.ndarray:
    """Node positions [m] of the beam deformed by one mode shape at one phase.

    The mode's translations are scaled so that the node that moves most moves
    ``scale_m`` at phase 0 (and at pi, the other way); the displacement varies as
    ``cos(phase_rad)``.

    Args:
        modes: A :class:`cmrobot.dynamics.vibration.ModesResult`.
        mode_index: Mode number, 0-based.
        scale_m: Largest nodal translation [m] (at phase 0).
        phase_rad: Phase of the oscillation [rad].

    Returns:
        (n_nodes, 3) world positions [m].

    Raises:
        ValueError: bad ``mode_index`` / ``scale_m``, or a mode without any translation.
    """
    if not (np.isfinite(scale_m) and scale_m > 0):
        raise InputError(f"scale_m = {scale_m!r} m must be finite and > 0")
    u = mode_translations(modes, mode_index)
    peak = float(np.linalg.norm(u, axis=1).max(initial=0.0))
    if not peak > 0:
        raise InputError(f"mode {mode_index} has no nodal translation to draw")
    return _node_xyz(modes.beam) + (np.cos(phase_rad) * scale_m / peak) * u


def _segment_placement(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Midpoint, quaternion (x, y, z, w; turns +y onto p->q) and length [m] of a segment."""
    d = q - p
    length = float(np.linalg.norm(d))
    mid = 0.5 * (p + q)
    if length == 0.0:
        return mid, np.array([0.0, 0.0, 0.0, 1.0]), 0.0
    d = d / length
    c = float(np.clip(_Y @ d, -1.0, 1.0))
    axis = np.cross(_Y, d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:  # along +y (no turn) or -y (half a turn about x)
        axis, angle = np.array([1.0, 0.0, 0.0]), (0.0 if c > 0 else np.pi)
    else:
        axis = axis / s
        angle = float(np.arctan2(s, c))
    quat = np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])
    return mid, quat, length


def _matrix(mid: np.ndarray, quat: np.ndarray, length: float) -> np.ndarray:
    """4x4 transform T R S of a unit +y cylinder stretched to ``length``."""
    x, y, z, w = quat
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    T = np.eye(4)
    T[:3, :3] = rot @ np.diag([1.0, max(length, 1e-9), 1.0])
    T[:3, 3] = mid
    return T


# -- the scene ----------------------------------------------------------------------------
def _ghost_robot(vis, robot, opacity: float) -> None:
    """Make the robot's visuals (drawn by show_pose) translucent, keeping their colours."""
    import pinocchio as pin

    visual_model = pin.buildGeomFromUrdfString(robot.model, robot.urdf, pin.GeometryType.VISUAL)
    for geom in visual_model.geometryObjects:
        r, g, b, _ = (float(v) for v in geom.meshColor)
        vis[f"{ROOT_NODE}/visuals/{geom.name}"].set_property("color", [r, g, b, float(opacity)])


def _prepare(vis, beam, robot, show_robot: bool, robot_opacity: float):
    """Start a server if needed, draw the robot (optional) and the undeformed frame."""
    _import_meshcat()
    from meshcat import geometry as mg

    started = vis is None
    if started:
        vis = start_visualizer(quiet=True)
    try:
        vis[BEAM_NODE].delete()
        if show_robot:
            if robot is None:  # loading it again from the configuration name would drop its parameters
                raise InputError(f"show_robot=True needs robot=, the robot (configuration {beam.config}) the modes were "
                                 "computed for; or pass show_robot=False")
            show_pose(robot, beam.pose, vis=vis, points=False, motors=False, camera=False, background=False)
            if robot_opacity < 1.0:
                _ghost_robot(vis, robot, robot_opacity)
        xyz, ends = _node_xyz(beam), _element_nodes(beam)
        if len(ends):
            rest = xyz[ends.reshape(-1)].T  # (3, 2 n_elements): pairs of segment ends
            vis[f"{BEAM_NODE}/rest"].set_object(mg.LineSegments(mg.PointsGeometry(rest), mg.LineBasicMaterial(color=REST_COLOR)))
    except BaseException:
        if started:
            close_visualizer(vis)
        raise
    return vis, started


def _animate(vis, beam, positions: np.ndarray, key_frames: np.ndarray, fps: float, play: bool, loop: bool) -> None:
    """Tubes between element nodes and the end-node sphere, following ``positions``.

    Args:
        positions: (n_keys, n_nodes, 3) node positions [m] at each key.
        key_frames: (n_keys,) key times in animation frames (time [s] * fps).
    """
    _import_meshcat()
    from meshcat import geometry as mg
    from meshcat.animation import Animation

    ends = _element_nodes(beam)
    tube = mg.Cylinder(1.0, TUBE_RADIUS_M)
    tube_material = mg.MeshLambertMaterial(color=TUBE_COLOR)
    end_node = getattr(beam, "end_node", None)
    # Static state = first key (what is seen before / without playing). The animated nodes
    # are transform-only groups: meshcat's animator keeps the object it found at load time,
    # and set_object would replace it, so the geometry sits in a child "tube".
    for k, (i, j) in enumerate(ends):
        node = vis[f"{BEAM_NODE}/elements/{k:03d}"]
        node["tube"].set_object(tube, tube_material)
        node.set_transform(_matrix(*_segment_placement(positions[0, i], positions[0, j])))
    if end_node is not None:
        vis[f"{BEAM_NODE}/end/ball"].set_object(mg.Sphere(END_RADIUS_M), mg.MeshLambertMaterial(color=END_COLOR))
        vis[f"{BEAM_NODE}/end"].set_transform(_translation(positions[0, end_node]))

    anim = Animation(default_framerate=fps)
    last_quat = [None] * len(ends)
    for key, frame_no in enumerate(key_frames):
        frame_no = float(frame_no)
        with anim.at_frame(vis, frame_no) as frame:
            for k, (i, j) in enumerate(ends):
                mid, quat, length = _segment_placement(positions[key, i], positions[key, j])
                if last_quat[k] is not None and quat @ last_quat[k] < 0:
                    quat = -quat  # same rotation, no long way round between keys
                last_quat[k] = quat
                target = frame[f"{BEAM_NODE}/elements/{k:03d}"]
                target.set_property("position", "vector3", [float(v) for v in mid])
                target.set_property("quaternion", "quaternion", [float(v) for v in quat])
                target.set_property("scale", "vector3", [1.0, max(length, 1e-9), 1.0])
            if end_node is not None:
                frame[f"{BEAM_NODE}/end"].set_property("position", "vector3", [float(v) for v in positions[key, end_node]])
    vis.set_animation(anim, play=play, repetitions=_LOOP_REPETITIONS if loop else 1)


def _finish_view(vis, beam, points: np.ndarray, camera: bool, background: bool) -> None:
    if camera:
        theta = getattr(beam.pose, "host_theta_rad", None)
        yaw = float(theta[0]) if theta is not None and len(theta) else 0.0
        _set_camera(vis, points, yaw)
    if background:
        _set_background(vis)


def show_beam_mode(
    modes,
    mode_index: int = 0,
    *,
    vis=None,
    scale_m: float = 0.15,
    frames: int = 40,
    fps: float = 30,
    show_robot: bool = True,
    robot=None,
    robot_opacity: float = ROBOT_OPACITY,
    play: bool = True,
    loop: bool = True,
    camera: bool = True,
    background: bool = True,
    open_browser: bool = False,
):
    """Animate one mode shape of the beam frame in Meshcat and return the visualizer.

    Draws the beam elements as magenta tubes (end node A13 as a purple sphere, the
    undeformed frame as grey lines) and animates one period of the mode:
    ``frames`` frames at ``fps`` (looping), node positions from
    :func:`mode_node_positions` at phases ``2 pi k / frames``, ``k = 0 .. frames``. Before
    playing (and with ``play=False``) the frame shows phase 0, the largest deflection.

    Args:
        modes: A :class:`cmrobot.dynamics.vibration.ModesResult` (``modes.beam``, ``modes.modal``).
        mode_index: Mode number, 0-based (0 = lowest natural frequency).
        vis: An existing ``meshcat.Visualizer``; default: start one on 127.0.0.1 with
            :func:`viz.start_visualizer` (stop it with :func:`viz.close_visualizer`).
        scale_m: Largest nodal translation drawn [m].
        frames: Frames per period (>= 2).
        fps: Animation frame rate [frames/s]; one period lasts ``frames / fps`` [s].
        show_robot: Also draw the robot's URDF visuals at the pose (translucent), under
            ``/meshcat/cmrobot`` as :func:`viz.show_pose` does (without its point and motor
            markers). False leaves whatever is there alone.
        robot: The :class:`cmrobot.Robot` the modes were computed for (required with
            ``show_robot=True``: the beam model does not carry the robot).
        robot_opacity: Opacity of the robot visuals (1 = as in the URDF).
        play: Start playing at once.
        loop: Repeat the period (else it plays once).
        camera: Aim the camera at the beam, looking at the arm plane (translates the
            scene, see ``viz.meshcat_view._set_camera``).
        background: Light grey background.
        open_browser: Open the viewer URL in a web browser.

    Raises:
        ValueError: bad ``mode_index``, ``scale_m``, ``frames`` or ``fps``.
    """
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2:
        raise InputError(f"frames = {frames!r} must be an integer >= 2")
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps = {fps!r} must be finite and > 0")
    phases = 2.0 * np.pi * np.arange(frames + 1) / frames
    positions = np.stack([mode_node_positions(modes, mode_index, scale_m, ph) for ph in phases])
    beam = modes.beam
    vis, started = _prepare(vis, beam, robot, show_robot, robot_opacity)
    try:
        _animate(vis, beam, positions, np.arange(frames + 1, dtype=float), fps, play, loop)
        extremes = np.concatenate([_node_xyz(beam), positions[0], positions[frames // 2]])
        _finish_view(vis, beam, extremes, camera, background)
        if open_browser:
            vis.open()
    except BaseException:
        if started:
            close_visualizer(vis)
        raise
    return vis


def show_beam_response(
    beam,
    displacements_m,
    t_s,
    *, vis=None,
    magnification: float = 1.0,
    fps: float = 30,
    slowdown: float = 1.0,
    max_frames: int = 300,
    show_robot: bool = False,
    robot=None,
    robot_opacity: float = ROBOT_OPACITY,
    play: bool = True,
    loop: bool = True,
    camera: bool = True,
    background: bool = True,
):
    """Animate a nodal displacement history of the beam frame in Meshcat.

    Args:
        beam: The :class:`cmrobot.bridge.beam_model.BeamModel` the history belongs to.
        displacements_m: (n_t, 6 n_nodes) full DOF history (ux, uy, uz, rx, ry, rz per node,
            world axes; rotations ignored) or (n_t, n_nodes, 3) translations [m].
        t_s: (n_t,) increasing sample times [s].
        vis: An existing visualizer; default: start one on 127.0.0.1.
        magnification: Factor applied to the displacements before drawing.
        fps: Animation frame rate [frames/s] (key times are ``(t - t0) * slowdown * fps``).
        slowdown: Playback slower than real time by this factor.
        max_frames: At most this many samples (evenly spaced, first and last kept) are keys.
        show_robot, robot, robot_opacity, play, loop, camera, background: As in
            :func:`show_beam_mode`.

    Raises:
        ValueError: shapes that do not match the beam or ``t_s``, or bad factors.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    u = np.asarray(displacements_m, dtype=float)
    n_nodes = len(beam.frame.nodes)
    if u.ndim == 2 and u.shape == (t.size, 6 * n_nodes):
        u = u.reshape(t.size, n_nodes, 6)[:, :, :3]
    elif u.shape != (t.size, n_nodes, 3):
        raise InputError(f"displacements_m has shape {u.shape}; expected ({t.size}, {6 * n_nodes}) or ({t.size}, {n_nodes}, 3)")
    if t.size < 2 or not np.all(np.diff(t) > 0) or not np.all(np.isfinite(u)):
        raise InputError("t_s must hold >= 2 strictly increasing times and the displacements must be finite")
    for name, value in (("magnification", magnification), ("fps", fps), ("slowdown", slowdown)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name} = {value!r} must be finite and > 0")
    if isinstance(max_frames, bool) or not isinstance(max_frames, (int, np.integer)) or max_frames < 2:
        raise InputError(f"max_frames = {max_frames!r} must be an integer >= 2")
    keys = np.unique(np.linspace(0, t.size - 1, min(t.size, int(max_frames))).round().astype(int))
    positions = _node_xyz(beam)[None] + magnification * u[keys]
    vis, started = _prepare(vis, beam, robot, show_robot, robot_opacity)
    try:
        _animate(vis, beam, positions, (t[keys] - t[0]) * slowdown * fps, fps, play, loop)
        _finish_view(vis, beam, np.concatenate([_node_xyz(beam), positions.reshape(-1, 3)]), camera, background)
    except BaseException:
        if started:
            close_visualizer(vis)
        raise
    return vis


# -- static pages -------------------------------------------------------------------------
def _mode_title(modes, mode_index: int) -> str:
    freq = float(np.asarray(modes.modal.frequencies_hz)[mode_index])
    config = getattr(modes, "config", None) or getattr(modes.beam, "config", "")
    return f"Configuration {config}, mode {mode_index + 1}: {freq:.2f} Hz"


def _with_title(page: str, title: str) -> str:
    """Put ``title`` in the page's <title> and in a small box at the top left."""
    text = _html.escape(title)
    page = page.replace("<title>MeshCat</title>", f"<title>{text}</title>", 1)
    box = ('<div id="cmrobot-title" style="position:absolute;top:8px;left:8px;z-index:10;padding:4px 8px;'
           'font:14px sans-serif;color:#202020;background:rgba(255,255,255,0.8);border-radius:3px">'
           f"{text}</div>")
    head, sep, tail = page.rpartition("</body>")
    return f"{head}{box}\n{sep}{tail}" if sep else page


def beam_mode_html(modes, mode_index: int = 0, **show_kwargs) -> str:
    """A self-contained HTML page of the animated mode (see :func:`show_beam_mode`).

    Starts a private Meshcat server on 127.0.0.1, fills the scene, asks the server for
    the page and stops the server again (also on error). The page's title and a label at
    its top left give the configuration, the mode number (1-based) and its frequency [Hz].

    Args:
        modes: A :class:`cmrobot.dynamics.vibration.ModesResult`.
        mode_index: Mode number, 0-based.
        **show_kwargs: Passed to :func:`show_beam_mode` (not ``vis``).
    """
    if "vis" in show_kwargs or "open_browser" in show_kwargs:
        raise InputError("beam_mode_html starts its own server: do not pass vis= or open_browser=")
    vis = start_visualizer(quiet=True)
    try:
        show_beam_mode(modes, mode_index, vis=vis, **show_kwargs)
        page = vis.static_html()
    finally:
        close_visualizer(vis)
    return _with_title(page, _mode_title(modes, mode_index))


def export_beam_mode_html(modes, path, mode_index: int = 0, **show_kwargs) -> Path:
    """Write :func:`beam_mode_html` to ``path`` atomically and return the path.

    The page is built in memory first, then written to a temporary file in the same
    folder that is renamed over ``path``: on error ``path`` is untouched and nothing is left.
    """
    page = beam_mode_html(modes, mode_index, **show_kwargs)
    return write_text(path, page)
