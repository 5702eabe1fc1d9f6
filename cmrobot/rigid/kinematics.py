"""Forward kinematics of the end point, numerical inverse kinematics, and the digest of what
the inverse kinematics depend on (the key of per-linkage caches)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from cmrobot.errors import CMRobotError, KinematicsError
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["EndPoint", "forward_kinematics", "inverse_kinematics", "kinematic_digest"]


@dataclass(frozen=True)
class EndPoint:
    """Where the end point is.

    Attributes:
        position_m: World position of the end point frame [m].
        yaw_rad: Gripper rotation about world z [rad].
        pose: The closed pose it was computed at.
    """

    position_m: np.ndarray
    yaw_rad: float
    pose: Pose


def forward_kinematics(robot: Robot, theta_rad, *, host: bool = False, frame: str = "A13") -> EndPoint:
    """End point (default A13) of ``robot`` at motor (or host) angles [rad]."""
    pose = robot.solve(theta_rad, host=host)
    position, yaw = robot.end_effector(pose, frame)
    return EndPoint(position, yaw, pose)


def inverse_kinematics(
    robot: Robot, target_m, yaw_rad: float = 0.0, *, frame: str = "A13", tol_m: float = 1e-8, host_guess_rad=None
) -> Pose:
    """Motor angles that put ``frame`` at ``target_m`` [m] with gripper yaw ``yaw_rad`` [rad].

    The end member of the CM robot is kept horizontal, so the end orientation is its
    yaw only. Solved by bounded least squares over the host-angle box, from
    ``host_guess_rad`` [rad] first when given (a planar arm has an elbow-up and an
    elbow-down solution: the guess picks the branch), then from several starts; the
    pose returned satisfies the closure tolerance.

    Raises:
        KinematicsError: the target is not finite or not reachable within ``tol_m``
            (the message gives the nearest reachable point and its distance).
    """
    target = np.asarray(target_m, dtype=float).reshape(-1)
    if target.shape != (3,) or not np.all(np.isfinite(target)) or not np.isfinite(yaw_rad):
        raise KinematicsError(f"IK target must be 3 finite coordinates [m] and a finite yaw [rad], got {target_m!r}, {yaw_rad!r}")
    ws = robot.workspace
    lower, upper = ws.host_lower_rad, ws.host_upper_rad

    def residual(host):
        try:
            end = forward_kinematics(robot, host, host=True, frame=frame)
        except CMRobotError:
            return np.full(4, 1e3)
        dyaw = np.arctan2(np.sin(end.yaw_rad - yaw_rad), np.cos(end.yaw_rad - yaw_rad))
        return np.concatenate([end.position_m - target, [0.1 * dyaw]])

    from scipy.optimize import least_squares  # here, not at import: scipy.optimize costs ~0.5 s to import

    best = None
    starts = [] if host_guess_rad is None else [np.clip(np.asarray(host_guess_rad, float), lower, upper)]
    for fraction in (0.5, 0.25, 0.75):
        start = lower + fraction * (upper - lower)
        start[0] = np.clip(np.arctan2(-target[0], target[1]), lower[0], upper[0])
        starts.append(start)
    for start in starts:
        fit = least_squares(residual, start, bounds=(lower, upper), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if best is None or fit.cost < best.cost:
            best = fit
        if np.linalg.norm(fit.fun[:3]) <= tol_m and abs(fit.fun[3]) <= 0.1 * tol_m:
            break
    distance = float(np.linalg.norm(best.fun[:3]))
    if distance > tol_m or abs(best.fun[3]) > 0.1 * tol_m:
        nearest = best.fun[:3] + target
        raise KinematicsError(
            f"target {target.tolist()} m with yaw {yaw_rad:.6f} rad is not reachable by configuration "
            f"{robot.config}: the nearest reachable point is {np.round(nearest, 6).tolist()} m "
            f"({distance:.4g} m away, yaw error {abs(best.fun[3]) * 10:.3g} rad) within the workspace limits"
        )
    return robot.solve(best.x, host=True)


def kinematic_digest(robot) -> str:
    """SHA-256 of everything the inverse kinematics of ``robot`` depends on: the
    configuration, every joint's type, parent and placement, every frame's parent and
    placement, the loop closures and their solver's tolerance, and the host-angle box of the
    workspace (exact bytes). Masses, inertias, sections and stiffnesses are not in it: two
    designs that differ only in those reach the same targets with the same angles."""
    model = robot.model
    digest = hashlib.sha256()

    def add(*items):
        for item in items:
            digest.update(np.ascontiguousarray(item, dtype=float).tobytes() if isinstance(item, np.ndarray) else repr(item).encode())

    add(robot.config, model.nq, robot.solver.tol_m, robot.solver.max_iter, repr(robot.closures))
    for j in range(model.njoints):
        placement = model.jointPlacements[j]
        add(model.names[j], model.joints[j].shortname(), int(model.parents[j]), placement.translation, placement.rotation)
    for frame in model.frames:
        add(frame.name, int(frame.parentJoint), frame.placement.translation, frame.placement.rotation)
    add(model.lowerPositionLimit, model.upperPositionLimit, robot.workspace.host_lower_rad, robot.workspace.host_upper_rad,
        robot.workspace.host_map)
    return digest.hexdigest()
