"""Shared motions of the motion tests: a quintic rest-to-rest move in host angles."""

from __future__ import annotations

import functools

import numpy as np

import cmrobot
from cmrobot.motion import Trajectory
from cmrobot.rigid.payload import Payload

#: The move's end poses in host angles [deg] (yaw, big arm, forearm relative, gripper).
START_HOST_DEG = (0.0, 0.0, 30.0, -20.0)
END_HOST_DEG = (60.0, 30.0, 60.0, 30.0)
#: A box off the gripper's axis, so that every motor feels it.
BOX = Payload(10.0, box_m=(0.40, 0.30, 0.20), offset_m=(0.04, -0.03, -0.15))


@functools.cache
def loaded_robot(config: str, tol_m: float = 1e-12):
    """The robot carrying :data:`BOX`, loops closed to ``tol_m`` (tight: the energy checks
    differentiate numerically through the closure)."""
    return cmrobot.load(config, payload=BOX, tol_m=tol_m)


class QuinticMove:
    """theta(t) = a + s(t) (b - a) with the quintic s of zero end velocity and acceleration."""

    def __init__(self, robot, duration_s: float = 0.8) -> None:
        self.config = robot.config
        self.a = robot.workspace.from_host(np.radians(START_HOST_DEG))
        self.b = robot.workspace.from_host(np.radians(END_HOST_DEG))
        self.duration_s = duration_s

    def __call__(self, t_s) -> Trajectory:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        s, T = t / self.duration_s, self.duration_s
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        ddp = (60 * s - 180 * s**2 + 120 * s**3) / T**2
        d = self.b - self.a
        return Trajectory(self.config, t, self.a + np.outer(p, d), np.outer(dp, d), np.outer(ddp, d))
