"""Motor torques of the closed-loop mechanism along a motion (rigid bodies, payload, gravity).

With q = q(theta) from the closure, G = dq/dtheta and the exact drift (dG/dt) theta_dot
(:class:`~cmrobot.motion.closed_loop.LoopKinematics`), the torques at the driving joints
theta1..theta4 (link side of the reducers) are the virtual-work projection of the tree's
inverse dynamics:

    tau = G^T rnea(q, G theta_dot, G theta_ddot + (dG/dt) theta_dot)

(Pinocchio's RNEA on the cut-open tree; the loop forces do no work on the closed-loop
velocities ``G theta_dot`` and drop out). The payload, when the robot carries one, is part
of the gripper body (:mod:`cmrobot.rigid.payload`); gravity is ``model.gravity`` (-9.81 m/s^2
along world z).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError
from cmrobot.motion.closed_loop import LoopKinematics
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["MotorTorques", "closed_loop_torques", "static_torques"]


@dataclass(frozen=True)
class MotorTorques:
    """Torques, speeds and powers of the driving joints along a motion.

    Attributes:
        config: Configuration name.
        trajectory: The motion (motor angles and derivatives).
        torque_nm: Torque at theta1..theta4 [N m] (link side; rad-driven joints), (n, 4).
        payload: The payload's description (``Payload.to_dict``) or None.
        q: Closed configurations along the motion (n, nq) [rad].
        v: Their closed-loop joint velocities ``G theta_dot`` (n, nv) [rad/s].
    """

    config: str
    trajectory: Trajectory
    torque_nm: np.ndarray
    payload: dict | None = None
    q: np.ndarray = field(default=None, repr=False)
    v: np.ndarray = field(default=None, repr=False)

    @property
    def power_w(self) -> np.ndarray:
        """Mechanical power of each driving joint, torque x speed [W], (n, 4)."""
        return self.torque_nm * self.trajectory.theta_dot_rad_s

    def peak_torque_nm(self) -> np.ndarray:
        """Largest |torque| of each motor over the motion [N m], (4,)."""
        return np.abs(self.torque_nm).max(axis=0)

    def rms_torque_nm(self) -> np.ndarray:
        """Root-mean-square torque of each motor over the motion's time [N m], (4,)
        (trapezoidal in time; a single sample gives its own |torque|)."""
        t = self.trajectory.t_s
        if t.size < 2:
            return np.abs(self.torque_nm[0])
        return np.sqrt(np.trapezoid(self.torque_nm**2, t, axis=0) / (t[-1] - t[0]))

    def peak_speed_rad_s(self) -> np.ndarray:
        """Largest |speed| of each motor's joint [rad/s], (4,)."""
        return np.abs(self.trajectory.theta_dot_rad_s).max(axis=0)

    def peak_power_w(self) -> np.ndarray:
        """Largest |power| of each motor [W], (4,)."""
        return np.abs(self.power_w).max(axis=0)

    def summary(self) -> dict:
        """JSON-ready per-motor peak and RMS figures (SI units)."""
        return {
            "peak_torque_nm": self.peak_torque_nm().tolist(),
            "rms_torque_nm": self.rms_torque_nm().tolist(),
            "peak_speed_rad_s": self.peak_speed_rad_s().tolist(),
            "peak_power_w": self.peak_power_w().tolist(),
        }


def _check_model(robot: Robot) -> None:
    if robot.model.nq != robot.model.nv:
        raise ModelError(f"robot {robot.config!r}: closed-loop inverse dynamics needs one-DOF joints only (nq = nv); "
                         f"it has nq = {robot.model.nq}, nv = {robot.model.nv}")


def closed_loop_torques(robot: Robot, trajectory: Trajectory) -> MotorTorques:
    """Motor torques along ``trajectory`` (see the module docstring).

    The loops are closed along the motion from a copy of the robot's solver (the robot's
    own continuation state is left alone).

    Raises:
        ClosureError: a sample could not be closed; ModelError: a joint with nq != nv.
    """
    _check_model(robot)
    twin = robot.copy()
    qs, _ = close_sequence(twin.solver, trajectory.theta_rad)
    loops = LoopKinematics(twin)
    model, data = twin.model, twin.model.createData()
    n = trajectory.n_samples
    tau = np.empty((n, loops.n_act))
    vs = np.empty((n, model.nv))
    for k in range(n):
        q = qs[k]
        G, P = loops.tangent(q)
        v = G @ trajectory.theta_dot_rad_s[k]
        a = G @ trajectory.theta_ddot_rad_s2[k] + loops.drift(q, v, P)
        tau[k] = G.T @ pin.rnea(model, data, q, v, a)
        vs[k] = v
    payload = robot.payload.to_dict(robot.params) if robot.payload is not None else None
    return MotorTorques(robot.config, trajectory, tau, payload, qs, vs)


def static_torques(robot: Robot, pose: Pose) -> np.ndarray:
    """Torques [N m] at theta1..theta4 holding ``pose`` against gravity: ``G^T g(q)``."""
    _check_model(robot)
    loops = LoopKinematics(robot)
    G, _ = loops.tangent(pose.q)
    return G.T @ pin.computeGeneralizedGravity(robot.model, loops.data, pose.q)
