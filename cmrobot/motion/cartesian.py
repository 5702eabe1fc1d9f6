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
from cmrobot.motion.inverse_dynamics import _engine
from cmrobot.motion.limits import DriveLimits, drive_limits
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.kinematics import inverse_kinematics
from cmrobot.rigid.robot import Robot

__all__ = ["cartesian_segment", "follow", "line_waypoints"]


class _ClosedLoopInverseDynamics:
    """``inv_dyn(theta, theta_dot, theta_ddot)`` for toppra: joint torques with the rotors, one
    pose at a time with Pinocchio (the reference the batched constraint of
    :func:`_batched_torque_constraint`, which the segments use, is tested against)."""

    def __init__(self, robot: Robot, limits: DriveLimits, theta_start_rad: np.ndarray) -> None:
        self.robot = robot.copy()
        self.loops = LoopKinematics(self.robot)
        self.data = self.robot.model.createData()
        self.rotor = limits.rotor_inertia_kgm2 * limits.reducer_ratio**2
        # every pose continues from the segment's first one: a torque depends on theta only,
        # not on the order in which toppra asks
        self.start = self.robot.solver.solve(np.asarray(theta_start_rad, float))
        self._pose: tuple[bytes, np.ndarray, np.ndarray, np.ndarray] | None = None

    def _closure(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, G, P at ``theta``; toppra asks three times per gridpoint at the same angles
        (the torque's constant, linear and quadratic parts), so the last pose is kept."""
        key = theta.tobytes()
        if self._pose is None or self._pose[0] != key:
            q = self.robot.solver.solve(theta, self.start).q
            self._pose = (key, q, *self.loops.tangent(q))
        return self._pose[1], self._pose[2], self._pose[3]

    def __call__(self, theta, theta_dot, theta_ddot) -> np.ndarray:
        q, G, P = self._closure(np.array(theta, float))
        v = G @ theta_dot
        a = G @ theta_ddot + self.loops.drift(q, v, P)
        return G.T @ pin.rnea(self.robot.model, self.data, q, v, a) + self.rotor * np.asarray(theta_ddot)


def _batched_torque_constraint(robot: Robot, limits: DriveLimits, theta_start_rad: np.ndarray):
    """toppra's joint-torque constraint with its coefficients of all gridpoints in one batch.

    toppra's ``JointTorqueConstraint`` asks ``inv_dyn`` three times per gridpoint (``c``
    at rest, ``a + c`` with the path tangent as acceleration, ``b + c`` with the tangent as
    velocity and the curvature as acceleration); this subclass computes the same three
    arrays for every gridpoint at once: the loops closed along the grid by one continuation
    sweep from the segment's first pose (:func:`~cmrobot.rigid.closure.close_sequence`) and
    the closed-loop torques by :class:`~cmrobot.motion.batch_dynamics.BatchLoopDynamics`,
    plus the rotors' reflected inertia on the acceleration. The per-gridpoint evaluator
    :class:`_ClosedLoopInverseDynamics` is the reference it is tested against.
    """
    from toppra.constraint import DiscretizationType, JointTorqueConstraint

    twin, batch, start = _engine(robot, np.asarray(theta_start_rad, float))
    rotor = limits.rotor_inertia_kgm2 * limits.reducer_ratio**2
    tau = limits.joint_peak_torque_nm

    class BatchedTorqueConstraint(JointTorqueConstraint):
        def compute_constraint_params(self, path, gridpoints):
            p, ps, pss = path.eval(gridpoints), path.evald(gridpoints), path.evaldd(gridpoints)
            qs, _ = close_sequence(twin.solver, p, start=start)
            zero = np.zeros_like(p)
            torque, _ = batch.torques(np.concatenate([qs, qs, qs]), np.concatenate([zero, zero, ps]),
                                      np.concatenate([zero, ps, pss]))
            n = len(p)
            c = torque[:n]
            a = torque[n : 2 * n] + rotor * ps - c
            b = torque[2 * n :] + rotor * pss - c
            dof = p.shape[1]
            F = np.vstack([np.eye(dof), -np.eye(dof)])
            g = np.concatenate([self.tau_lim[:, 1], -self.tau_lim[:, 0]])
            return a, b, c, F, g, None, None

    return BatchedTorqueConstraint(None, np.column_stack([-tau, tau]), np.zeros(4),
                                   discretization_scheme=DiscretizationType.Collocation)


def _end_point(robot: Robot, host: np.ndarray, guess) -> tuple[np.ndarray, float, object]:
    """A13's position [m], the gripper yaw [rad] and the closed pose at host angles ``host``,
    the loops closed by continuation from the neighbouring pose ``guess`` (None: a cold start;
    either way the same pose to the closure's Newton tolerance, 1e-12 m)."""
    pose = robot.solve(host, host=True, guess=guess)
    position, yaw = robot.end_effector(pose)
    return position, yaw, pose


def _residual(robot: Robot, host: np.ndarray, target: np.ndarray, yaw: float, guess=None) -> tuple[np.ndarray, object]:
    """A13's position error [m] (3) and yaw error [rad] at host angles ``host``, and the pose."""
    position, end_yaw, pose = _end_point(robot, host, guess)
    return np.append(position - target, np.angle(np.exp(1j * (end_yaw - yaw)))), pose


def _jacobian(robot: Robot, host: np.ndarray, target: np.ndarray, yaw: float, guess=None) -> np.ndarray:
    """Central-difference Jacobian of :func:`_residual` (step 1e-6 rad), (4, 4), the
    perturbed poses closed from ``guess`` (the pose at ``host``)."""
    jac = np.empty((4, 4))
    for i in range(4):
        step = np.zeros(4)
        step[i] = 1e-6
        jac[:, i] = (_residual(robot, host + step, target, yaw, guess)[0] - _residual(robot, host - step, target, yaw, guess)[0]) / 2e-6
    return jac


def _converged(r: np.ndarray, tol_m: float) -> bool:
    return bool(np.abs(r[:3]).max() <= tol_m and abs(r[3]) <= 1e-9)


def follow(robot: Robot, host, target, yaw: float, *, tol_m: float = 1e-9, jacobian: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Host angles [rad] putting A13 at ``target`` [m] with gripper yaw ``yaw`` [rad], by a
    quasi-Newton iteration from the neighbouring pose ``host`` (continuation keeps the branch
    where the position Jacobian is poorly conditioned, which a global least-squares search
    does not), and the Jacobian estimate at the answer (pass it to the next neighbour).

    The iteration is Broyden's: it starts from ``jacobian`` (the neighbour's) or a
    central-difference one, updates it by rank one each step, and takes a fresh
    central-difference Jacobian whenever a step fails to halve the error. It stops only when
    A13 is within ``tol_m`` of the target and the yaw within 1e-9 rad: the answer meets the
    same tolerance as with a fresh Jacobian at every step (what changes is the work). Each
    forward kinematics closes the loops by continuation from the iterate's pose (a cold
    start only for ``host`` itself): the same poses to the closure tolerance, a few times
    less work.

    Raises:
        KinematicsError: no convergence within 40 steps (the target out of reach from ``host``).
    """
    h = np.array(host, float)
    target = np.asarray(target, float)
    r, pose = _residual(robot, h, target, yaw)
    jac = _jacobian(robot, h, target, yaw, pose) if jacobian is None else np.array(jacobian, float)
    for _ in range(40):
        if _converged(r, tol_m):
            return h, jac
        step = -np.linalg.solve(jac, r)
        step *= min(1.0, 0.05 / max(float(np.abs(step).max()), 1e-300))  # at most 0.05 rad a step
        h_new = h + step
        r_new, pose_new = _residual(robot, h_new, target, yaw, pose)
        if np.abs(r_new).max() > 0.5 * np.abs(r).max():  # a poor step: a fresh Jacobian
            jac = _jacobian(robot, h, target, yaw, pose)
            step = -np.linalg.solve(jac, r)
            step *= min(1.0, 0.05 / max(float(np.abs(step).max()), 1e-300))
            h_new = h + step
            r_new, pose_new = _residual(robot, h_new, target, yaw, pose)
        else:
            jac = jac + np.outer(r_new - r - jac @ step, step) / float(step @ step)  # Broyden's rank-one update
        h, r, pose = h_new, r_new, pose_new
    raise KinematicsError(f"A13 cannot follow the segment to {np.round(target, 6).tolist()} m (yaw {yaw:.6f} rad) from the "
                          f"neighbouring pose: gap {np.abs(r[:3]).max():.3e} m; shorten the segment or keep it "
                          "inside the workspace")


def line_waypoints(robot: Robot, start_m, end_m, *, yaw_rad: float, host_guess_rad, waypoints: int) -> np.ndarray:
    """Motor angles [rad] (waypoints, 4) of A13 at ``waypoints`` evenly spaced points of the
    line ``start_m`` -> ``end_m`` [m] at yaw ``yaw_rad`` [rad], each from the previous one.

    The start is solved from ``host_guess_rad`` by :func:`follow` when the guess is already
    within 1 mm of it (the poses a pallet cycle hands over are exact), otherwise by the global
    least-squares inverse kinematics from the guess.
    """
    start, end = np.asarray(start_m, float), np.asarray(end_m, float)
    host, jac = None, None
    if host_guess_rad is not None:
        guess = np.asarray(host_guess_rad, float)
        if np.abs(_residual(robot, guess, start, float(yaw_rad))[0][:3]).max() <= 1e-3:
            host = guess
    if host is None:
        host = inverse_kinematics(robot, start, yaw_rad, host_guess_rad=host_guess_rad).host_theta_rad
    thetas = []
    for s in np.linspace(0.0, 1.0, waypoints):
        host, jac = follow(robot, host, start + s * (end - start), float(yaw_rad), jacobian=jac)
        thetas.append(robot.workspace.check(host, host=True))
    return np.array(thetas)


def cartesian_segment(robot: Robot, start_m, end_m, *, yaw_rad: float = 0.0, host_guess_rad=None, waypoints: int = 21,
                      gridpoints: int = 100, rate_hz: float = 1000.0, limits: DriveLimits | None = None,
                      waypoints_rad=None) -> Trajectory:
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
        waypoints_rad: The motor angles at the waypoints [rad], (waypoints, 4), already solved
            by :func:`line_waypoints` for this line (the kinematics do not depend on the
            payload: a pallet cycle's retreat reuses its lower leg's, reversed); default:
            solved here.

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
    if waypoints_rad is None:
        thetas = line_waypoints(robot, start, end, yaw_rad=yaw_rad, host_guess_rad=host_guess_rad, waypoints=waypoints)
    else:
        thetas = np.asarray(waypoints_rad, float)
        if thetas.shape != (waypoints, 4) or not np.isfinite(thetas).all():
            raise InputError(f"waypoints_rad must be ({waypoints}, 4) finite motor angles [rad], got shape {thetas.shape}")
    s_way = np.linspace(0.0, 1.0, waypoints)
    path = ta.SplineInterpolator(s_way, thetas, bc_type="not-a-knot")
    v = limits.joint_max_speed_rad_s
    a = limits.max_accel_rad_s2
    tau = limits.joint_peak_torque_nm
    constraints = [
        constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
        _batched_torque_constraint(robot, limits, thetas[0]),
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
