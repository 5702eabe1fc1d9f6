"""Time-optimal, jerk-limited point-to-point moves of the motor angles (Ruckig).

A move starts and ends at rest, between two poses given in the configuration's motor
angles or in host angles; every motor keeps its joint speed (shaft speed / reducer ratio),
acceleration and jerk limits (:mod:`cmrobot.motion.limits`). Ruckig (pip ``ruckig``, MIT)
computes the time-optimal profile; by default the motors are phase-synchronised, so the
move is a straight line in motor (and host) angles and stays in the convex workspace.
The profile is sampled at ``rate_hz`` (plus its exact end).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cmrobot.errors import InputError, WorkspaceError
from cmrobot.motion.limits import N_MOTORS, DriveLimits, drive_limits
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.robot import Robot

__all__ = ["SYNCHRONIZATIONS", "point_to_point"]

#: Ruckig's synchronisation modes offered: "phase" (straight line in motor angles) or "time"
#: (all motors finish together, each on its own profile).
SYNCHRONIZATIONS = ("phase", "time")
#: Sampling rates accepted [Hz].
RATE_RANGE_HZ = (1.0, 1.0e5)


def _limit(value, default: np.ndarray, name: str, unit: str) -> np.ndarray:
    if value is None:
        return default
    try:
        out = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} = {value!r} must be {N_MOTORS} numbers > 0 in {unit}") from exc
    if out.shape != (N_MOTORS,) or not np.isfinite(out).all() or np.any(out <= 0):
        raise InputError(f"{name} = {np.asarray(value).tolist()!r} must be {N_MOTORS} finite numbers > 0 in {unit} (one per motor)")
    return out


def point_to_point(
    robot: Robot,
    start_rad: Sequence[float],
    end_rad: Sequence[float],
    *,
    host: bool = False,
    rate_hz: float = 1000.0,
    limits: DriveLimits | None = None,
    max_velocity_rad_s: Sequence[float] | None = None,
    max_accel_rad_s2: Sequence[float] | None = None,
    max_jerk_rad_s3: Sequence[float] | None = None,
    synchronization: str = "phase",
) -> Trajectory:
    """The time-optimal jerk-limited rest-to-rest move from ``start_rad`` to ``end_rad``.

    Args:
        robot: The robot (its workspace and, by default, its drive limits).
        start_rad, end_rad: Motor angles theta1..theta4 [rad], or host angles with ``host``.
        rate_hz: Sampling rate [Hz] (default 1 kHz).
        limits: Drive limits (default: ``drive_limits(robot.params)``).
        max_velocity_rad_s, max_accel_rad_s2, max_jerk_rad_s3: Per-joint limits (link side)
            overriding the drive limits' (4 numbers > 0 each).
        synchronization: ``"phase"`` (default) or ``"time"``.

    Returns:
        The sampled :class:`~cmrobot.motion.trajectory.Trajectory` (motor angles).

    Raises:
        WorkspaceError: an end pose, or a sample of the move, outside the workspace.
        InputError: a limit that is not finite and > 0, a bad rate or synchronisation.
    """
    from ruckig import InputParameter, Result, Ruckig, Synchronization
    from ruckig import Trajectory as RuckigTrajectory

    if synchronization not in SYNCHRONIZATIONS:
        raise InputError(f"synchronization {synchronization!r} must be one of {', '.join(SYNCHRONIZATIONS)}")
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError) as exc:
        raise InputError(f"rate_hz = {rate_hz!r} must be a number in [{RATE_RANGE_HZ[0]:g}, {RATE_RANGE_HZ[1]:g}] Hz") from exc
    if not (math.isfinite(rate) and RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]):
        raise InputError(f"rate_hz = {rate_hz!r} must be in [{RATE_RANGE_HZ[0]:g}, {RATE_RANGE_HZ[1]:g}] Hz")
    limits = drive_limits(robot.params) if limits is None else limits
    v_max = _limit(max_velocity_rad_s, limits.joint_max_speed_rad_s, "max_velocity_rad_s", "rad/s")
    a_max = _limit(max_accel_rad_s2, limits.max_accel_rad_s2, "max_accel_rad_s2", "rad/s^2")
    j_max = _limit(max_jerk_rad_s3, limits.max_jerk_rad_s3, "max_jerk_rad_s3", "rad/s^3")
    a = robot.workspace.check(np.asarray(start_rad, dtype=float), host=host)
    b = robot.workspace.check(np.asarray(end_rad, dtype=float), host=host)
    otg = Ruckig(N_MOTORS)
    inp = InputParameter(N_MOTORS)
    inp.current_position, inp.target_position = a.tolist(), b.tolist()
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0] * N_MOTORS
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v_max.tolist(), a_max.tolist(), j_max.tolist()
    inp.synchronization = Synchronization.Phase if synchronization == "phase" else Synchronization.Time
    profile = RuckigTrajectory(N_MOTORS)
    what = (f"Ruckig could not plan the move from {np.degrees(a).round(6).tolist()} to {np.degrees(b).round(6).tolist()} deg "
            f"under the joint limits speed {v_max.tolist()} rad/s, acceleration {a_max.tolist()} rad/s^2, jerk "
            f"{j_max.tolist()} rad/s^3")
    try:
        result = otg.calculate(inp, profile)
    except ValueError as exc:  # a result code the binding's enum lacks, e.g. -101: the duration exceeds Ruckig's range
        raise InputError(f"{what}: {exc} (probably a move longer than Ruckig can plan, about 7600 s: -101); raise the "
                         "limits") from exc
    if result not in (Result.Working, Result.Finished):
        raise InputError(f"{what}: {result}")
    duration = float(profile.duration)
    n = max(1, math.ceil(duration * rate - 1e-9))
    t = np.append(np.arange(n) / rate, duration) if duration > 0 else np.zeros(1)
    samples = [profile.at_time(float(x)) for x in t]
    theta = np.array([s[0] for s in samples])
    theta_dot = np.array([s[1] for s in samples])
    theta_ddot = np.array([s[2] for s in samples])
    theta[-1], theta_dot[-1], theta_ddot[-1] = b, 0.0, 0.0  # exactly at rest on the target
    outside = ~np.asarray(robot.workspace.contains(theta, tol_rad=1e-9))
    if np.any(outside):
        k = int(np.argmax(outside))
        raise WorkspaceError(f"the move leaves the workspace at t = {t[k]:.4f} s (motor angles "
                             f"{np.degrees(theta[k]).round(6).tolist()} deg); use synchronization='phase' (a straight line)")
    settings = {"planner": "ruckig", "synchronization": synchronization, "rate_hz": rate, "duration_s": duration,
                "max_velocity_rad_s": v_max.tolist(), "max_accel_rad_s2": a_max.tolist(), "max_jerk_rad_s3": j_max.tolist(),
                "start_rad": a.tolist(), "end_rad": b.tolist()}
    return Trajectory(robot.config, t, theta, theta_dot, theta_ddot, settings)
