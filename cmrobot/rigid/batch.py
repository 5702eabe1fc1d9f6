"""Vectorised forward kinematics of selected frames over many configurations.

Pinocchio evaluates one configuration per call; checking the loop closure of a whole
workspace grid that way costs a dozen Python calls per pose. This module evaluates the
world positions of chosen frames for N configurations at once with numpy (revolute joints
only), so that the closure of every node of a map can be *verified* in one pass; the
tests check it against Pinocchio's ``framesForwardKinematics`` to 1e-12 m.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

__all__ = ["BatchFramePositions", "revolute_axis", "skew"]

#: Pinocchio's axis-aligned revolute joints and their axes.
ALIGNED_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


def revolute_axis(joint) -> np.ndarray | None:
    """The unit axis of a one-DOF revolute Pinocchio joint model (in its joint frame), or
    None for any other kind of joint."""
    name = joint.shortname()
    if name in ALIGNED_AXES:
        return np.array(ALIGNED_AXES[name])
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, float)
    return None


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix [v]x of a 3-vector: skew(v) @ w = v x w."""
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


class BatchFramePositions:
    """World positions of ``frames`` for a batch of configurations.

    Args:
        model: A Pinocchio model whose joints are all one-DOF revolute
            (``supported`` is False otherwise and callers must fall back).
        frames: Frame indices.
    """

    def __init__(self, model: pin.Model, frames: Sequence[int]) -> None:
        self.model = model
        self.frames = list(frames)
        self.supported = True
        self._joints = []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            axis = revolute_axis(joint)
            if axis is None:
                self.supported = False
                return
            placement = model.jointPlacements[j]
            aligned = int(np.argmax(np.abs(axis))) if np.isclose(np.abs(axis).max(), 1.0, atol=0) else None
            k = skew(axis)
            self._joints.append((j, model.parents[j], joint.idx_q, placement.rotation.copy(), placement.translation.copy(), aligned, k, k @ k))
        self._frame_data = [(model.frames[f].parentJoint, model.frames[f].placement.translation.copy()) for f in self.frames]

    def placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation and origin of every joint's body, shapes (N, njoints, 3, 3) and
        (N, njoints, 3) [m] (index 0: the universe), for configurations ``q`` (N, nq)
        (views of :meth:`joint_placements`' arrays)."""
        rotation, origin = self.joint_placements(q)
        return np.swapaxes(rotation, 0, 1), np.swapaxes(origin, 0, 1)

    def joint_placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`placements` joint-major: rotation (njoints, N, 3, 3) and origin (njoints, N, 3) [m],
        one contiguous block of poses per joint."""
        return self._placements(np.atleast_2d(q))

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Frame positions [m], shape (N, len(frames), 3), for configurations ``q`` (N, nq)."""
        return self.placed_positions(q)[0]

    def placed_positions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(positions, rotation, origin)``: :meth:`positions` and :meth:`joint_placements` of ``q``
        from one pass of the kinematics."""
        rotation, origin = self._placements(np.atleast_2d(q))
        n = rotation.shape[1]
        out = np.empty((n, len(self.frames), 3))
        for k, (joint, local) in enumerate(self._frame_data):
            out[:, k] = origin[joint] + (rotation[joint].reshape(-1, 3) @ local).reshape(n, 3)
        return out, rotation, origin

    def _placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = q.shape[0]
        rot = np.empty((self.model.njoints, n, 3, 3))
        pos = np.empty((self.model.njoints, n, 3))
        rot[0], pos[0] = np.eye(3), 0.0
        for j, parent, iq, place_r, place_p, aligned, k, k2 in self._joints:
            c, s = np.cos(q[:, iq])[:, None], np.sin(q[:, iq])[:, None]
            parent_r = rot[parent].reshape(-1, 3)
            m = (parent_r @ place_r).reshape(n, 3, 3)  # parent rotation x joint placement
            if aligned is not None:  # rotation about a coordinate axis: mix two columns
                a, b, d = aligned, (aligned + 1) % 3, (aligned + 2) % 3
                r = rot[j]
                r[:, :, a] = m[:, :, a]
                r[:, :, b] = c * m[:, :, b] + s * m[:, :, d]
                r[:, :, d] = c * m[:, :, d] - s * m[:, :, b]
            else:  # Rodrigues: R = I + sin q K + (1 - cos q) K^2
                rot[j] = m + s[:, :, None] * (m @ k) + (1 - c)[:, :, None] * (m @ k2)
            pos[j] = pos[parent] + (parent_r @ place_p).reshape(n, 3)
        return rot, pos
