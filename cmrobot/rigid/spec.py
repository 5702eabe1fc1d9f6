"""What a URDF cannot say: loop cuts, joint couplings, actuation and the host-angle map.

They are declared in a ``<cmrobot>`` element of the model file (ignored by URDF parsers)::

    <cmrobot config="D">
      <actuated index="1" joint="J_yaw" motor="motor1" at="A1"/>
      <closure name="leveling_stage1" type="point" frame1="A7" frame2="A10"/>
      <closure name="chain_D_bevel" type="joint_coupling" offset="0">
        <term joint="J_gripper" coefficient="1"/> ...
      </closure>
      <host_map rows="1 0 0 0; 0 1 0 0; 0 1 1 0; 0 0 0 0.5"/>
    </cmrobot>

* ``point``: the origins of ``frame1`` and ``frame2`` (on two bodies of the tree) coincide
  (three equations, world frame) -- a revolute pair that was cut to make the tree;
* ``joint_coupling``: ``sum(coefficient * q[joint]) = offset`` [rad] -- gears.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import ModelError

__all__ = ["Actuator", "ClosureSpec", "ModelSpec", "parse_model_spec"]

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
class ModelSpec:
    """Everything declared in a model's ``<cmrobot>`` element."""

    config: str
    actuators: tuple[Actuator, ...]
    closures: tuple[ClosureSpec, ...]
    host_map: np.ndarray = field(default_factory=lambda: np.eye(4))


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
    return ModelSpec(node.get("config", ""), tuple(actuators), tuple(closures), host_map)
