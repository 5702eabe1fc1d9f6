"""Set a Pinocchio model's numbers from a URDF's numbers, keeping its tree.

Pinocchio's URDF parser (pin 4) builds a body per non-fixed joint and merges every link
on a fixed joint into the body it hangs from: the joint placement is the parent link's
placement in its body times the joint origin; a fixed joint adds a ``FIXED_JOINT`` frame
(carrying the child link's inertia) and a ``BODY`` frame at the same placement, and
appends the child's inertia, moved to that placement, to the body. :func:`update_model`
applies exactly these rules to new numbers on a copy of a model parsed once, so that the
result equals the model Pinocchio would parse from the URDF with those numbers (checked
to 1e-12 in ``tests/rigid/test_template.py``). Rotations from roll-pitch-yaw go through
the same unit quaternion as urdfdom's ``Rotation::setFromRPY``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError

__all__ = ["InertialRecord", "JointRecord", "UrdfNumbers", "update_model"]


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


def _rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw [rad], through urdfdom's unit quaternion."""
    phi, the, psi = roll / 2.0, pitch / 2.0, yaw / 2.0
    x = math.sin(phi) * math.cos(the) * math.cos(psi) - math.cos(phi) * math.sin(the) * math.sin(psi)
    y = math.cos(phi) * math.sin(the) * math.cos(psi) + math.sin(phi) * math.cos(the) * math.sin(psi)
    z = math.cos(phi) * math.cos(the) * math.sin(psi) - math.sin(phi) * math.sin(the) * math.cos(psi)
    w = math.cos(phi) * math.cos(the) * math.cos(psi) + math.sin(phi) * math.sin(the) * math.sin(psi)
    quaternion = pin.Quaternion(w, x, y, z)
    quaternion.normalize()
    return quaternion.matrix()


class _Rotations(dict):
    """Roll-pitch-yaw [rad] -> rotation matrix, each distinct angle triple computed once."""

    def __missing__(self, rpy: tuple[float, float, float]) -> np.ndarray:
        self[rpy] = rotation = _rotation(*rpy)
        return rotation


def _placement(v: np.ndarray, xyz, rpy, rotations: _Rotations) -> pin.SE3:
    return pin.SE3(rotations[tuple(v[list(rpy)])], v[list(xyz)])


def _inertia(v: np.ndarray, record: InertialRecord, rotations: _Rotations) -> pin.Inertia:
    ixx, ixy, ixz, iyy, iyz, izz = v[list(record.inertia)]
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    rotation = rotations[tuple(v[list(record.rpy)])]
    return pin.Inertia(float(v[record.mass]), v[list(record.xyz)], rotation @ tensor @ rotation.T)


def update_model(base: pin.Model, numbers: UrdfNumbers, outputs: np.ndarray) -> pin.Model:
    """A copy of ``base`` with the numbers of a URDF of the same tree.

    Args:
        base: A model parsed from a URDF with this tree (left unchanged).
        numbers: Where each joint origin and inertial takes its numbers.
        outputs: The parameter-dependent numbers (followed by ``numbers.constants``).

    Raises:
        ModelError: the tree of ``numbers`` is not the tree of ``base``.
    """
    v = np.concatenate([np.asarray(outputs, dtype=float), numbers.constants])
    model = pin.Model(base)
    rotations = _Rotations()
    by_parent: dict[str, list[JointRecord]] = {}
    for joint in numbers.joints:
        by_parent.setdefault(joint.parent, []).append(joint)
    children = {j.child for j in numbers.joints}
    roots = [link for link in by_parent if link not in children]
    if len(roots) != 1:
        raise ModelError(f"the URDF must have one root link, found {sorted(roots)}")
    # link -> (body joint index, placement of the link frame in that joint's frame)
    place = {roots[0]: (0, pin.SE3.Identity())}
    fixed = {}  # fixed joint name -> placement in its body
    stack = [roots[0]]
    while stack:
        parent = stack.pop()
        body, parent_placement = place[parent]
        for joint in by_parent.get(parent, ()):
            placement = parent_placement * _placement(v, joint.xyz, joint.rpy, rotations)
            if joint.type == "fixed":
                place[joint.child] = (body, placement)
                fixed[joint.name] = (placement, joint.child)
            else:
                if not model.existJointName(joint.name):
                    raise ModelError(f"joint {joint.name!r} is not in the base model: the trees differ")
                index = model.getJointId(joint.name)
                model.jointPlacements[index] = placement
                place[joint.child] = (index, pin.SE3.Identity())
            stack.append(joint.child)
    link_inertia = {record.link: _inertia(v, record, rotations) for record in numbers.inertials}
    inertias = [pin.Inertia.Zero() for _ in range(model.njoints)]
    for link, (body, placement) in place.items():
        if link in link_inertia:
            inertias[body] += placement.act(link_inertia[link])
    for index, inertia in enumerate(inertias):
        model.inertias[index] = inertia
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.name in place:
            frame.placement = place[frame.name][1]
        elif frame.type == pin.FrameType.FIXED_JOINT and frame.name in fixed:
            placement, child = fixed[frame.name]
            frame.placement = placement
            frame.inertia = link_inertia.get(child, pin.Inertia.Zero())
    return model
