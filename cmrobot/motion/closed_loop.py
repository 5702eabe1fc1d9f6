"""Closed-loop kinematics to second order: q(theta), G = dq/dtheta and the acceleration drift.

For a closed pose ``q`` the loop constraints ``r(q) = 0`` (world-frame gaps of the point
cuts, linear joint couplings; :class:`~cmrobot.rigid.closure.ClosureSolver`) split the
velocities into actuated ``theta_dot`` and passive ``v_p``:

    J_a theta_dot + J_p v_p = 0          =>  v = G theta_dot,  G = [I; -J_p^+ J_a]
    J_a theta_ddot + J_p a_p + gamma = 0  =>  a = G theta_ddot + (dG/dt) theta_dot

with ``gamma = dJ/dt v`` the gaps' second derivative at zero acceleration: for a point cut
the difference of the two frames' classical accelerations at ``a = 0`` (Pinocchio's
``getFrameClassicalAcceleration`` after ``forwardKinematics(q, v, 0)``), zero for a linear
coupling. So ``(dG/dt) theta_dot = [0; -J_p^+ gamma]`` is exact, not a finite difference
along the path. Joints neither actuated nor moved by a loop keep their value (rows of 0).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cmrobot.rigid.robot import Robot

__all__ = ["LoopKinematics"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class LoopKinematics:
    """Velocity and acceleration maps of one robot's closed loops (own Pinocchio data).

    Args:
        robot: The robot; its closure solver supplies the constraint Jacobian.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        solver = robot.solver
        self.solver = solver
        self.act_v = np.asarray(solver.act_v, dtype=int)
        self.passive_v = np.asarray(solver.passive_v, dtype=int)
        self.n_act = len(self.act_v)
        self._pairs = [(robot.model.getFrameId(c.frame1), robot.model.getFrameId(c.frame2))
                       for c in robot.closures if c.type == "point"]
        self._zero_a = np.zeros(robot.model.nv)

    def tangent(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(G, P)`` at the closed configuration ``q``: ``G = dq/dtheta`` (nv x n_act) and
        ``P = J_p^+`` (n_passive x n_rows), the least-squares inverse of the passive Jacobian."""
        G = np.zeros((self.model.nv, self.n_act))
        G[self.act_v, np.arange(self.n_act)] = 1.0
        if self.passive_v.size == 0:
            return G, np.zeros((0, 0))
        jac = self.solver.jacobian(q)
        jp = jac[:, self.passive_v]
        qmat, rmat = np.linalg.qr(jp)  # J_p has full column rank; the rows of a planar loop are redundant
        P = np.linalg.solve(rmat, qmat.T)
        G[self.passive_v] = -P @ jac[:, self.act_v]
        return G, P

    def drift(self, q: np.ndarray, v: np.ndarray, P: np.ndarray) -> np.ndarray:
        """``(dG/dt) theta_dot`` (nv,) at ``q`` with the closed-loop velocity ``v = G theta_dot``."""
        out = np.zeros(self.model.nv)
        if not self._pairs:
            return out
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        gamma = np.zeros(P.shape[1])
        for k, (f1, f2) in enumerate(self._pairs):
            a1 = pin.getFrameClassicalAcceleration(model, data, f1, _LWA).linear
            a2 = pin.getFrameClassicalAcceleration(model, data, f2, _LWA).linear
            gamma[3 * k : 3 * k + 3] = a1 - a2
        out[self.passive_v] = -P @ gamma
        return out
