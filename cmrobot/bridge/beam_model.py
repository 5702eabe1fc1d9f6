"""Bridge from the rigid layer to the FEM layer: the beam frame of a robot at a pose.

Nodes come from the placements Pinocchio computes at the closed pose; every member of
the model (a link with a box visual: the tube from its frame origin along local +y)
becomes a Timoshenko beam split into a number of elements set per link, with its
section orientated by the link frame (section height h along the link's local z,
width b along the pin axis: a reference vector, continuous through the vertical).
Member ends of one rigid body that coincide are one node; where two bodies meet at a
pin (a joint of the tree or a loop cut) each has its own node and a hinge joins them,
releasing the rotation about the pin axis. Actuated joints are locked (a motor and
reducer holding their joint) or, optionally, a torsional spring. Motors, reducers and
the gripper are concentrated masses with rotary inertia; the turntable is clamped at
the yaw bearing A1 (the base is rigid and the yaw motor holds it).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from cmrobot import fem
from cmrobot.errors import InputError, ModelError, translate_fem_errors
from cmrobot.fem.section_solver import warping_rectangle
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["DEFAULT_ELEMENTS", "SECTION_METHODS", "BeamModel", "build_beam_model", "section_key"]

#: How member sections are computed (see :func:`build_beam_model`).
SECTION_METHODS = ("warping", "hand")

#: Elements per member (the paper's Table 1 is lost): D gets 58 elements.
DEFAULT_ELEMENTS = {
    "column": 3, "big_arm": 5, "forearm": 6, "end_member": 2, "lev_rod1": 5, "lev_rod2": 6,
    "b_rod": 5, "c_rod": 2, "d_rod1": 5, "d_rod2": 6,
}

_SECTION = {"column": "column", "big_arm": "big_arm", "forearm": "forearm", "end_member": "end_member",
            "lev_rod1": "rod", "lev_rod2": "rod", "b_rod": "rod", "c_rod": "rod", "d_rod1": "rod", "d_rod2": "rod"}
_LUMPED = ("gripper_plate",)


def section_key(link: str) -> str:
    """Parameter prefix of the section of member ``link`` (cranks, lugs, levers: "crank")."""
    return _SECTION.get(link, "crank")


@dataclass(frozen=True)
class BeamModel:
    """The beam frame of a configuration at a pose.

    Attributes:
        config: Configuration name.
        pose: The closed pose it was built at.
        frame: The :class:`fem.Frame` (nodes in m, world axes).
        point_nodes: Named point / motor -> node index.
        end_node: Node of the end point A13 (the excitation and output node).
        member_elements: Member (link) name -> element indices.
        factors: Section scale factors used (fA, fIy, fIz, fJ).
        options: Everything else needed to rebuild it.
    """

    config: str
    pose: Pose
    frame: "fem.Frame"
    point_nodes: dict
    end_node: int
    member_elements: dict
    factors: dict
    options: dict = field(default_factory=dict)

    @property
    def n_elements(self) -> int:
        """Number of beam elements."""
        return len(self.frame.elements)


def _members(urdf: str) -> dict[str, tuple[float, float, float]]:
    """Link -> (b, L, h) [m] of every link whose visual is a box (the members)."""
    out = {}
    for link in ET.fromstring(urdf).findall("link"):
        box = link.find("visual/geometry/box")
        if box is not None:
            b, length, h = (float(v) for v in box.get("size").split())
            out[link.get("name")] = (b, length, h)
    return out


@translate_fem_errors
def build_beam_model(
    robot: Robot,
    pose: Pose,
    elements: Mapping[str, int] | None = None,
    factors: Mapping[str, float] | None = None,
    formulation: str = "timoshenko",
    joint_stiffness_nm_per_rad: float | None = None,
    torsional_inertia: str = "polar",
    section_method: str = "warping",
) -> BeamModel:
    """Beam frame of ``robot`` at ``pose`` (see the module docstring).

    Args:
        robot: A CM robot configuration (or any model whose members are box visuals).
        pose: A closed pose.
        elements: Elements per member (link name -> count); others get 1.
        factors: Section scale factors ``fA, fIy, fIz, fJ`` (paper's fitting factors; 1 = none).
        formulation: ``"timoshenko"`` (default), ``"paper"`` or ``"euler-bernoulli"``.
        joint_stiffness_nm_per_rad: None: actuated joints locked; else a torsional spring.
        torsional_inertia: ``"polar"`` (rho Ip, default) or ``"torsion_constant"`` (rho J,
            OpenSees' convention -- for peer comparisons).
        section_method: ``"warping"`` (default): A, I, J and both shear areas of every
            member from the warping-function analysis (:mod:`fem.section_solver`);
            ``"hand"``: the closed forms with k = 6/5 and Bredt's J (the paper's
            assumption; thin boxes get shear areas 1.5-3 x too large).

    Raises:
        InputError: unknown member in ``elements`` or a bad factor.
        MechanismError: the frame is still a mechanism (names the free node and DOF).
    """
    p = robot.params
    if "link_young_pa" not in p:
        raise ModelError(
            f"robot {robot.config!r} carries no material and section parameters (a plain URDF); "
            "build the beam model from cmrobot.load(config, **params)"
        )
    counts = dict(DEFAULT_ELEMENTS)
    members = _members(robot.urdf)
    for name, n in (elements or {}).items():
        if name not in members:
            raise InputError(f"elements: {name!r} is not a member of configuration {robot.config}; members are {sorted(members)}")
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"elements[{name!r}] = {n!r} must be an integer >= 1")
        counts[name] = int(n)
    f = {"fA": 1.0, "fIy": 1.0, "fIz": 1.0, "fJ": 1.0}
    for key, value in (factors or {}).items():
        if key not in f:
            raise InputError(f"section factor {key!r} unknown; use fA, fIy, fIz, fJ")
        if not np.isfinite(value) or value <= 0:
            raise InputError(f"section factor {key} = {value!r} must be finite and > 0")
        f[key] = float(value)
    if section_method not in SECTION_METHODS:
        raise InputError(f"section_method {section_method!r} must be one of {', '.join(SECTION_METHODS)}")
    material = fem.Material(p["link_young_pa"], p["link_shear_pa"], p["link_density_kgm3"], name="6061-T6")
    poisson = min(max(material.E_pa / (2.0 * material.G_pa) - 1.0, 0.0), 0.499)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, pose.q)
    frame = fem.Frame()
    body_nodes: dict[int, list[tuple[np.ndarray, int]]] = {}

    def node_on(body: int, xyz: np.ndarray, name: str = "") -> int:
        for where, idx in body_nodes.setdefault(body, []):
            if np.linalg.norm(where - xyz) < 1e-9:
                return idx
        idx = frame.add_node(*xyz, name=name)
        body_nodes[body].append((xyz, idx))
        return idx

    member_elements = {}
    inertias = _link_inertias(model)
    link_mass = {name: inertia.mass for name, _, inertia in inertias}
    for link, (b, length, h) in members.items():
        fid = model.getFrameId(link)
        placement = data.oMf[fid]
        body = model.frames[fid].parentJoint
        if body == 0 or link in _LUMPED:
            continue  # the fixed base (below the clamp) and the rigid gripper plate
        start = placement.translation.copy()
        end = placement.act(np.array([0.0, length, 0.0]))
        key = section_key(link)
        wall = p[f"{key}_wall_m"]
        if section_method == "warping":
            section = warping_rectangle(b, h, wall, poissons_ratio=poisson)
        else:
            section = fem.hollow_rectangle(b, h, wall) if wall > 0 else fem.rectangle(b, h)
        _check_member_mass(link, link_mass.get(link, 0.0), p["link_density_kgm3"] * section.area_m2 * length, robot.config)
        section = section.scaled(fA=f["fA"], fIy=f["fIy"], fIz=f["fIz"], fJ=f["fJ"])
        i, j = node_on(body, start, f"{link}:0"), node_on(body, end, f"{link}:1")
        member = frame.add_member(i, j, counts.get(link, 1), material, section, formulation=formulation,
                                  ref_vector=placement.rotation[:, 2], ref_axis="z", torsional_inertia=torsional_inertia, name=link)
        member_elements[link] = list(member.elements)
    # pins: every one-DOF joint of the tree joins its parent body to its child body
    actuated = set(robot.actuated_joints)
    point_nodes = {}
    for j in range(1, model.njoints):
        name = model.names[j]
        if name == "J_yaw":
            continue  # the turntable is clamped at A1 instead
        oMj = data.oMi[j]
        axis = _joint_axis(model, data, j)
        parent = model.parents[j]
        xyz = oMj.translation.copy()
        if name == "J_gripper":
            continue  # the gripper is a lumped mass on the end member
        a, c = _find_node(body_nodes, parent, xyz), _find_node(body_nodes, j, xyz)
        if a is None or c is None:
            continue  # a body without members at this pin (massless frame holders)
        if name in actuated:
            if joint_stiffness_nm_per_rad is None:
                frame.add_hinge(a, c, axis, locked=True, name=name)
            else:
                frame.add_hinge(a, c, axis, stiffness_nm_per_rad=joint_stiffness_nm_per_rad, name=name)
        else:
            frame.add_hinge(a, c, axis, name=name)
    for closure in robot.closures:
        if closure.type != "point":
            continue
        f1, f2 = model.getFrameId(closure.frame1), model.getFrameId(closure.frame2)
        b1, b2 = model.frames[f1].parentJoint, model.frames[f2].parentJoint
        xyz = data.oMf[f1].translation.copy()
        a, c = _find_node(body_nodes, b2, xyz), _find_node(body_nodes, b1, xyz)
        frame.add_hinge(a, c, _joint_axis(model, data, b1), name=closure.name)
    # every body that is not a beam member (motors + reducers, the gripper) is a rigid body
    # on the node of its carrier nearest to its centre of mass, with its exact offset and
    # rotary inertia, read from where Pinocchio keeps it (fixed-joint links are merged)
    for name, joint, inertia in inertias:
        if joint == 0 or inertia.mass <= 0.0:
            continue  # the fixed base (pedestal, motor 1) is below the clamp
        if name in member_elements:
            continue  # carried by its beam elements
        carrier = joint
        while carrier not in body_nodes and carrier != 0:
            carrier = model.parents[carrier]  # a body without members (the gripper) rides on its parent
        if carrier == 0:
            raise ModelError(f"link {name!r} of configuration {robot.config} has mass but no beam member to carry it")
        placement = data.oMi[joint]
        com = placement.act(inertia.lever)
        node = min((idx for _, idx in body_nodes[carrier]), key=lambda k: np.linalg.norm(frame.nodes[k].xyz_m - com))
        rotation = placement.rotation
        tensor = rotation @ inertia.inertia @ rotation.T
        frame.add_mass(node, inertia.mass, inertia_kgm2=0.5 * (tensor + tensor.T), offset_m=com - frame.nodes[node].xyz_m, name=name)
        point_nodes[name] = node
    base = _find_node(body_nodes, model.getJointId("J_yaw"), data.oMi[model.getJointId("J_yaw")].translation)
    frame.fix(base, "all")
    for point in robot.point_names():
        fid = model.getFrameId(point)
        node = _find_node(body_nodes, model.frames[fid].parentJoint, data.oMf[fid].translation)
        if node is not None:
            point_nodes[point] = node
    end = point_nodes["A13"]
    return BeamModel(robot.config, pose, frame, point_nodes, end, member_elements, f,
                     {"elements": {k: counts.get(k, 1) for k in member_elements}, "formulation": formulation,
                      "joint_stiffness_nm_per_rad": joint_stiffness_nm_per_rad, "section_method": section_method})


def _link_inertias(model: pin.Model) -> list[tuple[str, int, pin.Inertia]]:
    """Every URDF link's inertia as Pinocchio keeps it: ``(link, joint, inertia in the joint frame)``.

    Pinocchio's URDF parser merges a link attached by a fixed joint into its parent body:
    its inertia is added to ``model.inertias[joint]`` and kept on the fixed-joint frame,
    while the link's own (body) frame carries none. The link a joint moves gets what is
    left of ``model.inertias[joint]`` once the merged links are taken out.
    """
    own = {j: model.inertias[j].copy() for j in range(model.njoints)}
    merged, body_of = [], {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY:
            body_of[frame.parentFrame] = frame.name
    for k, frame in enumerate(model.frames):
        if frame.type == pin.FrameType.FIXED_JOINT and frame.inertia.mass > 0.0:
            inertia = frame.placement.act(frame.inertia)
            own[frame.parentJoint] = own[frame.parentJoint] - inertia
            merged.append((body_of.get(k, frame.name), frame.parentJoint, inertia))
    for k, frame in enumerate(model.frames):
        j = frame.parentJoint
        # what is left of a body without a link inertial of its own is round-off: drop it
        if frame.type == pin.FrameType.JOINT and k in body_of and own[j].mass > 1e-12 * model.inertias[j].mass:
            merged.append((body_of[k], j, own[j]))
    return merged


def _check_member_mass(link: str, mass_kg: float, beam_kg: float, config: str) -> None:
    """The beam elements of a member carry exactly its link's mass (both are rho A L)."""
    if not np.isclose(beam_kg, mass_kg, rtol=1e-9, atol=0.0):
        raise ModelError(
            f"member {link!r} of configuration {config}: its beam elements weigh {beam_kg:.9g} kg but its URDF link "
            f"{mass_kg:.9g} kg; the section in the model and the link's inertial must agree"
        )


def _joint_axis(model: pin.Model, data: pin.Data, joint: int) -> np.ndarray:
    """World direction of a revolute joint's axis."""
    shortname = model.joints[joint].shortname()
    local = {"JointModelRX": [1.0, 0, 0], "JointModelRY": [0, 1.0, 0], "JointModelRZ": [0, 0, 1.0]}.get(shortname)
    if local is None:
        local = model.joints[joint].extract().axis if hasattr(model.joints[joint].extract(), "axis") else [1.0, 0, 0]
    return data.oMi[joint].rotation @ np.asarray(local, float)


def _find_node(body_nodes, body: int, xyz) -> int | None:
    for where, idx in body_nodes.get(body, []):
        if np.linalg.norm(where - np.asarray(xyz)) < 1e-9:
            return idx
    return None
