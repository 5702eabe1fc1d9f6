"""A sampled motion of the motor angles: what the planners return and the dynamics consume."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import InputError

__all__ = ["REST_RTOL", "Trajectory"]

#: A move is at rest where its speeds (and at its end its accelerations) are below this share
#: of their peaks (a toppra move may start with a jump of acceleration).
REST_RTOL = 1e-9


@dataclass(frozen=True)
class Trajectory:
    """Motor angles and their derivatives at sample times.

    Attributes:
        config: Configuration name the angles belong to.
        t_s: Sample times [s], (n,), strictly increasing.
        theta_rad: Motor angles theta1..theta4 [rad], (n, 4) (the configuration's own).
        theta_dot_rad_s: Their velocities [rad/s], (n, 4).
        theta_ddot_rad_s2: Their accelerations [rad/s^2], (n, 4).
        settings: How the motion was made (planner, limits, rate), for the record.
    """

    config: str
    t_s: np.ndarray
    theta_rad: np.ndarray
    theta_dot_rad_s: np.ndarray
    theta_ddot_rad_s2: np.ndarray
    settings: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float).reshape(-1)
        n = t.size
        if n < 1 or not np.isfinite(t).all() or (n > 1 and np.any(np.diff(t) <= 0)):
            raise InputError(f"trajectory times t_s must be finite and strictly increasing, got {n} samples")
        object.__setattr__(self, "t_s", t)
        for name in ("theta_rad", "theta_dot_rad_s", "theta_ddot_rad_s2"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 2 or value.shape[0] != n or not np.isfinite(value).all():
                raise InputError(f"trajectory {name} must be finite with shape ({n}, n_motors), got {value.shape}")
            object.__setattr__(self, name, value)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return self.t_s.size

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t_s[-1] - self.t_s[0])

    def not_at_rest(self) -> str | None:
        """Why the move is not rest-to-rest (speed at either end, or acceleration at its end,
        above :data:`REST_RTOL` of its peak), or None when it is."""
        checks = ((self.theta_dot_rad_s, 0, "start", "speed"), (self.theta_dot_rad_s, -1, "end", "speed"),
                  (self.theta_ddot_rad_s2, -1, "end", "acceleration"))
        for rates, row, where, what in checks:
            value, scale = float(np.abs(rates[row]).max()), float(np.abs(rates).max())
            if value > REST_RTOL * scale:
                return f"the move is not at rest at its {where} (joint {what} {value:.3g}, peak {scale:.3g})"
        return None
