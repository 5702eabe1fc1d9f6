"""Set a Pinocchio model's numbers from a URDF's numbers, keeping its tree.

Pinocchio's URDF parser (pin 4) builds a body per non-fixed joint and merges every link
on a fixed joint into the body it hangs from: the joint placement is the parent link's
placement in its body times the joint origin; a fixed joint adds a ``FIXED_JOINT`` frame
(carrying the child link's inertia) and a ``BODY`` frame at the same placement, and
appends the child's inertia, moved to that placement, to the body. :class:`ModelUpdate`
applies exactly these rules to new numbers on a copy of a model parsed once, so that the
result equals the model Pinocchio would parse from the URDF with those numbers (checked
to 1e-12 in ``tests/rigid/test_template.py``). Rotations from roll-pitch-yaw go through
the same unit quaternion as urdfdom's ``Rotation::setFromRPY``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError

__all__ = ["InertialRecord", "JointRecord", "ModelUpdate", "UrdfNumbers", "rotations_from_rpy"]


@dataclass(frozen=True)
class JointRecord:
    """A URDF joint; ``xyz``, ``rpy`` index the number vector ([m], [rad])."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[int, int, int]
    rpy: tuple[int, int, int]


@dataclass(frozen=True)
class InertialRecord:
    """A link's ``<inertial>``; fields index the number vector ([m], [rad], [kg], [kg m^2])."""

    link: str
    xyz: tuple[int, int, int]
    rpy: tuple[int, int, int]
    mass: int
    inertia: tuple[int, int, int, int, int, int]  # ixx ixy ixz iyy iyz izz


@dataclass(frozen=True)
class UrdfNumbers:
    """Where the numbers of a URDF's joints and inertials are, in ``[outputs..., constants]``.

    Attributes:
        joints: Every joint, in file order.
        inertials: Every link with an inertial.
        constants: The numbers that do not depend on the parameters.
    """

    joints: tuple[JointRecord, ...]
    inertials: tuple[InertialRecord, ...]
    constants: np.ndarray


def rotations_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) of URDF roll-pitch-yaw angles (k, 3) [rad], through the
    unit quaternion of urdfdom's ``Rotation::setFromRPY`` (as Pinocchio's parser reads them)."""
    half = np.asarray(rpy, dtype=float) / 2.0
    s, c = np.sin(half), np.cos(half)
    (sp, st, ss), (cp, ct, cs) = s.T, c.T
    x = sp * ct * cs - cp * st * ss
    y = cp * st * cs + sp * ct * ss
    z = cp * ct * ss - sp * st * cs
    w = cp * ct * cs + sp * st * ss
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


class ModelUpdate:
    """Sets the numbers of a copy of ``base``: the plan for one tree, worked out once.

    Args:
        base: A model parsed from a URDF with this tree (copied, never changed).
        numbers: Where each joint origin and inertial takes its numbers.

    Raises:
        ModelError: the tree of ``numbers`` is not the tree of ``base``.
    """

    def __init__(self, base: pin.Model, numbers: UrdfNumbers) -> None:
        self.base, self.numbers = base, numbers
        by_parent: dict[str, list[int]] = {}
        for k, joint in enumerate(numbers.joints):
            by_parent.setdefault(joint.parent, []).append(k)
        roots = [link for link in by_parent if link not in {j.child for j in numbers.joints}]
        if len(roots) != 1:
            raise ModelError(f"the URDF must have one root link, found {sorted(roots)}")
        # visit the tree from the root: (joint k, its parent link, its Pinocchio joint id or 0 if fixed)
        self._order: list[tuple[int, str, int]] = []
        stack = [roots[0]]
        while stack:
            parent = stack.pop()
            for k in by_parent.get(parent, ()):
                joint = numbers.joints[k]
                index = 0
                if joint.type != "fixed":
                    if not base.existJointName(joint.name):
                        raise ModelError(f"joint {joint.name!r} is not in the base model: the trees differ")
                    index = base.getJointId(joint.name)
                self._order.append((k, parent, index))
                stack.append(joint.child)
        self._root = roots[0]
        self._xyz = np.array([j.xyz for j in numbers.joints], dtype=int).reshape(-1, 3)
        self._rpy = np.array([j.rpy for j in numbers.joints], dtype=int).reshape(-1, 3)
        records = numbers.inertials
        self._links = [r.link for r in records]
        self._mass = np.array([r.mass for r in records], dtype=int)
        self._com = np.array([r.xyz for r in records], dtype=int).reshape(-1, 3)
        self._inertial_rpy = np.array([r.rpy for r in records], dtype=int).reshape(-1, 3)
        self._tensor = np.array([r.inertia for r in records], dtype=int).reshape(-1, 6)[:, [0, 1, 2, 1, 3, 4, 2, 4, 5]]
        child_of = {j.name: j.child for j in numbers.joints if j.type == "fixed"}
        self._frames = []  # (frame index, link whose placement it takes, link whose inertia it carries or "")
        for f, frame in enumerate(base.frames):
            if frame.type == pin.FrameType.BODY and f > 0:
                self._frames.append((f, frame.name, ""))
            elif frame.type == pin.FrameType.FIXED_JOINT and frame.name in child_of:
                self._frames.append((f, child_of[frame.name], child_of[frame.name]))

    def __call__(self, outputs: np.ndarray) -> pin.Model:
        """A new model with the numbers ``outputs`` (followed by the constants)."""
        v = np.concatenate([np.asarray(outputs, dtype=float), self.numbers.constants])
        model = pin.Model(self.base)
        rotations = rotations_from_rpy(v[self._rpy])
        translations = v[self._xyz]
        identity = pin.SE3.Identity()
        place = {self._root: (0, identity)}  # link -> (body joint id, placement of the link in it)
        joints = self.numbers.joints
        for k, parent, index in self._order:
            body, parent_placement = place[parent]
            placement = parent_placement * pin.SE3(rotations[k], translations[k])
            if index:
                model.jointPlacements[index] = placement
                place[joints[k].child] = (index, identity)
            else:
                place[joints[k].child] = (body, placement)
        rotation = rotations_from_rpy(v[self._inertial_rpy])
        tensor = v[self._tensor].reshape(-1, 3, 3)
        tensor = rotation @ tensor @ np.swapaxes(rotation, 1, 2)
        link_inertia = {link: pin.Inertia(float(m), c, t) for link, m, c, t in zip(self._links, v[self._mass], v[self._com], tensor)}
        inertias = [pin.Inertia.Zero() for _ in range(model.njoints)]
        for link, inertia in link_inertia.items():
            body, placement = place[link]
            inertias[body] += placement.act(inertia)
        for index, inertia in enumerate(inertias):
            model.inertias[index] = inertia
        frames = model.frames
        for f, link, carried in self._frames:
            frame = frames[f]
            frame.placement = place[link][1]
            if carried:
                frame.inertia = link_inertia.get(carried, pin.Inertia.Zero())
        return model
