"""The CM robot's model as a template: Xacro runs once per configuration, symbolically.

:func:`model_template` traces the Xacro model of a configuration once per process
(:func:`~cmrobot.rigid.xacro_compile.trace_xacro_file`): the URDF text it returns holds a
token wherever a number depends on the parameters, and the tape replays those numbers
for any parameter set. A :class:`ModelTemplate` then gives, for resolved parameters,

* :meth:`~ModelTemplate.urdf` -- the URDF text, the tokens replaced by the replayed
  numbers (the very text Xacro prints for those parameters);
* :meth:`~ModelTemplate.spec` -- the ``<cmrobot>`` declarations (couplings, host map);
* :meth:`~ModelTemplate.model` -- a new Pinocchio model: a copy of the one parsed from the
  shipped defaults with every joint placement, frame placement and body inertia set from
  the numbers (:class:`~cmrobot.rigid.model_update.ModelUpdate`).

The Xacro file is the one source of the parameter -> number map; nothing here repeats
its formulas. Xacro never sees the numbers of a parameter set.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from importlib import resources

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError
from cmrobot.rigid.model_update import InertialRecord, JointRecord, ModelUpdate, UrdfNumbers
from cmrobot.rigid.params import PARAMETERS, default_params, resolve_params
from cmrobot.rigid.spec import ModelSpec, parse_model_spec
from cmrobot.rigid.symbolic import TOKEN, Program
from cmrobot.rigid.xacro_compile import trace_xacro_file

__all__ = ["ModelTemplate", "model_template"]

#: The top-level Xacro file of configurations A-D (package data of ``cmrobot.urdf``).
XACRO_NAME = "cm_robot.urdf.xacro"


class _Text:
    """Text with numeric slots: ``pieces[0] + v[slots[0]] + pieces[1] + ...``."""

    def __init__(self, text: str, output_of_node: Mapping[int, int]) -> None:
        parts = TOKEN.split(text)  # text, node, text, node, ..., text
        self.pieces = tuple(parts[0::2])
        self.slots = tuple(output_of_node[int(n)] for n in parts[1::2])

    def fill(self, outputs: list) -> str:
        out = [self.pieces[0]]
        for slot, piece in zip(self.slots, self.pieces[1:]):
            out += [str(outputs[slot]), piece]
        return "".join(out)


class ModelTemplate:
    """One configuration's model, for any parameter set (see the module docstring).

    Attributes:
        config: ``"A"``-``"D"``.
        program: Replays the parameter-dependent numbers (one output per distinct token).
        numbers: Where each joint origin and link inertial takes its numbers from.
        base_model: The Pinocchio model parsed from the URDF of the shipped defaults
            (the tree every parameter set shares; never handed out, only copied).
    """

    def __init__(self, config: str, traced_text: str, tape) -> None:
        self.config = config
        nodes = sorted({int(n) for n in TOKEN.findall(traced_text)})
        self.program: Program = tape.program(nodes)
        output_of_node = {node: k for k, node in enumerate(nodes)}
        self._text = _Text(traced_text, output_of_node)
        spec = ET.fromstring(traced_text).find("cmrobot")
        if spec is None:
            raise ModelError(f"the Xacro model of configuration {config} declares no <cmrobot> element")
        self._spec = _Text(f"<robot>{ET.tostring(spec, encoding='unicode')}</robot>", output_of_node)
        self.numbers = _urdf_numbers(traced_text, output_of_node)
        defaults = resolve_params(default_params())
        try:
            self.base_model = pin.buildModelFromXML(self.urdf(self.outputs(defaults)))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"Pinocchio cannot parse the URDF of configuration {config}: {exc}") from exc
        self._update = ModelUpdate(self.base_model, self.numbers)

    def outputs(self, params: Mapping[str, float]) -> list:
        """The parameter-dependent numbers for resolved ``params`` (SI units, deg)."""
        return self.program.evaluate(params)

    def urdf(self, outputs: list) -> str:
        """The URDF text for the numbers ``outputs`` (of :meth:`outputs`)."""
        return self._text.fill(outputs)

    def spec(self, outputs: list) -> ModelSpec:
        """The ``<cmrobot>`` declarations (actuators, closures, couplings, host map)."""
        return parse_model_spec(self._spec.fill(outputs))

    def model(self, outputs: list) -> pin.Model:
        """A new Pinocchio model for the numbers ``outputs``."""
        return self._update(np.asarray(outputs, dtype=float))


def _fields(element, attribute: str, count: int, output_of_node: Mapping[int, int], constants: list, where: str) -> tuple[int, ...]:
    """Indices of an attribute's numbers in ``[outputs..., constants...]``.

    A missing element or attribute is zeros (URDF's default origin); a constant is
    appended to ``constants``.
    """
    text = element.get(attribute) if element is not None else None
    words = ["0"] * count if text is None else text.split()
    if len(words) != count:
        raise ModelError(f"{where}: attribute {attribute}={text!r} must hold {count} numbers")
    out = []
    for word in words:
        token = TOKEN.fullmatch(word)
        if token:
            out.append(output_of_node[int(token.group(1))])
            continue
        try:
            constants.append(float(word))
        except ValueError as exc:
            raise ModelError(f"{where}: {attribute}={text!r} is not {count} numbers") from exc
        out.append(len(output_of_node) + len(constants) - 1)
    return tuple(out)


def _urdf_numbers(text: str, output_of_node: Mapping[int, int]) -> UrdfNumbers:
    """Where every joint origin and link inertial of the traced URDF takes its numbers."""
    root = ET.fromstring(text)
    constants: list[float] = []
    joints, inertials = [], []
    for joint in root.findall("joint"):
        name = joint.get("name")
        origin, axis, where = joint.find("origin"), joint.find("axis"), f"joint {name!r}"
        if axis is not None and TOKEN.search(axis.get("xyz", "")):
            raise ModelError(f"{where}: its axis depends on the parameters (the joint type would change)")
        joints.append(JointRecord(
            name, joint.get("type"), joint.find("parent").get("link"), joint.find("child").get("link"),
            _fields(origin, "xyz", 3, output_of_node, constants, where),
            _fields(origin, "rpy", 3, output_of_node, constants, where),
        ))
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        origin, inertia, where = inertial.find("origin"), inertial.find("inertia"), f"link {link.get('name')!r}"
        inertials.append(InertialRecord(
            link.get("name"),
            _fields(origin, "xyz", 3, output_of_node, constants, where),
            _fields(origin, "rpy", 3, output_of_node, constants, where),
            _fields(inertial.find("mass"), "value", 1, output_of_node, constants, where)[0],
            tuple(_fields(inertia, key, 1, output_of_node, constants, where)[0] for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
        ))
    return UrdfNumbers(tuple(joints), tuple(inertials), np.array(constants, dtype=float))


@functools.cache
def model_template(config: str) -> ModelTemplate:
    """The (cached) template of configuration ``config`` (``"A"``-``"D"``, checked by the caller)."""
    with resources.as_file(resources.files("cmrobot.urdf") / XACRO_NAME) as xacro:
        text, tape = trace_xacro_file(xacro, {"config": config}, list(PARAMETERS))
    return ModelTemplate(config, text, tape)
