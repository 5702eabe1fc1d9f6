"""Shared motions of the motion tests: a quintic rest-to-rest move in host angles."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

import cmrobot
from cmrobot.dynamics import move_response as engine
from cmrobot.dynamics.vibration import DEFAULT_DAMPING
from cmrobot.fem._threads import blas_threads
from cmrobot.motion import Trajectory
from cmrobot.motion import flexible as flex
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


def response_on_poses(robot, trajectory, poses, *, initial=None, n_modes: int = flex.DEFAULT_N_MODES, residual_s: float = 2.0):
    """The engine with sets of modes at the sample indices ``poses`` (the first 0, the last the
    end; each set used on the samples nearest its pose, each from its neighbour's by a Ritz
    update), from ``initial``'s vibration: the stage placement fixed, so that two computations
    differ only in what is compared."""
    loads = flex.move_loads(robot, trajectory)
    with blas_threads(1):
        sets = [engine.stage(0, 0, loads.system_at(0), n_modes)]
        for p in poses[1:]:
            sets.append(engine.stage(p, p, loads.system_at(p), n_modes, sets[-1]))
        starts = [0] + [(a + b + 1) // 2 for a, b in zip(poses[:-1], poses[1:])]
        sets = [dataclasses.replace(st, start=s) for st, s in zip(sets, starts)]
        return flex._response(robot.config, loads, sets, damping=DEFAULT_DAMPING, tolerance_m=1e-4, residual_s=residual_s,
                              settings={}, initial=initial)
