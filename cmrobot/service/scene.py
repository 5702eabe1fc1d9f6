"""Meshcat commands for the page: the drawings of :mod:`cmrobot.viz`, recorded as JSON.

The page runs Meshcat's own viewer (``meshcat/viewer/dist/main.min.js``, served by the
app from the installed ``meshcat`` package) and hands every command to
``viewer.handle_command``. The commands are made by the very functions ``cmrobot view``
and ``cmrobot modes --static`` use (:func:`cmrobot.viz.show_pose`,
:func:`cmrobot.viz.beam_view.show_beam_mode`), drawing into a Meshcat ``Visualizer`` whose
window keeps the commands instead of sending them to a server: no Meshcat server and no
extra port. Meshcat's commands are JSON-ready dicts except typed arrays, which it packs as
msgpack extensions; those are given as ``{"itemSize", "type", "array": [numbers]}``, which
three.js reads as well.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["mode_commands", "move_commands", "pose_commands", "record"]

#: msgpack extension code of meshcat's typed arrays -> numpy dtype (little-endian).
_EXT_DTYPES = {0x12: "<u1", 0x15: "<i4", 0x16: "<u4", 0x17: "<f4"}


class _RecordingWindow:
    """Stands in for ``meshcat.visualizer.ViewerWindow``: keeps the lowered commands."""

    def __init__(self) -> None:
        self.commands: list[dict] = []

    def send(self, command) -> None:
        self.commands.append(_jsonable(command.lower()))


def _jsonable(value):
    """Meshcat's lowered command with numpy numbers and msgpack typed arrays made JSON-ready."""
    import umsgpack

    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, umsgpack.Ext):
        return np.frombuffer(value.data, dtype=_EXT_DTYPES[value.type]).tolist()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def record(draw: Callable) -> list[dict]:
    """The commands ``draw(vis)`` sends to a Meshcat visualizer, as JSON-ready dicts."""
    from cmrobot.viz.meshcat_view import _import_meshcat

    meshcat = _import_meshcat()
    window = _RecordingWindow()
    draw(meshcat.Visualizer(window=window))
    return window.commands


def pose_commands(robot, pose, *, objects: bool) -> list[dict]:
    """Commands that draw ``robot`` at ``pose`` as :func:`cmrobot.viz.show_pose` does.

    Args:
        objects: The whole scene (objects, transforms, camera aimed at the robot and the
            background); False: only the transforms that move an already drawn robot to
            ``pose`` (the camera stays where it is).
    """
    from cmrobot.viz import show_pose

    commands = record(lambda vis: show_pose(robot, pose, vis=vis, camera=objects, background=objects))
    if objects:
        return commands
    return [c for c in commands if c["type"] == "set_transform"]


def mode_commands(modes, mode_index: int, robot, *, scale_m: float, frames: int) -> list[dict]:
    """Commands that animate mode ``mode_index`` (0-based) of ``modes`` inside the translucent
    robot, as ``cmrobot modes --static`` draws it (:func:`cmrobot.viz.beam_view.show_beam_mode`)."""
    from cmrobot.viz.beam_view import show_beam_mode

    return record(lambda vis: show_beam_mode(modes, mode_index, vis=vis, robot=robot, scale_m=scale_m, frames=frames))


def move_commands(robot, poses, t_s, *, fps: float) -> list[dict]:
    """One Meshcat ``set_animation`` command that plays ``robot`` through ``poses`` at the
    times ``t_s`` [s] (meshcat's ``Animation``: one key per pose at frame ``t * fps`` on every
    drawn body, played once in real time and held at the last pose).

    The bodies must already be drawn (:func:`pose_commands` with ``objects``); the keys are
    the very transforms :func:`pose_commands` sends for a pose, so a frame of the animation is
    the robot the page draws for that pose.
    """
    from meshcat.animation import Animation

    times = np.asarray(t_s, float)
    keys = [{c["path"]: c["matrix"] for c in pose_commands(robot, pose, objects=False)} for pose in poses]

    def draw(vis) -> None:
        anim = Animation(default_framerate=fps)
        root = "/" + "/".join(vis.path.entries) + "/"
        for t, transforms in zip(times, keys):
            with anim.at_frame(vis, float((t - times[0]) * fps)) as frame:
                for path, matrix in transforms.items():
                    _key(frame[path.removeprefix(root)], np.asarray(matrix, float).reshape(4, 4).T)  # lowered column by column
        vis.set_animation(anim, play=True, repetitions=1)

    return record(draw)


def _key(frame, matrix: np.ndarray) -> None:
    """An animation key of a node: position, rotation and scale of ``matrix`` (4 x 4; meshcat's
    own ``set_transform`` of a frame drops the scale, which the URDF's meshes may carry)."""
    from meshcat import transformations as tf

    scale = np.linalg.norm(matrix[:3, :3], axis=0)
    rotation = np.eye(4)
    rotation[:3, :3] = matrix[:3, :3] / scale
    w, x, y, z = tf.quaternion_from_matrix(rotation)
    frame.set_property("position", "vector3", [float(v) for v in matrix[:3, 3]])
    frame.set_property("quaternion", "quaternion", [float(x), float(y), float(z), float(w)])
    frame.set_property("scale", "vector3", [float(v) for v in scale])
