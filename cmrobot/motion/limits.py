"""Drive limits of motors 1-4 (from the parameter set) and the motor-side loads of a motion.

The parameter set holds, per motor, the shaft speed, rated (continuous) and peak torque,
rotor inertia and reducer ratio, and per joint the acceleration and jerk limits of the
planner (:data:`cmrobot.rigid.params.DRIVE_SOURCE` says where the numbers come from). A
joint torque ``tau`` [N m, link side] at joint acceleration ``theta_ddot`` needs the shaft
torque ``tau / N + J_rotor N theta_ddot`` (the motor also accelerates its own rotor; the
reducer's efficiency is taken as 1) at the shaft speed ``N theta_dot``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from cmrobot.errors import InputError

__all__ = ["DriveLimits", "drive_limits", "motor_loads", "rating_summary"]

N_MOTORS = 4


@dataclass(frozen=True)
class DriveLimits:
    """Limits of motors 1-4, each an array (4,).

    Attributes:
        max_speed_rad_s: Largest shaft speed [rad/s] (motor side).
        rated_torque_nm: Continuous shaft torque [N m] (motor side).
        peak_torque_nm: Peak shaft torque [N m] (motor side).
        rotor_inertia_kgm2: Rotor inertia [kg m^2] (motor side).
        reducer_ratio: Motor turns per joint turn [1].
        max_accel_rad_s2: Joint acceleration limit of the planner [rad/s^2] (link side).
        max_jerk_rad_s3: Joint jerk limit of the planner [rad/s^3] (link side).
    """

    max_speed_rad_s: np.ndarray
    rated_torque_nm: np.ndarray
    peak_torque_nm: np.ndarray
    rotor_inertia_kgm2: np.ndarray
    reducer_ratio: np.ndarray
    max_accel_rad_s2: np.ndarray
    max_jerk_rad_s3: np.ndarray

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (N_MOTORS,) or not np.isfinite(value).all() or np.any(value <= 0):
                raise InputError(f"drive limit {name} = {np.asarray(getattr(self, name)).tolist()} must be {N_MOTORS} "
                                 "finite numbers > 0 (one per motor)")
            object.__setattr__(self, name, value)

    @property
    def joint_max_speed_rad_s(self) -> np.ndarray:
        """Largest joint speed [rad/s] (link side): shaft speed / reducer ratio."""
        return self.max_speed_rad_s / self.reducer_ratio

    @property
    def joint_peak_torque_nm(self) -> np.ndarray:
        """Peak shaft torque seen at the joint [N m] (x reducer ratio)."""
        return self.peak_torque_nm * self.reducer_ratio

    @property
    def joint_rated_torque_nm(self) -> np.ndarray:
        """Continuous shaft torque seen at the joint [N m] (x reducer ratio)."""
        return self.rated_torque_nm * self.reducer_ratio

    def to_dict(self) -> dict:
        """JSON-ready (SI units; motor side unless 'joint')."""
        out = {name: getattr(self, name).tolist() for name in self.__dataclass_fields__}
        out["joint_max_speed_rad_s"] = self.joint_max_speed_rad_s.tolist()
        return out


def drive_limits(params: Mapping[str, float]) -> DriveLimits:
    """The :class:`DriveLimits` of a resolved parameter set (``robot.params``)."""
    def row(pattern: str) -> list[float]:
        try:
            return [float(params[pattern.format(i=i)]) for i in range(1, N_MOTORS + 1)]
        except KeyError as exc:
            raise InputError(f"the parameter set lacks the drive parameter {exc.args[0]!r}; "
                             "start from cmrobot.rigid.params.default_params()") from exc
    return DriveLimits(row("motor{i}_max_speed_rad_s"), row("motor{i}_rated_torque_nm"), row("motor{i}_peak_torque_nm"),
                       row("motor{i}_rotor_inertia_kgm2"), row("motor{i}_reducer_ratio"), row("joint{i}_max_accel_rad_s2"),
                       row("joint{i}_max_jerk_rad_s3"))


def motor_loads(torque_nm: np.ndarray, theta_dot_rad_s: np.ndarray, theta_ddot_rad_s2: np.ndarray,
                limits: DriveLimits) -> tuple[np.ndarray, np.ndarray]:
    """Shaft torque [N m] and shaft speed [rad/s] of each motor, both (n, 4), from the joint
    torques (link side) and the joint velocities and accelerations (see the module docstring)."""
    n = limits.reducer_ratio
    return torque_nm / n + limits.rotor_inertia_kgm2 * n * theta_ddot_rad_s2, theta_dot_rad_s * n


def rating_summary(torques, limits: DriveLimits) -> dict:
    """Per-motor peak and RMS loads of a motion against the ratings (JSON-ready, SI units).

    Args:
        torques: A :class:`~cmrobot.motion.inverse_dynamics.MotorTorques`.
        limits: The drives.

    Returns:
        For each motor ``M1``..``M4``: joint peak/RMS torque [N m] (link side), shaft
        peak/RMS torque [N m] with the rotor's inertia, shaft peak speed [rad/s], peak
        power [W], the ratings and ``within_ratings`` (shaft peak <= peak torque, shaft
        RMS <= rated torque, shaft speed <= max speed).
    """
    traj = torques.trajectory
    shaft, speed = motor_loads(torques.torque_nm, traj.theta_dot_rad_s, traj.theta_ddot_rad_s2, limits)
    t = traj.t_s
    span = t[-1] - t[0]
    rms = np.sqrt(np.trapezoid(shaft**2, t, axis=0) / span) if t.size > 1 else np.abs(shaft[0])
    peak = np.abs(shaft).max(axis=0)
    top = np.abs(speed).max(axis=0)
    joint_peak, joint_rms = torques.peak_torque_nm(), torques.rms_torque_nm()
    power = torques.peak_power_w()
    out = {}
    for i in range(N_MOTORS):
        out[f"M{i + 1}"] = {
            "joint_peak_torque_nm": float(joint_peak[i]), "joint_rms_torque_nm": float(joint_rms[i]),
            "shaft_peak_torque_nm": float(peak[i]), "shaft_rms_torque_nm": float(rms[i]),
            "shaft_peak_speed_rad_s": float(top[i]), "peak_power_w": float(power[i]),
            "rated_torque_nm": float(limits.rated_torque_nm[i]), "peak_torque_nm": float(limits.peak_torque_nm[i]),
            "max_speed_rad_s": float(limits.max_speed_rad_s[i]), "reducer_ratio": float(limits.reducer_ratio[i]),
            "peak_torque_share": float(peak[i] / limits.peak_torque_nm[i]),
            "rms_torque_share": float(rms[i] / limits.rated_torque_nm[i]),
            "within_ratings": bool(peak[i] <= limits.peak_torque_nm[i] and rms[i] <= limits.rated_torque_nm[i]
                                   and top[i] <= limits.max_speed_rad_s[i] * (1 + 1e-9)),
        }
    return out
