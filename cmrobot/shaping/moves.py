"""Shaping the moves of :mod:`cmrobot.motion`: a planned move convolved with a shaper, and
the motor limits re-checked on the result.

A Ruckig point-to-point move or a toppra straight segment is sampled uniformly except for
its last step (the exact end). It is put on the uniform grid of its own rate first (the
move is at rest from its end on, so the end state held at the next grid time is exact),
then its angles, velocities and accelerations are convolved with the shaper
(:func:`~cmrobot.shaping.apply.shape_reference`; convolution commutes with
differentiation, so the three stay consistent). The shaped move lasts the shaper's
duration longer (the delay) and ends at the same pose.

Limits: a shaper with non-negative amplitudes summing to 1 makes every shaped sample a
convex combination of unshaped ones, so it cannot raise the peak speed, acceleration or
jerk; the motor torque (gravity and inertia at a blended pose) can still change, and a
shaper with a negative impulse can exceed everything. So after shaping every motor's
shaft speed, joint acceleration, joint jerk (for a jerk-limited plan) and, given the
robot, peak shaft torque (closed-loop inverse dynamics with the rotors) are checked
against :class:`~cmrobot.motion.limits.DriveLimits`. A violation is a
:class:`~cmrobot.errors.ShapingError` naming the motor, the value and the limit -- or,
with ``stretch=True``, the unshaped move is slowed down in time (``theta(t / s)``, speeds
/ s, accelerations / s^2, jerks / s^3) by the smallest factor found that brings the shaped
move within the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import ShapingError
from cmrobot.motion.inverse_dynamics import closed_loop_torques
from cmrobot.motion.limits import N_MOTORS, DriveLimits, drive_limits, motor_loads
from cmrobot.motion.trajectory import Trajectory
from cmrobot.shaping.apply import shape_reference
from cmrobot.shaping.shaper import Shaper

__all__ = ["ShapedMove", "limit_violations", "shape_move", "shaper_record", "uniform_move"]

#: Relative slack of the limit checks: a limit met exactly by the planner stays met despite round-off.
LIMIT_RTOL = 1e-6
#: Largest time-stretch factor tried with ``stretch=True``.
MAX_STRETCH = 4.0
#: Stretch iterations (each raises the factor by the worst violated ratio's root).
STRETCH_STEPS = 12


@dataclass(frozen=True)
class ShapedMove:
    """A move convolved with a shaper.

    Attributes:
        trajectory: The shaped move (uniform step; ends at the unshaped move's end pose).
        original: The move as planned.
        shaper: The shaper applied.
        delay_s: Time the shaping adds [s] (the shaper's duration rounded up to the step).
        stretch: Time-scaling factor applied to the planned move before shaping (1: none).
        peaks: Per motor (``M1``..``M4``): peak shaft speed [rad/s], joint acceleration
            [rad/s^2], joint jerk [rad/s^3] (NaN: not checked) and shaft torque [N m]
            (NaN: not checked) of the shaped move, with the limits.
    """

    trajectory: Trajectory
    original: Trajectory
    shaper: Shaper
    delay_s: float
    stretch: float = 1.0
    peaks: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary (SI units)."""
        return {"shaper": shaper_record(self.shaper), "delay_s": self.delay_s, "stretch": self.stretch, "duration_s": self.trajectory.duration_s,
                "unshaped_duration_s": self.original.duration_s, "peaks": self.peaks}


def uniform_move(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(t_s, theta, theta_dot, theta_ddot)`` of ``trajectory`` on the uniform grid of its
    first step: a shorter last step (the planners' exact end) is replaced by the end state
    held at the next grid time (exact: the move is at rest from its end on)."""
    t = trajectory.t_s
    if t.size < 3:
        raise ShapingError(f"shape_move: the move has {t.size} samples; shaping needs at least 3")
    dt = float(t[1] - t[0])
    steps = np.diff(t)
    if not np.allclose(steps[:-1], dt, rtol=1e-9, atol=0.0):
        raise ShapingError("shape_move: the move must be uniformly sampled (its last step may be shorter); "
                           "plan it with cmrobot.motion.point_to_point or cartesian_segment")
    arrays = [trajectory.theta_rad, trajectory.theta_dot_rad_s, trajectory.theta_ddot_rad_s2]
    why = trajectory.not_at_rest()
    if why is not None:
        raise ShapingError(f"shape_move: {why}; only rest-to-rest moves can be shaped")
    if steps[-1] < dt * (1.0 - 1e-9):
        t = t[0] + dt * np.arange(t.size)
    return (t, *arrays)


def _peaks(t_s, theta, theta_dot, theta_ddot, limits: DriveLimits, *, jerk: bool, robot=None, config: str = "") -> dict:
    n = limits.reducer_ratio
    speed = np.abs(theta_dot).max(axis=0) * n
    accel = np.abs(theta_ddot).max(axis=0)
    dt = float(t_s[1] - t_s[0])
    jerks = np.abs(np.diff(theta_ddot, axis=0)).max(axis=0) / dt if jerk else np.full(N_MOTORS, np.nan)
    torque = np.full(N_MOTORS, np.nan)
    if robot is not None:
        traj = Trajectory(config, t_s, theta, theta_dot, theta_ddot)
        shaft, _ = motor_loads(closed_loop_torques(robot, traj).torque_nm, theta_dot, theta_ddot, limits)
        torque = np.abs(shaft).max(axis=0)
    out = {}
    for i in range(N_MOTORS):
        out[f"M{i + 1}"] = {"shaft_speed_rad_s": float(speed[i]), "max_speed_rad_s": float(limits.max_speed_rad_s[i]),
                            "joint_accel_rad_s2": float(accel[i]), "max_accel_rad_s2": float(limits.max_accel_rad_s2[i]),
                            "joint_jerk_rad_s3": float(jerks[i]), "max_jerk_rad_s3": float(limits.max_jerk_rad_s3[i]),
                            "shaft_torque_nm": float(torque[i]), "peak_torque_nm": float(limits.peak_torque_nm[i])}
    return out


#: (peak key, limit key, what, unit, exponent of the time-stretch factor that scales it)
_CHECKS = (("shaft_speed_rad_s", "max_speed_rad_s", "shaft speed", "rad/s", 1),
           ("joint_accel_rad_s2", "max_accel_rad_s2", "joint acceleration", "rad/s^2", 2),
           ("joint_jerk_rad_s3", "max_jerk_rad_s3", "joint jerk", "rad/s^3", 3),
           ("shaft_torque_nm", "peak_torque_nm", "shaft torque", "N m", 2))


def limit_violations(peaks: dict, *, reference: dict | None = None) -> list[tuple[str, str, float, float, str, int]]:
    """``(motor, what, value, limit, unit, exponent)`` of every limit ``peaks`` exceeds
    (by more than :data:`LIMIT_RTOL`). With ``reference`` (the unshaped move's peaks), a
    limit the unshaped move already exceeded counts only where shaping made it worse."""
    out = []
    for motor, row in peaks.items():
        for key, limit_key, what, unit, exponent in _CHECKS:
            value, limit = row[key], row[limit_key]
            if not math.isfinite(value):
                continue
            bound = limit if reference is None else max(limit, reference[motor][key])
            if value > bound * (1.0 + LIMIT_RTOL):
                out.append((motor, what, value, limit, unit, exponent))
    return out


def _stretched(t_s, theta, theta_dot, theta_ddot, factor: float):
    """The move slowed by ``factor`` (theta(t / factor)), on the same step: cubic Hermite
    interpolation of the angles (with the velocities) and of the velocities (with the
    accelerations), linear of the accelerations."""
    from scipy.interpolate import CubicHermiteSpline

    dt = float(t_s[1] - t_s[0])
    duration = float(t_s[-1] - t_s[0])
    n = int(math.ceil(duration * factor / dt - 1e-9)) + 1
    u = np.minimum(np.arange(n) * dt / factor, duration) + t_s[0]
    th = CubicHermiteSpline(t_s, theta, theta_dot, axis=0)(u)
    thd = CubicHermiteSpline(t_s, theta_dot, theta_ddot, axis=0)(u) / factor
    thdd = np.stack([np.interp(u, t_s, theta_ddot[:, i]) for i in range(theta.shape[1])], axis=1) / factor**2
    return t_s[0] + dt * np.arange(n), th, thd, thdd


def _stretch_needed(bad, reference: dict) -> float:
    """The slow-down that brings every violation of ``bad`` (:func:`limit_violations` with
    ``reference``) to the bound it was judged by -- the limit, or the unshaped move's peak
    where that was already over it -- each quantity scaling as ``factor ** -exponent``."""
    keys = {what: key for key, _, what, _, _ in _CHECKS}
    return max((value / max(limit, reference[motor][keys[what]])) ** (1.0 / exponent)
               for motor, what, value, limit, _, exponent in bad)


def shape_move(trajectory: Trajectory, shaper: Shaper, *, robot=None, limits: DriveLimits | None = None,
               stretch: bool = False, max_delay_s: float | None = None) -> ShapedMove:
    """``trajectory`` convolved with ``shaper`` and checked against the drive limits (module docstring).

    Args:
        trajectory: A rest-to-rest move (:func:`cmrobot.motion.point_to_point`,
            :func:`cmrobot.motion.cartesian_segment`), uniformly sampled but for its last step.
        shaper: The :class:`~cmrobot.shaping.shaper.Shaper` (one mode or several, convolved).
        robot: The robot (its drive limits by default; with it the peak shaft torque of the
            shaped move is checked too, by the closed-loop inverse dynamics with the payload).
        limits: Drive limits (default ``drive_limits(robot.params)``; one of robot, limits is needed).
        stretch: On a limit violation, slow the planned move down until the shaped move is
            within the limits (else ShapingError).
        max_delay_s: Longest delay the caller accepts [s] (> 0; None: any).

    Raises:
        ShapingError: not a shaper, a move that is not uniformly sampled or not at rest at its
            end, a shaper longer than ``max_delay_s``, or a shaped move over a drive limit
            (naming the motor, the value and the limit) without ``stretch`` (or one that a
            stretch by :data:`MAX_STRETCH` does not fix).
    """
    if not isinstance(shaper, Shaper):
        raise ShapingError(f"shape_move: shaper must be a Shaper, got {type(shaper).__name__}")
    if not isinstance(trajectory, Trajectory):
        raise ShapingError(f"shape_move: trajectory must be a cmrobot.motion.Trajectory, got {type(trajectory).__name__}")
    if limits is None:
        if robot is None:
            raise ShapingError("shape_move: give the robot or its drive limits (limits=drive_limits(robot.params))")
        limits = drive_limits(robot.params)
    if max_delay_s is not None:
        if not (isinstance(max_delay_s, (int, float)) and math.isfinite(max_delay_s) and max_delay_s > 0):
            raise ShapingError(f"shape_move: max_delay_s = {max_delay_s!r} must be a number of seconds > 0")
        if shaper.duration_s > max_delay_s:
            raise ShapingError(f"shape_move: the shaper ({shaper.kind}) lasts {shaper.duration_s:.6g} s, longer than "
                               f"max_delay_s = {max_delay_s:g} s; use a shorter shaper (ZV: half a period) or allow more delay")
    base = uniform_move(trajectory)
    jerk = trajectory.settings.get("planner") == "ruckig"
    unshaped_peaks = _peaks(*base, limits, jerk=jerk)
    factor = 1.0
    for _ in range(STRETCH_STEPS):
        moved = base if factor == 1.0 else _stretched(*base, factor)
        t, theta, theta_dot, theta_ddot = moved
        shaped_t, columns = _convolve(t, theta, theta_dot, theta_ddot, shaper)
        m = theta.shape[1]
        out = (shaped_t, columns[:, :m], columns[:, m:2 * m], columns[:, 2 * m:])
        peaks = _peaks(*out, limits, jerk=jerk, robot=robot, config=trajectory.config)
        bad = limit_violations(peaks, reference=unshaped_peaks)
        if not bad:
            settings = {**trajectory.settings, "shaper": shaper_record(shaper), "delay_s": float(shaped_t[-1] - t[-1]),
                        "stretch": factor, "unshaped_duration_s": trajectory.duration_s}
            shaped_traj = Trajectory(trajectory.config, *out, settings)
            return ShapedMove(shaped_traj, trajectory, shaper, float(shaped_t[-1] - t[-1]), factor, peaks)
        if not stretch:
            motor, what, value, limit, unit, _ = bad[0]
            raise ShapingError(f"shape_move: the move shaped by {shaper.kind} exceeds motor {motor}'s {what}: "
                               f"{value:.6g} {unit} > limit {limit:.6g} {unit}; use stretch=True (slows the move down), "
                               "a shaper with non-negative impulses, or plan the move with lower limits")
        factor *= max(_stretch_needed(bad, unshaped_peaks), 1.0 + 1e-3)
        if factor > MAX_STRETCH:
            break
    raise ShapingError(f"shape_move: no time-stretch up to {MAX_STRETCH:g} x brings the move shaped by {shaper.kind} "
                       "within the drive limits; use a shaper with non-negative impulses")


def _convolve(t, theta, theta_dot, theta_ddot, shaper: Shaper) -> tuple[np.ndarray, np.ndarray]:
    """The angles, velocities and accelerations convolved with ``shaper``, ``(t, (n, 12))``.

    The move is at rest before its start: a rest sample (start pose, zero rates) is put one
    step before it and dropped from the result (its shaped value is that rest), so that a
    move starting with a jump of acceleration (toppra) is shaped as that jump, not as an
    acceleration held before the start (which :func:`shape_reference`'s padding would do)."""
    dt = float(t[1] - t[0])
    rest = np.concatenate([theta[:1], np.zeros_like(theta[:1]), np.zeros_like(theta[:1])], axis=1)
    columns = np.vstack([rest, np.hstack([theta, theta_dot, theta_ddot])])
    shaped = shape_reference(np.concatenate([[t[0] - dt], t]), columns, shaper)
    return shaped.t_s[1:], shaped.reference[1:]


def shaper_record(shaper: Shaper) -> dict:
    """JSON-ready description of a shaper (SI units): kind, impulses, designs."""
    return {"kind": shaper.kind, "times_s": shaper.times_s.tolist(), "amplitudes": shaper.amplitudes.tolist(),
            "duration_s": shaper.duration_s,
            "designs": [{"kind": d.kind, "frequency_hz": d.frequency_hz, "damping_ratio": d.damping_ratio,
                         "tolerable_vibration": d.tolerable_vibration} for d in shaper.designs]}
