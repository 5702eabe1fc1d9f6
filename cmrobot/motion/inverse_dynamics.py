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

import threading
import weakref
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError, ModelError
from cmrobot.motion.batch_dynamics import BatchLoopDynamics
from cmrobot.motion.closed_loop import LoopKinematics
from cmrobot.motion.path_dynamics import straight_path, torques_on_path
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.closure import ClosureResult, close_sequence
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["METHODS", "MotorTorques", "closed_loop_torques", "static_torques"]

#: How the torques are evaluated (see :func:`closed_loop_torques`).
METHODS = ("auto", "path", "batch", "pinocchio")


@dataclass(frozen=True)
class MotorTorques:
    """Torques, speeds and powers of the driving joints along a motion.

    Attributes:
        config: Configuration name.
        trajectory: The motion (motor angles and derivatives).
        torque_nm: Torque at theta1..theta4 [N m] (link side; rad-driven joints), (n, 4).
        payload: The payload's description (``Payload.to_dict``) or None.
        q: Closed configurations along the motion (n, nq) [rad] (None for ``method="path"``,
            which closes the loops at its interpolation points only).
        v: Their closed-loop joint velocities ``G theta_dot`` (n, nv) [rad/s] (None likewise).
        method: How the torques were evaluated (:data:`METHODS`).
        error_estimate_nm: Interpolation error estimate of ``method="path"`` [N m] (0 otherwise).
    """

    config: str
    trajectory: Trajectory
    torque_nm: np.ndarray
    payload: dict | None = None
    q: np.ndarray = field(default=None, repr=False)
    v: np.ndarray = field(default=None, repr=False)
    method: str = "pinocchio"
    error_estimate_nm: float = 0.0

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


#: Per thread and robot: a twin with its own closure solver and the batched dynamics.
_local = threading.local()


def _engine(robot: Robot, theta_start: np.ndarray) -> tuple[Robot, BatchLoopDynamics, ClosureResult]:
    """The robot's twin and its :class:`BatchLoopDynamics`, built once per thread and robot,
    and the closed pose at ``theta_start`` [rad], solved from the closed pose at the centre of
    the workspace: the start a move's sweep continues from (a result depends on its inputs
    only, not on earlier calls)."""
    cache = _local.__dict__.setdefault("engines", weakref.WeakKeyDictionary())
    entry = cache.get(robot)
    if entry is None:
        _check_model(robot)
        twin = robot.copy()
        ws = twin.workspace
        centre = twin.solve(0.5 * (ws.host_lower_rad + ws.host_upper_rad) * np.array([0.0, 1.0, 1.0, 0.0]), host=True)
        entry = cache[robot] = (twin, BatchLoopDynamics(twin), centre.q)
    twin, batch, q_centre = entry
    return twin, batch, twin.solver.solve(theta_start, q_centre)


def closed_loop_torques(robot: Robot, trajectory: Trajectory, *, method: str = "auto") -> MotorTorques:
    """Motor torques along ``trajectory`` (see the module docstring).

    The loops are closed along the motion from a copy of the robot's solver (the robot's
    own continuation state is left alone).

    Args:
        robot: The robot (with its payload, if any).
        trajectory: Motor angles, velocities and accelerations at the samples.
        method: ``"pinocchio"``: Pinocchio's RNEA, frame Jacobians and classical
            accelerations per sample (the reference); ``"batch"``: the same quantities for
            all samples at once with numpy (:mod:`~cmrobot.motion.batch_dynamics`);
            ``"path"``: a straight path in motor angles (a phase-synchronised move) from
            exact evaluations at Chebyshev points (:mod:`~cmrobot.motion.path_dynamics`);
            ``"auto"`` (default): ``"path"`` when the motion is straight, else ``"batch"``.

    Raises:
        ClosureError: a sample could not be closed; ModelError: a joint with nq != nv;
        InputError: an unknown method, or ``"path"`` for a motion that is not straight.
    """
    if method not in METHODS:
        raise InputError(f"method {method!r} must be one of {', '.join(METHODS)}")
    twin, batch, start = _engine(robot, trajectory.theta_rad[0])
    payload = robot.payload.to_dict(robot.params) if robot.payload is not None else None
    if method in ("auto", "path"):
        path = straight_path(trajectory.theta_rad, trajectory.theta_dot_rad_s, trajectory.theta_ddot_rad_s2)
        if path is None and method == "path":
            raise InputError("method='path' needs a motion on a straight line in motor angles (a phase-synchronised "
                             "move); use method='batch'")
        if path is not None:
            tau, error = torques_on_path(twin, twin.solver, *path, batch=batch, start=start)
            return MotorTorques(robot.config, trajectory, tau, payload, method="path", error_estimate_nm=error)
    qs, _ = close_sequence(twin.solver, trajectory.theta_rad, start=start)
    if method in ("auto", "batch"):
        tau, vs = batch.torques(qs, trajectory.theta_dot_rad_s, trajectory.theta_ddot_rad_s2)
        return MotorTorques(robot.config, trajectory, tau, payload, qs, vs, method="batch")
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
    return MotorTorques(robot.config, trajectory, tau, payload, qs, vs, method="pinocchio")


def static_torques(robot: Robot, pose: Pose) -> np.ndarray:
    """Torques [N m] at theta1..theta4 holding ``pose`` against gravity: ``G^T g(q)``."""
    _check_model(robot)
    loops = LoopKinematics(robot)
    G, _ = loops.tangent(pose.q)
    return G.T @ pin.computeGeneralizedGravity(robot.model, loops.data, pose.q)
