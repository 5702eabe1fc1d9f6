"""The JSON documents of a pose, its inertia, modes, vibration and beam model, of a move,
of the configurations, slider limits and parameters: built here once, printed by the CLI's
``--json`` (angles in degrees: ``theta_deg``, ``host_theta_deg``) and answered by the
service (angles in radians: ``theta_rad``, ``host_theta_rad``); SI units otherwise.

The one option between the two is ``angles="deg"`` or ``"rad"``: the unit of the pose's
angles and the suffix of their names.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from cmrobot import fem
from cmrobot.errors import InputError
from cmrobot.rigid.params import PARAMETERS, default_params, resolve_params

__all__ = [
    "ANGLE_UNITS",
    "configuration_document",
    "cycle_document",
    "frame_document",
    "inertia_batch_document",
    "inertia_document",
    "limits_document",
    "modes_batch_document",
    "modes_document",
    "move_document",
    "payload_document",
    "parameter_bounds",
    "parameters_document",
    "pose_angles",
    "pose_document",
    "settling_document",
    "vibration_document",
]

#: Units a document may give the pose's angles in: the service's radians, the CLI's degrees.
ANGLE_UNITS = ("rad", "deg")
AngleUnit = Literal["rad", "deg"]


def parameter_bounds(name: str) -> tuple[float, float, bool]:
    """(lower, upper, lower_inclusive) of parameter ``name``: the registry's plausible range
    (:attr:`cmrobot.rigid.params.ParameterSpec.bounds`); a positive parameter excludes 0."""
    spec = PARAMETERS[name]
    lower, upper = spec.bounds
    return lower, upper, spec.kind != "positive"


def pose_angles(pose, *, angles: AngleUnit = "rad") -> dict:
    """``theta_<angles>`` and ``host_theta_<angles>`` of a pose, in rad or deg."""
    if angles not in ANGLE_UNITS:
        raise InputError(f"angles = {angles!r} must be one of {', '.join(ANGLE_UNITS)}")
    theta, host = pose.theta_rad, pose.host_theta_rad
    if angles == "deg":
        theta, host = np.degrees(theta), np.degrees(host)
    return {f"theta_{angles}": theta.tolist(), f"host_theta_{angles}": host.tolist()}


def _with_angles(doc: dict, pose, angles: AngleUnit) -> dict:
    """``doc`` (a result's ``to_dict()``, angles in deg) with its ``theta_deg`` /
    ``host_theta_deg`` given in ``angles`` (at the place they had; added at the end if absent)."""
    replaced = pose_angles(pose, angles=angles)
    names = dict(zip(("theta_deg", "host_theta_deg"), replaced))
    out = {names.get(k, k): (replaced[names[k]] if k in names else v) for k, v in doc.items()}
    return {**out, **replaced}


def pose_document(robot, pose, *, angles: AngleUnit = "rad") -> dict:
    """``cmrobot pose --json``: config, angles, q [rad], named points and motors [m], closure residual [m]."""
    return {
        "config": robot.config,
        **pose_angles(pose, angles=angles),
        "q": robot.joint_values(pose),
        "points": {k: v.tolist() for k, v in robot.frame_positions(pose).items()},
        "motors": {k: v.tolist() for k, v in robot.motor_positions(pose).items()},
        "closure_residual_m": pose.residual_m,
    }


def inertia_batch_document(batch, *, include_tensor: bool = False) -> dict:
    """The answer of a batch of poses (:class:`cmrobot.inertia.batch.InertiaBatch`): Jx, Jy, Jz
    [kg m^2] and the centre of mass [m] per pose in the order asked (NaN where ``errors``
    names the pose; the angles are not repeated), the tensors with ``include_tensor``, the
    mass [kg] and the largest closure gap [m]."""
    tensor = batch.inertia_tensor_kgm2
    return {
        "config": batch.config, "n_poses": int(len(batch.theta_rad)), "about_point_m": batch.about_point_m.tolist(),
        "include_fixed": batch.include_fixed, "Jx_kgm2": tensor[:, 0, 0].tolist(), "Jy_kgm2": tensor[:, 1, 1].tolist(),
        "Jz_kgm2": tensor[:, 2, 2].tolist(), "com_m": batch.com_m.tolist(),
        "inertia_tensor_kgm2": tensor.tolist() if include_tensor else None, "mass_kg": batch.mass_kg,
        "closure_residual_m": batch.closure_residual_m,
        "errors": [{"index": index, "message": message} for index, message in batch.errors],
    }


def inertia_document(result, pose, *, angles: AngleUnit = "rad") -> dict:
    """``cmrobot inertia --json``: Jx, Jy, Jz, tensor [kg m^2], mass [kg], COM [m], closure residual [m]."""
    return {**_with_angles(result.to_dict(), pose, angles), "closure_residual_m": pose.residual_m}


def _joints(robot, locked: bool) -> str:
    return "locked" if locked else f"reducer stiffness {robot.params['reducer_stiffness_nm_per_rad']:g} N m/rad"


def modes_document(robot, pose, modes, *, locked: bool, angles: AngleUnit = "rad") -> dict:
    """``cmrobot modes --json``: frequencies [Hz], A13's direction per mode, the first
    in-plane and lateral frequencies [Hz] (the rule of
    :meth:`cmrobot.dynamics.vibration.ModesResult.first_lateral_hz`: told apart by the
    direction A13 moves, among the modes that move it)."""
    return {**modes.to_dict(), **pose_angles(pose, angles=angles), "joints": _joints(robot, locked)}


def modes_batch_document(robot, batch) -> dict:
    """The answer of a batch of poses (:class:`cmrobot.dynamics.modes_batch.ModesBatch`): per pose
    in the order asked the lowest frequencies and the first in-plane and lateral ones [Hz]
    (the rule of :func:`modes_document`; NaN where ``errors`` names the pose; the angles are not
    repeated), the beam elements, the joints and the largest closure gap [m]."""
    return {
        "config": batch.config, "n_poses": int(len(batch.theta_rad)), "n_modes": batch.n_modes,
        "frequencies_hz": batch.frequencies_hz.tolist(), "first_in_plane_hz": batch.first_in_plane_hz.tolist(),
        "first_lateral_hz": batch.first_lateral_hz.tolist(), "n_elements": batch.n_elements or None,
        "joints": _joints(robot, batch.locked), "closure_residual_m": batch.closure_residual_m,
        "errors": [{"index": index, "message": message} for index, message in batch.errors],
    }


def vibration_document(robot, pose, result, *, locked: bool, include_response: bool, angles: AngleUnit = "rad") -> dict:
    """One configuration of ``cmrobot vibration``'s metrics.json: excitation, damping, the
    residual-vibration metrics of A13 along y and z, frequencies [Hz]; optionally the response."""
    doc = {
        "config": robot.config,
        **pose_angles(pose, angles=angles),
        "excitation": result.excitation.to_dict(),
        "damping": {"alpha_per_s": result.damping.alpha_per_s, "beta_s": result.damping.beta_s},
        "method": result.method,
        "joints": _joints(robot, locked),
        "metrics": result.metrics_dict(),
        "frequencies_hz": result.frequencies_hz.tolist(),
        "n_elements": result.n_elements,
        "record_s": result.t_end_s,
        "settled": result.settled,
        "settling": settling_document(result),
    }
    if include_response:
        doc.update(t_s=result.t_s.tolist(), y_m=result.y_m.tolist(), z_m=result.z_m.tolist())
    return doc


def settling_document(result) -> dict:
    """How the settling times of a :class:`~cmrobot.dynamics.vibration.VibrationResult` were
    decided: :meth:`~cmrobot.dynamics.vibration.VibrationResult.settling_dict`, the same
    as in ``cmrobot vibration``'s metrics.json."""
    return result.settling_dict()


def frame_document(robot, pose, beam, *, angles: AngleUnit = "rad") -> dict:
    """``cmrobot frame``: the beam model in fem-frame JSON with the robot's context under ``cmrobot``."""
    return {
        "cmrobot": {
            "config": robot.config,
            **pose_angles(pose, angles=angles),
            "excitation": {"node": beam.end_node, "point": "A13", "dof": "uz", "force_n": -50.0},
            "point_nodes": beam.point_nodes,
            "member_elements": beam.member_elements,
            "note": "nodes in m (world frame); each element carries E, G, rho, A, Iy, Iz, J, Ip, k and its local axes "
                    "(ref_vector_z = section reference vector); hinges release the rotation about their axis",
        },
        **fem.frame_to_dict(beam.frame),
    }


def configuration_document(robot) -> dict:
    """A configuration: actuated joints, named points and its workspace (host box, host map)."""
    workspace = robot.workspace
    lower, upper = workspace.motor_box_rad()
    return {
        "name": robot.config,
        "actuated_joints": list(workspace.joint_names),
        "host_lower_rad": workspace.host_lower_rad.tolist(),
        "host_upper_rad": workspace.host_upper_rad.tolist(),
        "host_map": workspace.host_map.tolist(),
        "motor_box_lower_rad": lower.tolist(),
        "motor_box_upper_rad": upper.tolist(),
        "points": robot.point_names(),
        "note": "motor angles = host_map @ host angles; the workspace is the host box "
                "(B-D: the sheared set theta3 - theta2 in the host thetaA3 range, inside the motor box)",
    }


def limits_document(workspace, theta_rad, *, host: bool) -> dict:
    """Interval of each motor angle [rad] with the other motor angles held (the workspace's
    slice through ``theta_rad``): what a slider may span without leaving the workspace.

    With motor angles ``theta = H h`` (``H`` = host map) and the host box
    ``lower <= h <= upper``, angle ``i`` may move where every row ``k`` of ``h = H^-1 theta``
    stays in its bounds; ``theta_rad`` itself must be inside (checked by the caller).
    """
    theta = workspace.from_host(theta_rad) if host else np.asarray(theta_rad, float)
    inverse = np.linalg.inv(workspace.host_map)
    host_now = inverse @ theta
    lower_out, upper_out = [], []
    for i in range(workspace.size):
        lo, hi = -math.inf, math.inf
        for k in range(workspace.size):
            c = inverse[k, i]
            if abs(c) < 1e-15:
                continue
            rest = host_now[k] - c * theta[i]
            a, b = (workspace.host_lower_rad[k] - rest) / c, (workspace.host_upper_rad[k] - rest) / c
            lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
        lower_out.append(lo)
        upper_out.append(hi)
    return {"theta_rad": theta.tolist(), "host_theta_rad": host_now.tolist(), "lower_rad": lower_out, "upper_rad": upper_out}


def parameters_document() -> list[dict]:
    """Every model parameter: name, default value, unit, bounds, kind, description."""
    defaults = default_params()
    resolved = resolve_params()
    out = []
    for name, spec in PARAMETERS.items():
        lower, upper, inclusive = parameter_bounds(name)
        out.append({
            "name": name, "value": resolved[name], "derived": defaults.get(name) is None, "unit": spec.unit,
            "lower": lower, "upper": upper, "lower_inclusive": inclusive, "kind": spec.kind, "description": spec.doc,
        })
    return out


def payload_document(robot) -> dict | None:
    """The robot's payload (:meth:`cmrobot.rigid.payload.Payload.to_dict`, SI units), or None."""
    return None if robot.payload is None else robot.payload.to_dict(robot.params)


def move_document(robot, trajectory, torques, limits, flexible=None, *, angles: AngleUnit = "deg") -> dict:
    """``cmrobot move --json`` (``angles="deg"``: the end poses as ``from_theta_deg`` ...)
    and ``/v1/move`` (``angles="rad"``: ``from_theta_rad`` ...): the sampled move, its
    closed-loop motor torques against the ratings and A13's flexible response (SI units;
    the samples' angles always in rad)."""
    from cmrobot.motion import rating_summary

    if angles not in ANGLE_UNITS:
        raise InputError(f"angles = {angles!r} must be one of {', '.join(ANGLE_UNITS)}")
    settings = trajectory.settings
    start, end = np.array(settings["start_rad"]), np.array(settings["end_rad"])
    poses = {"from_theta": start, "to_theta": end, "from_host_theta": robot.workspace.to_host(start),
             "to_host_theta": robot.workspace.to_host(end)}
    return {
        "config": robot.config,
        **{f"{name}_{angles}": (np.degrees(value) if angles == "deg" else value).tolist() for name, value in poses.items()},
        "duration_s": trajectory.duration_s,
        "rate_hz": settings["rate_hz"],
        "planner": {k: settings[k] for k in ("planner", "synchronization", "max_velocity_rad_s", "max_accel_rad_s2", "max_jerk_rad_s3")},
        "payload_kg": 0.0 if robot.payload is None else robot.payload.mass_kg,
        "payload": payload_document(robot),
        "t_s": trajectory.t_s.tolist(),
        "theta_rad": trajectory.theta_rad.tolist(),
        "theta_dot_rad_s": trajectory.theta_dot_rad_s.tolist(),
        "theta_ddot_rad_s2": trajectory.theta_ddot_rad_s2.tolist(),
        "torque_nm": torques.torque_nm.tolist(),
        "torque_is": "at the driving joints theta1..theta4, link side of the reducers (rigid closed-loop inverse dynamics "
                     "with gravity and payload)",
        "motors": rating_summary(torques, limits),
        "drives": limits.to_dict(),
        **({} if flexible is None else {
            "residual": flexible.residual_dict(),
            "deflection_t_s": flexible.t_s.tolist(),
            "a13_deflection_m": flexible.deflection_m.tolist(),
            "flexible_model": (f"beam model with the payload on the modes along the path ({flexible.residual_dict()['mode_sets']} "
                               "sets of modes; the free decay after the move on the end pose's), loaded by gravity and the "
                               "rigid motion's d'Alembert forces; A13's deflection from its quasi-static gravity sag, world "
                               "axes turned with A13's body (after the move: the end pose's)"),
        }),
    }


def _finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


def cycle_document(cycles: dict) -> dict:
    """The cycle report's JSON document (``report.json``, and the result of the service's
    ``/v1/cycle`` job) of ``cycles`` = ``{config: CycleResult}``
    (:func:`cmrobot.motion.cycle.pallet_cycles`): ``kind`` ``"cycle"``, the pattern, each
    configuration's summary, waits and every leg (NaN as None); SI units."""
    first = next(iter(cycles.values()))
    return {"kind": "cycle", "pattern": first.pattern.to_dict(), "payload_kg": first.payload_kg, "tolerance_m": first.tolerance_m,
            "configs": {c: {**r.summary(), "wait_s": r.wait_s.tolist(), "box_time_s": r.box_time_s.tolist(),
                            "moves": [{"box": list(m.box), "leg": m.leg, "planner": m.planner, "loaded": m.loaded,
                                       "start_s": m.start_s, "duration_s": m.duration_s,
                                       "peak_residual_m": _finite_or_none(m.peak_residual_m), "settle_s": _finite_or_none(m.settle_s)}
                                      for m in r.moves]}
                        for c, r in cycles.items()}}
