"""What a URDF cannot say: loop cuts, joint couplings, actuation and the host-angle map.

They are declared in a ``<cmrobot>`` element of the model file (ignored by URDF parsers)::

    <cmrobot config="D">
      <actuated index="1" joint="J_yaw" motor="motor1" at="A1"/>
      <closure name="leveling_stage1" type="point" frame1="A7" frame2="A10"/>
      <closure name="chain_D_bevel" type="joint_coupling" offset="0">
        <term joint="J_gripper" coefficient="1"/> ...
      </closure>
      <host_map rows="1 0 0 0; 0 1 0 0; 0 1 1 0; 0 0 0 0.5"/>
      <beam clamp="A1" end_point="A13">
        <member link="big_arm" section="big_arm" elements="5" end="A4"/> ...
        <lumped link="motor3" at="B2"/> ...
      </beam>
    </cmrobot>

* ``point``: the origins of ``frame1`` and ``frame2`` (on two bodies of the tree) coincide
  (three equations, world frame) -- a revolute pair that was cut to make the tree;
* ``joint_coupling``: ``sum(coefficient * q[joint]) = offset`` [rad] -- gears;
* ``beam``: the beam model of the flexible layer (:mod:`cmrobot.bridge`). ``clamp``: the
  frame where the structure is clamped (the body carrying it and every body after it in
  the tree are modelled; the bodies before it are the rigid base). A ``member`` is a
  Timoshenko beam from the origin of its link's frame to the frame ``end`` (on the same
  body, along the link's +y), split into ``elements`` elements, whose box section is
  read from the parameters ``<section>_b_m``, ``<section>_h_m``, ``<section>_wall_m``.
  A ``lumped`` body is a rigid body (its mass and rotary inertia as Pinocchio keeps them)
  on the beam node at the frame ``at``; ``end_point`` is the frame of the excitation and
  output node.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import ModelError

__all__ = ["Actuator", "BeamSpec", "ClosureSpec", "LumpedSpec", "MemberSpec", "ModelSpec", "parse_model_spec"]

CLOSURE_TYPES = ("point", "joint_coupling")


@dataclass(frozen=True)
class ClosureSpec:
    """One loop cut or coupling.

    Attributes:
        name: Loop name.
        type: ``"point"`` or ``"joint_coupling"``.
        frame1, frame2: The two cut frames (``point`` only).
        terms: ``((joint, coefficient), ...)`` (``joint_coupling`` only), rad per rad.
        offset_rad: Right-hand side of the coupling [rad].
    """

    name: str
    type: str
    frame1: str = ""
    frame2: str = ""
    terms: tuple[tuple[str, float], ...] = ()
    offset_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.type not in CLOSURE_TYPES:
            raise ModelError(f"closure {self.name!r} has type {self.type!r}; allowed: {', '.join(CLOSURE_TYPES)}")
        if self.type == "point" and not (self.frame1 and self.frame2):
            raise ModelError(f"point closure {self.name!r} needs frame1 and frame2")
        if self.type == "joint_coupling" and not self.terms:
            raise ModelError(f"joint_coupling closure {self.name!r} needs at least one <term joint= coefficient=>")

    @property
    def size(self) -> int:
        """Number of scalar equations."""
        return 3 if self.type == "point" else 1


@dataclass(frozen=True)
class Actuator:
    """A motor-driven joint: theta_index (1-4), joint name, motor body, paper point."""

    index: int
    joint: str
    motor: str = ""
    at: str = ""


@dataclass(frozen=True)
class MemberSpec:
    """A beam member of the flexible model.

    Attributes:
        link: The link whose frame the member starts at (its section axes: width along the
            link's x, height along its z).
        section: Parameter prefix of its box section: ``<section>_b_m``, ``_h_m``, ``_wall_m``.
        elements: Number of beam elements it is split into (>= 1).
        end: Frame (on the same body) where the member ends.
    """

    link: str
    section: str
    elements: int
    end: str


@dataclass(frozen=True)
class LumpedSpec:
    """A rigid body of the flexible model carried by the beam node at frame ``at``."""

    link: str
    at: str


@dataclass(frozen=True)
class BeamSpec:
    """The beam model declared in ``<beam>``: clamp frame, end point, members, lumped bodies."""

    clamp: str
    end_point: str
    members: tuple[MemberSpec, ...]
    lumped: tuple[LumpedSpec, ...]

    def member(self, link: str) -> MemberSpec | None:
        """The member starting at ``link`` (None if there is none)."""
        return next((m for m in self.members if m.link == link), None)


@dataclass(frozen=True)
class ModelSpec:
    """Everything declared in a model's ``<cmrobot>`` element (``beam``: None if undeclared)."""

    config: str
    actuators: tuple[Actuator, ...]
    closures: tuple[ClosureSpec, ...]
    host_map: np.ndarray = field(default_factory=lambda: np.eye(4))
    beam: BeamSpec | None = None


def _float(element, attribute: str, where: str) -> float:
    text = element.get(attribute)
    try:
        return float(text)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{where}: attribute {attribute}={text!r} is not a number") from exc


def parse_model_spec(urdf_text: str) -> ModelSpec | None:
    """Read the ``<cmrobot>`` element of a URDF string; ``None`` when there is none.

    Raises:
        ModelError: malformed XML or declarations (names the element).
    """
    try:
        root = ET.fromstring(urdf_text)
    except ET.ParseError as exc:
        raise ModelError(f"malformed URDF XML: {exc}") from exc
    node = root.find("cmrobot")
    if node is None:
        return None
    actuators = []
    for element in node.findall("actuated"):
        index = int(_float(element, "index", "<actuated>"))
        joint = element.get("joint") or ""
        if not joint:
            raise ModelError(f"<actuated index={index}> has no joint attribute")
        actuators.append(Actuator(index, joint, element.get("motor", ""), element.get("at", "")))
    actuators.sort(key=lambda a: a.index)
    closures = []
    for element in node.findall("closure"):
        name = element.get("name") or f"closure{len(closures)}"
        terms = tuple(
            (term.get("joint", ""), _float(term, "coefficient", f"closure {name!r}")) for term in element.findall("term")
        )
        closures.append(
            ClosureSpec(
                name=name,
                type=element.get("type", "point"),
                frame1=element.get("frame1", ""),
                frame2=element.get("frame2", ""),
                terms=terms,
                offset_rad=float(element.get("offset", 0.0)),
            )
        )
    host_map = np.eye(len(actuators))
    hm = node.find("host_map")
    if hm is not None:
        try:
            host_map = np.array([[float(v) for v in row.split()] for row in hm.get("rows", "").split(";")])
        except ValueError as exc:
            raise ModelError(f"<host_map rows={hm.get('rows')!r}> is not a matrix of numbers") from exc
        if host_map.shape != (len(actuators), len(actuators)):
            raise ModelError(f"<host_map> is {host_map.shape}, expected {len(actuators)} x {len(actuators)}")
    return ModelSpec(node.get("config", ""), tuple(actuators), tuple(closures), host_map, _parse_beam(node.find("beam")))


def _required(element, attribute: str, where: str) -> str:
    value = (element.get(attribute) or "").strip()
    if not value:
        raise ModelError(f"{where} has no {attribute}= attribute")
    return value


def _parse_beam(node) -> BeamSpec | None:
    """The ``<beam>`` element as a :class:`BeamSpec` (None when absent)."""
    if node is None:
        return None
    clamp = _required(node, "clamp", "<beam>")
    end_point = _required(node, "end_point", "<beam>")
    members = []
    for element in node.findall("member"):
        link = _required(element, "link", "<beam><member>")
        where = f"<member link={link!r}>"
        count = element.get("elements", "1")
        try:
            elements = int(count)
        except ValueError as exc:
            raise ModelError(f"{where}: elements={count!r} is not an integer") from exc
        if elements < 1:
            raise ModelError(f"{where}: elements={elements} must be >= 1")
        members.append(MemberSpec(link, _required(element, "section", where), elements, _required(element, "end", where)))
    lumped = [LumpedSpec(_required(e, "link", "<beam><lumped>"), _required(e, "at", f"<lumped link={e.get('link')!r}>"))
              for e in node.findall("lumped")]
    for kind, names in (("member", [m.link for m in members]), ("lumped body", [b.link for b in lumped])):
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ModelError(f"<beam> declares the {kind} {', '.join(map(repr, twice))} more than once")
    both = sorted({m.link for m in members} & {b.link for b in lumped})
    if both:
        raise ModelError(f"<beam>: {', '.join(map(repr, both))} declared both as a member and as a lumped body")
    return BeamSpec(clamp, end_point, tuple(members), tuple(lumped))
