"""Straight-line segments of A13 (lift, traverse, lower), time-optimal under the motors'
speed, acceleration and torque limits (TOPP-RA).

The segment from ``start_m`` to ``end_m`` (world, m) at a fixed gripper yaw is solved by
inverse kinematics at evenly spaced waypoints (each from the previous one: one branch),
splined in motor angles over the path coordinate ``s`` in [0, 1], and time-parameterised
by toppra (pip ``toppra``, MIT) under: joint speed (motor speed / reducer ratio) and
acceleration limits, and the peak torque of every motor, through the closed-loop inverse
dynamics with the payload and the rotors' reflected inertia (``tau + J_rotor N^2
theta_ddot`` against ``N x`` the peak shaft torque). toppra's parameterisation has
piecewise-constant path acceleration: the jerk is not limited (Ruckig's point-to-point
moves are jerk-limited).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError, KinematicsError
from cmrobot.motion.closed_loop import LoopKinematics
from cmrobot.motion.limits import DriveLimits, drive_limits
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.kinematics import forward_kinematics, inverse_kinematics
from cmrobot.rigid.robot import Robot

__all__ = ["cartesian_segment"]


class _ClosedLoopInverseDynamics:
    """``inv_dyn(theta, theta_dot, theta_ddot)`` for toppra: joint torques with the rotors."""

    def __init__(self, robot: Robot, limits: DriveLimits, theta_start_rad: np.ndarray) -> None:
        self.robot = robot.copy()
        self.loops = LoopKinematics(self.robot)
        self.data = self.robot.model.createData()
        self.rotor = limits.rotor_inertia_kgm2 * limits.reducer_ratio**2
        # every pose continues from the segment's first one: a torque depends on theta only,
        # not on the order in which toppra asks
        self.start = self.robot.solver.solve(np.asarray(theta_start_rad, float))

    def __call__(self, theta, theta_dot, theta_ddot) -> np.ndarray:
        q = self.robot.solver.solve(np.asarray(theta, float), self.start).q
        G, P = self.loops.tangent(q)
        v = G @ theta_dot
        a = G @ theta_ddot + self.loops.drift(q, v, P)
        return G.T @ pin.rnea(self.robot.model, self.data, q, v, a) + self.rotor * np.asarray(theta_ddot)


def _follow(robot: Robot, host: np.ndarray, target: np.ndarray, yaw: float, tol_m: float = 1e-9) -> np.ndarray:
    """Host angles [rad] putting A13 at ``target`` with gripper yaw ``yaw``, by Newton from the
    neighbouring waypoint's ``host`` (central-difference Jacobian of the closed-loop forward
    kinematics; continuation keeps the branch where the position Jacobian is poorly
    conditioned, which a global least-squares search does not)."""
    def residual(h):
        end = forward_kinematics(robot, h, host=True)
        return np.append(end.position_m - target, np.angle(np.exp(1j * (end.yaw_rad - yaw))))

    h = np.array(host, float)
    for _ in range(40):
        r = residual(h)
        if np.abs(r[:3]).max() <= tol_m and abs(r[3]) <= 1e-9:
            return h
        jac = np.empty((4, 4))
        for i in range(4):
            step = np.zeros(4)
            step[i] = 1e-6
            jac[:, i] = (residual(h + step) - residual(h - step)) / 2e-6
        step = np.linalg.solve(jac, r)
        h = h - step * min(1.0, 0.05 / max(float(np.abs(step).max()), 1e-300))  # at most 0.05 rad a step
    raise KinematicsError(f"A13 cannot follow the segment to {np.round(target, 6).tolist()} m (yaw {yaw:.6f} rad) from the "
                          f"neighbouring pose: gap {np.abs(residual(h)[:3]).max():.3e} m; shorten the segment or keep it "
                          "inside the workspace")


def cartesian_segment(robot: Robot, start_m, end_m, *, yaw_rad: float = 0.0, host_guess_rad=None, waypoints: int = 21,
                      gridpoints: int = 100, rate_hz: float = 1000.0, limits: DriveLimits | None = None) -> Trajectory:
    """A13 on the straight line from ``start_m`` to ``end_m`` [m], rest to rest, time-optimal.

    Args:
        robot: The robot (with its payload).
        start_m, end_m: End points of A13 [m] (world).
        yaw_rad: Gripper yaw about world z [rad], kept along the segment.
        host_guess_rad: Host angles near the start pose [rad] (picks the IK branch).
        waypoints: IK points along the line (>= 3).
        gridpoints: toppra's grid on the path (>= 10).
        rate_hz: Sampling rate of the result [Hz].
        limits: Drives (default: ``drive_limits(robot.params)``).

    Raises:
        KinematicsError: a point of the line is out of reach; InputError: bad settings, or
        no parameterisation within the limits.
    """
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    start, end = np.asarray(start_m, float).reshape(3), np.asarray(end_m, float).reshape(3)
    if not (np.isfinite(start).all() and np.isfinite(end).all()) or np.linalg.norm(end - start) <= 1e-9:
        raise InputError(f"segment ends {start.tolist()} -> {end.tolist()} m must be finite and distinct")
    if not (isinstance(waypoints, int) and 3 <= waypoints <= 1000 and isinstance(gridpoints, int) and 10 <= gridpoints <= 10000):
        raise InputError(f"waypoints = {waypoints!r} must be an integer in [3, 1000] and gridpoints = {gridpoints!r} in [10, 10000]")
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 1e5):
        raise InputError(f"rate_hz = {rate_hz!r} must be in [1, 100000] Hz")
    limits = drive_limits(robot.params) if limits is None else limits
    s_way = np.linspace(0.0, 1.0, waypoints)
    host = inverse_kinematics(robot, start, yaw_rad, host_guess_rad=host_guess_rad).host_theta_rad
    thetas = []
    for s in s_way:
        host = _follow(robot, host, start + s * (end - start), float(yaw_rad))
        thetas.append(robot.workspace.check(host, host=True))
    thetas = np.array(thetas)
    path = ta.SplineInterpolator(s_way, thetas, bc_type="not-a-knot")
    v = limits.joint_max_speed_rad_s
    a = limits.max_accel_rad_s2
    tau = limits.joint_peak_torque_nm
    constraints = [
        constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
        constraint.JointTorqueConstraint(_ClosedLoopInverseDynamics(robot, limits, thetas[0]), np.column_stack([-tau, tau]), np.zeros(4)),
    ]
    planner = algo.TOPPRA(constraints, path, gridpoints=np.linspace(0.0, 1.0, gridpoints + 1), parametrizer="ParametrizeConstAccel")
    timed = planner.compute_trajectory(0.0, 0.0)
    if timed is None:
        raise InputError(f"toppra found no time parameterisation of the segment {start.tolist()} -> {end.tolist()} m within "
                         "the speed, acceleration and torque limits (a payload too heavy for the motors?)")
    duration = float(timed.duration)
    n = max(1, math.ceil(duration * rate_hz - 1e-9))
    t = np.append(np.arange(n) / rate_hz, duration)
    theta, theta_dot, theta_ddot = timed(t), timed(t, 1), timed(t, 2)
    theta[-1], theta_dot[[0, -1]], theta_ddot[-1] = thetas[-1], 0.0, 0.0
    settings = {"planner": "toppra", "path": "straight line of A13", "start_m": start.tolist(), "end_m": end.tolist(),
                "yaw_rad": float(yaw_rad), "waypoints": waypoints, "gridpoints": gridpoints, "rate_hz": float(rate_hz),
                "duration_s": duration, "start_rad": thetas[0].tolist(), "end_rad": thetas[-1].tolist(),
                "max_velocity_rad_s": v.tolist(), "max_accel_rad_s2": a.tolist(), "joint_peak_torque_nm": tau.tolist()}
    return Trajectory(robot.config, t, theta, theta_dot, theta_ddot, settings)
