"""Loaders: the CM robot configurations and any URDF with declared closures."""

from __future__ import annotations

import functools
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError
from cmrobot.rigid.build import check_config
from cmrobot.rigid.params import resolve_params
from cmrobot.rigid.payload import Payload, attach_payload, check_rated
from cmrobot.rigid.robot import Robot
from cmrobot.rigid.spec import Actuator, ClosureSpec, ModelSpec, parse_model_spec
from cmrobot.rigid.template import model_template
from cmrobot.rigid.workspace import PAPER_HOST_LIMITS_DEG, Workspace
from cmrobot.rigid.xacro_compile import compile_xacro_file

__all__ = ["build_pinocchio_model", "load", "load_urdf"]


def build_pinocchio_model(urdf_text: str) -> pin.Model:
    """Pinocchio model of a URDF string; parser errors become ModelError."""
    try:
        return pin.buildModelFromXML(urdf_text)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"Pinocchio cannot parse the URDF: {exc}") from exc


def load(config: str = "A", tol_m: float = 1e-10, *, payload: Payload | None = None, allow_overload: bool = False,
         **params) -> Robot:
    """Load configuration ``config`` of the CM robot.

    Args:
        config: ``"A"`` (host), ``"B"``, ``"C"`` or ``"D"``.
        tol_m: Closure tolerance [m].
        payload: A box fixed to the gripper at A13 (:class:`~cmrobot.rigid.payload.Payload`),
            part of the Pinocchio model (and so of the beam model); None: empty gripper.
        allow_overload: Accept a payload heavier than ``rated_payload_kg``.
        **params: Parameter overrides (SI units, angles in deg), see
            :data:`cmrobot.rigid.params.PARAMETERS`.

    Returns:
        A new :class:`~cmrobot.rigid.robot.Robot` with its loops, theta1..theta4 and
        workspace. Xacro runs once per configuration and process, with symbolic
        parameters; a parameter set only replays its numbers into a copy of the model
        (:mod:`cmrobot.rigid.template`): no Xacro compilation, whatever ``params`` are.
    """
    config = check_config(config)
    resolved = resolve_params(params)
    template = model_template(config)
    outputs = template.outputs(resolved)
    spec = template.spec(outputs)
    model = template.model(outputs)
    if payload is not None:
        check_rated(payload, resolved, allow_overload=allow_overload)
        model = attach_payload(model, payload, resolved)
    limits = np.radians(PAPER_HOST_LIMITS_DEG)
    workspace = Workspace(config, limits[:, 0], limits[:, 1], spec.host_map, tuple(a.joint for a in spec.actuators))
    return Robot(model, spec, workspace, urdf=functools.partial(template.urdf, outputs), params=resolved, tol_m=tol_m,
                 payload=payload)


def _as_closure(item) -> ClosureSpec:
    if isinstance(item, ClosureSpec):
        return item
    if isinstance(item, Mapping):
        return ClosureSpec(**item)
    if isinstance(item, (tuple, list)) and len(item) == 3:
        return ClosureSpec(name=f"{item[0]}-{item[1]}", type=item[2], frame1=item[0], frame2=item[1])
    raise ModelError(f"closure {item!r} must be a ClosureSpec, a dict of its fields or (frame1, frame2, type)")


def load_urdf(
    path,
    closures: Iterable | None = None,
    actuated_joints: Iterable[str] | None = None,
    tol_m: float = 1e-10,
    xacro_args: Mapping[str, str] | None = None,
) -> Robot:
    """Load any URDF (or ``.xacro``) the same way as the CM robot.

    Closures and actuation come from the file's ``<cmrobot>`` element when present;
    ``closures`` and ``actuated_joints`` override them. Without either, every one-DOF
    joint is actuated, in model order, and the workspace is the joint-limit box.

    Args:
        path: URDF or Xacro file.
        closures: ``ClosureSpec`` objects, dicts of their fields or ``(frame1, frame2, "point")``.
        actuated_joints: Joint names given as theta1..thetaN.
        xacro_args: Substitution arguments when ``path`` is a Xacro file.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"URDF file {str(path)!r} does not exist")
    if path.suffix == ".xacro":
        text = compile_xacro_file(path, xacro_args)
    else:
        text = path.read_text(encoding="utf-8")
    spec = parse_model_spec(text)
    model = build_pinocchio_model(text)
    if actuated_joints is not None:
        actuators = tuple(Actuator(i + 1, name) for i, name in enumerate(actuated_joints))
    elif spec is not None:
        actuators = spec.actuators
    else:
        actuators = tuple(
            Actuator(i + 1, model.names[j])
            for i, j in enumerate(j for j in range(1, model.njoints) if model.joints[j].nq == 1)
        )
    closure_list = tuple(_as_closure(c) for c in closures) if closures is not None else (spec.closures if spec else ())
    host_map = spec.host_map if (spec is not None and actuated_joints is None) else np.eye(len(actuators))
    name = spec.config if (spec is not None and spec.config) else model.name
    for actuator in actuators:
        if not model.existJointName(actuator.joint):
            valid = [model.names[j] for j in range(1, model.njoints)]
            raise ModelError(f"actuated joint {actuator.joint!r} is not in {str(path)!r}; joints are: {', '.join(valid)}")
    lower = np.array([model.lowerPositionLimit[model.joints[model.getJointId(a.joint)].idx_q] for a in actuators])
    upper = np.array([model.upperPositionLimit[model.joints[model.getJointId(a.joint)].idx_q] for a in actuators])
    if spec is not None and spec.config in ("A", "B", "C", "D") and actuated_joints is None:
        limits = np.radians(PAPER_HOST_LIMITS_DEG)
        lower, upper = limits[:, 0], limits[:, 1]
    workspace = Workspace(name, lower, upper, host_map, tuple(a.joint for a in actuators))
    return Robot(model, ModelSpec(name, actuators, closure_list, host_map), workspace, urdf=text, tol_m=tol_m)
