"""Bridge from the rigid layer to the FEM layer: the beam frame of a robot at a pose.

What the beam model consists of is declared in the model's ``<cmrobot><beam>`` element
(:class:`cmrobot.rigid.spec.BeamSpec`): the clamp frame, the members, the lumped bodies
and the end point. Everything else comes from the Pinocchio model (frame placements,
joint placements and axes, body inertias) and from ``robot.params`` (section sizes under
each member's declared prefix, the material); the URDF text is not read.

* A member runs from its link's frame to its declared end frame (both on one rigid body,
  along the link's +y) and is split into its declared number of Timoshenko elements; its
  section (height along the link's z, width along the pin axis, the link's x) is
  orientated by the link frame (a reference vector, continuous through the vertical).
* Member ends of one body that coincide are one node. Where two bodies meet at a pin (a
  revolute joint of the tree, or a ``point`` loop cut) each has its own node and a hinge
  joins them, releasing the rotation about the pin axis; actuated joints are locked (a
  motor and reducer holding their joint) or, optionally, a torsional spring.
* A lumped body (motor + reducer, the gripper, a carried payload) is a rigid body with its exact offset and
  rotary inertia, read from where Pinocchio keeps it (links on fixed joints are merged
  into their parent body), on the node at its declared frame. Every body with mass after
  the clamp is a member or a lumped body, so no mass is left out.
* The body carrying the clamp frame is clamped there (the bodies before it in the tree are
  the rigid base).

The topology depends on the declarations only; the geometry follows the pose. Every node,
element, hinge and body is kept in the frame of the rigid body that carries it, so that
:meth:`BeamModel.geometry_at` gives the model's :class:`fem.FrameGeometry` at any other
closed pose from one forward-kinematics pass (for :class:`fem.FrameAssembler`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from cmrobot import fem
from cmrobot.errors import InputError, ModelError, translate_fem_errors
from cmrobot.fem.section_solver import warping_rectangle
from cmrobot.rigid.payload import PAYLOAD_FRAME
from cmrobot.rigid.robot import Pose, Robot
from cmrobot.rigid.spec import BeamSpec, LumpedSpec, MemberSpec

__all__ = ["SECTION_METHODS", "BeamModel", "build_beam_model"]

#: How member sections are computed (see :func:`build_beam_model`).
SECTION_METHODS = ("warping", "hand")
#: Points of one body closer than this are one node [m].
COINCIDENT_M = 1e-9
#: Local axis of Pinocchio's revolute joint models.
_REVOLUTE_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class BeamModel:
    """The beam frame of a configuration at a pose.

    Attributes:
        config: Configuration name.
        pose: The closed pose it was built at.
        frame: The :class:`fem.Frame` (nodes in m, world axes).
        point_nodes: Named point / lumped body -> node index.
        end_node: Node of the declared end point (A13: the excitation and output node).
        member_elements: Member (link) name -> element indices.
        factors: Section scale factors used (fA, fIy, fIz, fJ).
        options: Everything else needed to rebuild it (element counts, formulation, ...).
        model: The Pinocchio model the geometry follows.
        node_bodies, element_bodies, hinge_bodies, mass_bodies: Pinocchio joint index of the
            rigid body carrying each node, element, hinge axis and lumped body.
        node_local_m: Node coordinates in their body's frame [m], (n_nodes, 3).
        element_local_rotations: Element section frames in their body's frame, (n_elements, 3, 3).
        hinge_local_axes: Hinge axes in their body's frame, (n_hinges, 3).
        mass_local_com_m: Centres of mass of the lumped bodies in their own body's frame [m].
        mass_local_inertia_kgm2: Their rotary inertia about the centre of mass in that frame [kg m^2].
    """

    config: str
    pose: Pose
    frame: fem.Frame
    point_nodes: dict
    end_node: int
    member_elements: dict
    factors: dict
    options: dict = field(default_factory=dict)
    model: pin.Model = field(default=None, repr=False)
    node_bodies: np.ndarray = field(default=None, repr=False)
    node_local_m: np.ndarray = field(default=None, repr=False)
    element_bodies: np.ndarray = field(default=None, repr=False)
    element_local_rotations: np.ndarray = field(default=None, repr=False)
    hinge_bodies: np.ndarray = field(default=None, repr=False)
    hinge_local_axes: np.ndarray = field(default=None, repr=False)
    mass_bodies: np.ndarray = field(default=None, repr=False)
    mass_local_com_m: np.ndarray = field(default=None, repr=False)
    mass_local_inertia_kgm2: np.ndarray = field(default=None, repr=False)

    @property
    def n_elements(self) -> int:
        """Number of beam elements."""
        return len(self.frame.elements)

    def geometry_at(self, q: np.ndarray, data: pin.Data | None = None) -> fem.FrameGeometry:
        """The frame's geometry at the (closed) configuration ``q``: every node, section,
        pin axis and lumped body moved with the rigid body that carries it.

        Args:
            q: Pinocchio configuration of a closed pose (the caller closes the loops).
            data: Pinocchio data to use (default: a new one).
        """
        data = self.model.createData() if data is None else data
        pin.forwardKinematics(self.model, data, q)
        rotation = np.array([p.rotation for p in data.oMi])
        origin = np.array([p.translation for p in data.oMi])
        nodes = np.einsum("nij,nj->ni", rotation[self.node_bodies], self.node_local_m) + origin[self.node_bodies]
        elements = np.einsum("eij,ekj->eik", self.element_local_rotations, rotation[self.element_bodies])
        axes = np.einsum("hij,hj->hi", rotation[self.hinge_bodies], self.hinge_local_axes)
        r = rotation[self.mass_bodies]
        com = np.einsum("mij,mj->mi", r, self.mass_local_com_m) + origin[self.mass_bodies]
        inertia = np.einsum("mij,mjk,mlk->mil", r, self.mass_local_inertia_kgm2, r)
        node_of_mass = np.array([m.node for m in self.frame.masses], dtype=int)
        return fem.FrameGeometry(nodes, elements, axes, inertia, com - nodes[node_of_mass])

    @translate_fem_errors
    def at(self, pose: Pose) -> BeamModel:
        """The same beam model at another closed pose of the same robot."""
        return replace(self, pose=pose, frame=self.frame.with_geometry(self.geometry_at(pose.q)))


class _Builder:
    """Collects the beam model's entities with the body (joint index) carrying each."""

    def __init__(self, robot: Robot, pose: Pose) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        pin.framesForwardKinematics(self.model, self.data, pose.q)
        self.frame = fem.Frame()
        self.body_nodes: dict[int, list[tuple[np.ndarray, int]]] = {}
        self.node_bodies: list[int] = []
        self.node_local: list[np.ndarray] = []
        self.element_bodies: list[int] = []
        self.element_local: list[np.ndarray] = []
        self.hinge_bodies: list[int] = []
        self.hinge_local: list[np.ndarray] = []
        self.mass_bodies: list[int] = []
        self.mass_com: list[np.ndarray] = []
        self.mass_inertia: list[np.ndarray] = []

    def body_name(self, body: int) -> str:
        return self.model.names[body] if body else "the universe"

    def frame_id(self, name: str, what: str) -> int:
        if not self.model.existFrame(name):
            raise ModelError(f"{what}: frame {name!r} is not in the model of configuration {self.robot.config}")
        return self.model.getFrameId(name)

    def world(self, body: int, local: np.ndarray) -> np.ndarray:
        placement = self.data.oMi[body]
        return placement.rotation @ local + placement.translation

    def find(self, body: int, local: np.ndarray) -> int | None:
        for where, idx in self.body_nodes.get(body, []):
            if np.linalg.norm(where - local) < COINCIDENT_M:
                return idx
        return None

    def node(self, body: int, local: np.ndarray, name: str = "") -> int:
        idx = self.find(body, local)
        if idx is None:
            idx = self.frame.add_node(*self.world(body, local), name=name)
            self.body_nodes.setdefault(body, []).append((local, idx))
            self.node_bodies.append(body)
            self.node_local.append(np.array(local, float))
        return idx

    def node_at(self, body: int, local: np.ndarray, what: str) -> int:
        idx = self.find(body, local)
        if idx is None:
            raise ModelError(
                f"{what}: body {self.body_name(body)!r} of configuration {self.robot.config} has no beam node at "
                f"{np.round(self.world(body, local), 6).tolist()} m; declare a member of that body ending there "
                "(<cmrobot><beam><member>)"
            )
        return idx

    def member(self, link: str, body: int, start: np.ndarray, end: np.ndarray, count: int, material, section,
               rotation_local: np.ndarray, **options) -> list[int]:
        i, j = self.node(body, start, f"{link}:0"), self.node(body, end, f"{link}:1")
        ref = self.data.oMi[body].rotation @ rotation_local[:, 2]
        member = self.frame.add_member(i, j, count, material, section, ref_vector=ref, ref_axis="z", name=link, **options)
        for k in range(1, len(member.nodes) - 1):  # interior nodes on the straight member
            self.node_bodies.append(body)
            self.node_local.append(start + (end - start) * (k / count))
        rotation = self.data.oMi[body].rotation
        for e in member.elements:
            self.element_bodies.append(body)
            self.element_local.append(self.frame.elements[e].rotation @ rotation)
        return list(member.elements)

    def hinge(self, master: int, slave: int, body: int, axis_local: np.ndarray, name: str, **options) -> None:
        self.frame.add_hinge(master, slave, self.data.oMi[body].rotation @ axis_local, name=name, **options)
        self.hinge_bodies.append(body)
        self.hinge_local.append(np.array(axis_local, float))

    def mass(self, node: int, body: int, inertia: pin.Inertia, name: str) -> None:
        rotation = self.data.oMi[body].rotation
        com = self.world(body, inertia.lever)
        tensor = rotation @ inertia.inertia @ rotation.T
        self.frame.add_mass(node, inertia.mass, inertia_kgm2=0.5 * (tensor + tensor.T),
                            offset_m=com - self.frame.nodes[node].xyz_m, name=name)
        self.mass_bodies.append(body)
        self.mass_com.append(np.array(inertia.lever, float))
        self.mass_inertia.append(np.array(inertia.inertia, float))


def _check_options(robot: Robot, elements, factors, section_method: str) -> tuple[BeamSpec, dict, dict]:
    beam = robot.spec.beam if robot.spec is not None else None
    if beam is None or "link_young_pa" not in robot.params:
        raise ModelError(
            f"robot {robot.config!r} declares no beam model (a <beam> element in its <cmrobot> spec) or carries no "
            "material and section parameters; build the beam model from cmrobot.load(config, **params)"
        )
    counts = {m.link: m.elements for m in beam.members}
    for name, n in (elements or {}).items():
        if name not in counts:
            raise InputError(f"elements: {name!r} is not a member of configuration {robot.config}; members are {sorted(counts)}")
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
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
    return beam, counts, f


def _section_size(robot: Robot, prefix: str, link: str) -> tuple[float, float, float]:
    names = (f"{prefix}_b_m", f"{prefix}_h_m", f"{prefix}_wall_m")
    missing = [n for n in names if n not in robot.params]
    if missing:
        raise ModelError(f"member {link!r}: its section {prefix!r} needs the parameters {', '.join(missing)}, which the model lacks")
    b, h, wall = (float(robot.params[n]) for n in names)
    return b, h, wall


@translate_fem_errors
def build_beam_model(
    robot: Robot,
    pose: Pose,
    *,
    elements: Mapping[str, int] | None = None,
    factors: Mapping[str, float] | None = None,
    formulation: str = "timoshenko",
    reducer_stiffness_nm_per_rad: float | None = None,
    torsional_inertia: str = "polar",
    section_method: str = "warping",
) -> BeamModel:
    """Beam frame of ``robot`` at ``pose`` (see the module docstring).

    Args:
        robot: A robot whose model declares its beam model (``<cmrobot><beam>``) and carries
            the material and section parameters (``cmrobot.load``).
        pose: A closed pose.
        elements: Elements per member (link name -> count), overriding the declared counts.
        factors: Section scale factors ``fA, fIy, fIz, fJ`` (paper's fitting factors; 1 = none).
        formulation: ``"timoshenko"`` (default), ``"paper"`` or ``"euler-bernoulli"``.
        reducer_stiffness_nm_per_rad: None: actuated joints locked; else a torsional spring.
        torsional_inertia: ``"polar"`` (rho Ip, default) or ``"torsion_constant"`` (rho J,
            OpenSees' convention -- for peer comparisons).
        section_method: ``"warping"`` (default): A, I, J and both shear areas of every
            member from the warping-function analysis (:mod:`fem.section_solver`);
            ``"hand"``: the closed forms with k = 6/5 and Bredt's J (the paper's
            assumption; thin boxes get shear areas 1.5-3 x too large).

    Raises:
        InputError: unknown member in ``elements`` or a bad factor.
        ModelError: a declaration that does not fit the model: an unknown frame, a member
            whose end frame is on another body or off its axis, a missing section
            parameter, a pin or point without a beam node, a joint that is not revolute,
            a body with mass that is neither a member nor lumped (each names it).
        MechanismError: raised later by ``frame.assemble()`` if the frame is still a mechanism.
    """
    beam, counts, f = _check_options(robot, elements, factors, section_method)
    material, poisson = _link_material(robot.params)
    b = _Builder(robot, pose)
    clamp_fid = b.frame_id(beam.clamp, "<beam clamp>")
    clamp_body = b.model.frames[clamp_fid].parentJoint
    modelled = _bodies_after(b.model, clamp_body)
    inertias = _link_inertias(b.model)
    member_elements = _add_members(
        b, beam, counts, f, modelled, {name: inertia.mass for name, _, inertia in inertias}, material, poisson,
        formulation=formulation, torsional_inertia=torsional_inertia, section_method=section_method,
    )
    _add_pins(b, modelled, clamp_body, reducer_stiffness_nm_per_rad)
    _add_loop_cuts(b)
    point_nodes = _add_lumped_bodies(b, beam, inertias, modelled)
    _check_every_mass_modelled(robot.config, inertias, modelled, member_elements, set(point_nodes))
    _clamp(b, beam, clamp_fid, clamp_body)
    end = _add_point_nodes(b, beam, point_nodes)
    options = {"elements": {k: counts[k] for k in member_elements}, "formulation": formulation,
               "reducer_stiffness_nm_per_rad": reducer_stiffness_nm_per_rad, "section_method": section_method,
               "torsional_inertia": torsional_inertia}
    return _beam_model(b, pose, point_nodes, end, member_elements, f, options)


def _link_material(params: Mapping[str, float]) -> tuple[fem.Material, float]:
    """The links' material (E, G [Pa], rho [kg/m^3]) and its Poisson ratio E/2G - 1, held in [0, 0.499]."""
    material = fem.Material(params["link_young_pa"], params["link_shear_pa"], params["link_density_kgm3"], name="6061-T6")
    poisson = min(max(material.E_pa / (2.0 * material.G_pa) - 1.0, 0.0), 0.499)
    return material, poisson


def _bodies_after(model: pin.Model, clamp_body: int) -> set[int]:
    """The clamp's body and every body after it in the tree (Pinocchio joint indices)."""
    modelled = {clamp_body}
    for j in range(clamp_body + 1, model.njoints):  # Pinocchio numbers a joint after its parent
        if model.parents[j] in modelled:
            modelled.add(j)
    return modelled


def _add_members(b: _Builder, beam: BeamSpec, counts: Mapping[str, int], f: Mapping[str, float], modelled: set,
                 link_mass: Mapping[str, float], material: fem.Material, poisson: float, *, formulation: str,
                 torsional_inertia: str, section_method: str) -> dict[str, list[int]]:
    """Every declared member as its beam elements: member (link) name -> element indices."""
    member_elements = {}
    for m in beam.members:
        body, start, end, length, rotation = _member_axis(b, m, beam.clamp, modelled)
        section = _member_section(b.robot, m, length, link_mass.get(m.link, 0.0), poisson, section_method, f)
        member_elements[m.link] = b.member(m.link, body, start, end, counts[m.link], material, section, rotation,
                                           formulation=formulation, torsional_inertia=torsional_inertia)
    return member_elements


def _member_axis(b: _Builder, m: MemberSpec, clamp: str, modelled: set) -> tuple[int, np.ndarray, np.ndarray, float, np.ndarray]:
    """A member's body, its ends in that body's frame [m], its length [m] and link rotation, checked to lie on its +y axis."""
    model, where = b.model, f"<member link={m.link!r}>"
    fid, end_fid = b.frame_id(m.link, where), b.frame_id(m.end, where)
    body = model.frames[fid].parentJoint
    if body not in modelled:
        raise ModelError(f"{where}: its body {b.body_name(body)!r} is not after the clamp {clamp!r}")
    if model.frames[end_fid].parentJoint != body:
        raise ModelError(f"{where}: its end frame {m.end!r} is on body {b.body_name(model.frames[end_fid].parentJoint)!r}, "
                         f"not on the member's body {b.body_name(body)!r}")
    placement = model.frames[fid].placement
    start, end = placement.translation.copy(), model.frames[end_fid].placement.translation.copy()
    d, y = end - start, placement.rotation[:, 1]
    length = float(np.linalg.norm(d))
    if length <= COINCIDENT_M or np.linalg.norm(d - (d @ y) * y) > COINCIDENT_M or d @ y <= 0:
        raise ModelError(f"{where}: its end frame {m.end!r} is not on the link's +y axis (the member axis); "
                         f"it is {np.round(d, 9).tolist()} m from the link frame in body {b.body_name(body)!r}")
    return body, start, end, length, placement.rotation


def _member_section(robot: Robot, m: MemberSpec, length_m: float, link_mass_kg: float, poisson: float,
                    section_method: str, f: Mapping[str, float]) -> fem.Section:
    """A member's section (SI, by ``section_method``), checked to weigh its link's mass [kg], scaled by the factors ``f``."""
    width, height, wall = _section_size(robot, m.section, m.link)
    if section_method == "warping":
        section = warping_rectangle(width, height, wall, poissons_ratio=poisson)
    else:
        section = fem.hollow_rectangle(width, height, wall) if wall > 0 else fem.rectangle(width, height)
    _check_member_mass(m.link, link_mass_kg, robot.params["link_density_kgm3"] * section.area_m2 * length_m, robot.config)
    return section.scaled(fA=f["fA"], fIy=f["fIy"], fIz=f["fIz"], fJ=f["fJ"])


def _add_pins(b: _Builder, modelled: set, clamp_body: int, reducer_stiffness_nm_per_rad: float | None) -> None:
    """A hinge at every joint after the clamp, actuated ones locked or held by ``reducer_stiffness_nm_per_rad`` [N m/rad]."""
    model, actuated = b.model, set(b.robot.actuated_joints)
    for j in sorted(modelled - {clamp_body}):
        name, parent = model.names[j], model.parents[j]
        if j not in b.body_nodes:
            _check_carried(b, j, modelled)
            continue  # a body without members (the gripper): its bodies are lumped on its parent
        what = f"joint {name!r}"
        a = b.node_at(parent, model.jointPlacements[j].translation, what) if parent in b.body_nodes else None
        if a is None:
            raise ModelError(f"{what}: its parent body {b.body_name(parent)!r} has no beam member; declare one")
        c = b.node_at(j, np.zeros(3), what)
        hold = {}
        if name in actuated:
            hold = {"locked": True} if reducer_stiffness_nm_per_rad is None else {"stiffness_nm_per_rad": reducer_stiffness_nm_per_rad}
        b.hinge(a, c, j, _joint_axis(model, j), name, **hold)


def _add_loop_cuts(b: _Builder) -> None:
    """A free hinge at every ``point`` loop cut, joining the nodes of its two bodies there."""
    model = b.model
    for closure in b.robot.closures:
        if closure.type != "point":
            continue  # joint couplings (gears) act on bodies the beam model carries rigidly
        f1, f2 = model.getFrameId(closure.frame1), model.getFrameId(closure.frame2)
        b1, b2 = model.frames[f1].parentJoint, model.frames[f2].parentJoint
        what = f"loop cut {closure.name!r}"
        a = b.node_at(b2, model.frames[f2].placement.translation, what)
        c = b.node_at(b1, model.frames[f1].placement.translation, what)
        b.hinge(a, c, b1, _joint_axis(model, b1), closure.name)


def _add_lumped_bodies(b: _Builder, beam: BeamSpec, inertias: list[tuple[str, int, pin.Inertia]], modelled: set) -> dict[str, int]:
    """Every lumped body (kg, offset m, kg m^2) on the node at its declared frame; returns link name -> node."""
    model, point_nodes = b.model, {}
    by_link = {name: (joint, inertia) for name, joint, inertia in inertias}
    for item in _lumped_bodies(beam, by_link):
        where = f"<lumped link={item.link!r}>"
        if item.link not in by_link:
            raise ModelError(f"{where}: no link of that name has mass in configuration {b.robot.config}")
        joint, inertia = by_link[item.link]
        carrier = joint
        while carrier not in b.body_nodes and carrier in modelled:
            carrier = model.parents[carrier]  # a body without members rides on its parent
        if carrier not in modelled:
            raise ModelError(f"{where}: its body {b.body_name(joint)!r} is not carried by a beam member after the clamp")
        at = b.frame_id(item.at, where)
        if model.frames[at].parentJoint != carrier:
            raise ModelError(f"{where}: its frame {item.at!r} is on body {b.body_name(model.frames[at].parentJoint)!r}, "
                             f"not on the carrying body {b.body_name(carrier)!r}")
        node = b.node_at(carrier, model.frames[at].placement.translation, where)
        b.mass(node, joint, inertia, item.link)
        point_nodes[item.link] = node
    return point_nodes


def _check_every_mass_modelled(config: str, inertias: list[tuple[str, int, pin.Inertia]], modelled: set,
                               members: Mapping[str, list[int]], lumped: set) -> None:
    """Every link with mass [kg] after the clamp is a beam member or a lumped body."""
    left = sorted(name for name, joint, inertia in inertias if joint in modelled and name not in members and name not in lumped)
    if left:
        raise ModelError(f"configuration {config}: the bodies {', '.join(map(repr, left))} have mass but are neither "
                         "beam members nor lumped bodies; declare them in <cmrobot><beam>")


def _clamp(b: _Builder, beam: BeamSpec, clamp_fid: int, clamp_body: int) -> None:
    """Fix every DOF of the node at the clamp frame (the bodies before it are the rigid base)."""
    clamp = b.node_at(clamp_body, b.model.frames[clamp_fid].placement.translation, f"<beam clamp={beam.clamp!r}>")
    b.frame.fix(clamp, "all")


def _add_point_nodes(b: _Builder, beam: BeamSpec, point_nodes: dict[str, int]) -> int:
    """Add the points on a node (within COINCIDENT_M [m]) and the end point to ``point_nodes``; returns the end node (A13)."""
    model = b.model
    for point in b.robot.point_names():
        fid = model.getFrameId(point)
        node = b.find(model.frames[fid].parentJoint, model.frames[fid].placement.translation)
        if node is not None:
            point_nodes[point] = node
    end_fid = b.frame_id(beam.end_point, "<beam end_point>")
    end = b.node_at(model.frames[end_fid].parentJoint, model.frames[end_fid].placement.translation, f"<beam end_point={beam.end_point!r}>")
    point_nodes[beam.end_point] = end
    return end


def _beam_model(b: _Builder, pose: Pose, point_nodes: dict[str, int], end: int, member_elements: dict[str, list[int]],
                f: dict[str, float], options: dict) -> BeamModel:
    """The :class:`BeamModel` of what ``b`` collected, its body-local description as arrays (m, kg m^2)."""

    def ints(values):
        return np.array(values, dtype=int)

    def floats(values, shape):
        return np.array(values, dtype=float).reshape(shape)

    return BeamModel(
        b.robot.config, pose, b.frame, point_nodes, end, member_elements, f, options, b.model,
        ints(b.node_bodies), floats(b.node_local, (-1, 3)), ints(b.element_bodies), floats(b.element_local, (-1, 3, 3)),
        ints(b.hinge_bodies), floats(b.hinge_local, (-1, 3)), ints(b.mass_bodies), floats(b.mass_com, (-1, 3)),
        floats(b.mass_inertia, (-1, 3, 3)),
    )


def _lumped_bodies(beam: BeamSpec, by_link: Mapping) -> tuple[LumpedSpec, ...]:
    """The declared lumped bodies, plus the payload (:mod:`cmrobot.rigid.payload`) when the
    model carries one: a rigid body with its offset on the node of the end point (A13)."""
    if PAYLOAD_FRAME in by_link:
        return (*beam.lumped, LumpedSpec(PAYLOAD_FRAME, beam.end_point))
    return tuple(beam.lumped)


def _check_carried(b: _Builder, joint: int, modelled: set) -> None:
    """A body without members may carry lumped bodies only, never a member body."""
    for k in modelled:
        ancestor = k
        while ancestor > joint:
            ancestor = b.model.parents[ancestor]
        if ancestor == joint and k in b.body_nodes:
            raise ModelError(f"body {b.body_name(k)!r} has beam members but hangs from {b.body_name(joint)!r}, which has none; "
                             "declare a member on it")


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
            f"member {link!r} of configuration {config}: its beam elements weigh {beam_kg:.9g} kg but its link "
            f"{mass_kg:.9g} kg; the declared section and end frame must match the link's inertial"
        )


def _joint_axis(model: pin.Model, joint: int) -> np.ndarray:
    """Axis of a revolute joint in its own (child body) frame."""
    kind = model.joints[joint].shortname()
    if kind in _REVOLUTE_AXES:
        return np.array(_REVOLUTE_AXES[kind])
    if kind == "JointModelRevoluteUnaligned":
        return np.asarray(model.joints[joint].extract().axis, float)
    raise ModelError(f"joint {model.names[joint]!r} is a {kind}; the beam model joins bodies by revolute joints only "
                     f"({', '.join(sorted(_REVOLUTE_AXES))}, JointModelRevoluteUnaligned)")
