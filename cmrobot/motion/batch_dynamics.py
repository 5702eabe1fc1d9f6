"""Closed-loop inverse dynamics of many samples at once (numpy, revolute joints).

The per-sample path (:func:`~cmrobot.motion.inverse_dynamics.closed_loop_torques` with
``method="pinocchio"``) makes a dozen Pinocchio calls per sample; a 1 s move at 1 kHz is a
thousand samples. This module evaluates the same quantities for all samples together, as
arrays over the samples, joint by joint down and up the tree:

1. placements: ``R_j = R_parent R0_j Rot(a_j, q_j)``, ``p_j = p_parent + R_parent p0_j``;
2. the loop Jacobian (world gap of each point cut: columns ``z_k x (p_f - p_k)`` over the
   joints supporting each frame; coupling rows constant), ``G = [I; -J_p^+ J_a]`` by
   batched normal equations, ``v = G theta_dot``;
3. the drift ``(dG/dt) theta_dot = -J_p^+ gamma`` from the frames' classical accelerations at
   zero joint acceleration (the same recursion as step 4 with ``a = 0``);
4. Newton-Euler in world axes: ``omega_j = omega_parent + z_j v_j``, ``alpha_j = alpha_parent +
   z_j a_j + omega_parent x z_j v_j``, origin accelerations by rigid-body transport, body
   forces ``m (a_com - g)`` and moments ``I alpha + omega x I omega`` about the centre of mass,
   summed up the tree; ``tau_j = z_j . n_j``, then ``G^T tau``.

Tests check it against the Pinocchio path (RNEA, frame Jacobians, classical accelerations)
to 1e-9 relative.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError
from cmrobot.rigid.batch import ALIGNED_AXES, revolute_axis, skew
from cmrobot.rigid.robot import Robot

__all__ = ["BatchLoopDynamics"]



def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (faster than np.cross for small rows)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty((a.shape[0], 3))  # filled column by column: column_stack's copies cost more than the products
    np.subtract(a1 * b2, a2 * b1, out=out[:, 0])
    np.subtract(a2 * b0, a0 * b2, out=out[:, 1])
    np.subtract(a0 * b1, a1 * b0, out=out[:, 2])
    return out


def _matvec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n, 3, 3) @ (3,) -> (n, 3) as one matrix product."""
    return (m.reshape(-1, 3) @ v).reshape(-1, 3)


def _matmat(m: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(n, 3, 3) @ (3, 3) -> (n, 3, 3) as one matrix product."""
    return (m.reshape(-1, 3) @ k).reshape(-1, 3, 3)


def _spd_solver(N: np.ndarray):
    """Solve ``N x = b`` for a stack of symmetric positive definite matrices (n, m, m):
    numpy's batched Cholesky, then forward and back substitution vectorised over the stack
    (numpy's batched ``solve`` costs a LAPACK call per matrix)."""
    L = np.linalg.cholesky(N)
    m = N.shape[1]
    diag = np.einsum("nii->ni", L)

    def solve(b: np.ndarray) -> np.ndarray:  # b: (n, m, k)
        y = np.empty_like(b)
        for i in range(m):
            y[:, i] = (b[:, i] - np.einsum("nj,njk->nk", L[:, i, :i], y[:, :i])) / diag[:, i, None]
        x = np.empty_like(b)
        for i in range(m - 1, -1, -1):
            x[:, i] = (y[:, i] - np.einsum("nj,njk->nk", L[:, i + 1 :, i], x[:, i + 1 :])) / diag[:, i, None]
        return x

    return solve


class BatchLoopDynamics:
    """Vectorised closed-loop kinematics and inverse dynamics of one robot.

    Args:
        robot: A robot whose joints are all one-DOF revolute (nq = nv).

    Raises:
        ModelError: a joint that is not revolute.
    """

    def __init__(self, robot: Robot) -> None:
        model = robot.model
        self.model = model
        self.nv = model.nv
        self.joints = []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            axis = revolute_axis(joint)
            if axis is None:
                raise ModelError(f"joint {model.names[j]!r} is a {joint.shortname()}; the batched dynamics handle revolute joints only")
            placement = model.jointPlacements[j]
            aligned = int(np.argmax(np.abs(axis))) if joint.shortname() in ALIGNED_AXES else None
            k = skew(axis)
            inertia = model.inertias[j]
            self.joints.append((j, model.parents[j], joint.idx_v, placement.rotation.copy(), placement.translation.copy(),
                                axis, k, aligned, float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)))
        self.gravity = np.array(model.gravity.linear)
        solver = robot.solver
        self.act_v = np.asarray(solver.act_v, dtype=int)
        self.passive_v = np.asarray(solver.passive_v, dtype=int)
        self.n_act = len(self.act_v)
        self.cuts = []
        for c in robot.closures:
            if c.type == "point":
                f1, f2 = model.frames[model.getFrameId(c.frame1)], model.frames[model.getFrameId(c.frame2)]
                self.cuts.append(((f1.parentJoint, f1.placement.translation.copy()), (f2.parentJoint, f2.placement.translation.copy())))
        self.n_rows = solver.n_rows
        self.coupling_rows = np.zeros((self.n_rows - 3 * len(self.cuts), self.nv))
        for r, c in enumerate(c for c in robot.closures if c.type != "point"):
            for joint_name, coef in c.terms:
                self.coupling_rows[r, model.joints[model.getJointId(joint_name)].idx_v] += coef
        # the joints supporting each body (itself and its ancestors), by velocity index
        self.support = {0: []}
        for j, parent, iv, *_ in self.joints:
            self.support[j] = [*self.support[parent], (j, iv)]

    # -- kinematics ---------------------------------------------------------------------
    def placements(self, q: np.ndarray) -> tuple[dict, dict, dict]:
        """World rotations (n, 3, 3), origins (n, 3) and axes (n, 3) of every joint's body."""
        n = q.shape[0]
        rot = {0: np.broadcast_to(np.eye(3), (n, 3, 3))}
        pos = {0: np.zeros((n, 3))}
        axes = {}
        for j, parent, iv, place_r, place_p, axis, k, aligned, *_ in self.joints:
            m = _matmat(rot[parent], place_r)
            if aligned is not None:  # rotation about a coordinate axis: mix two columns
                c, s = np.cos(q[:, iv])[:, None], np.sin(q[:, iv])[:, None]
                a, b, d = aligned, (aligned + 1) % 3, (aligned + 2) % 3
                r = np.empty_like(m)
                r[:, :, a] = m[:, :, a]
                r[:, :, b] = c * m[:, :, b] + s * m[:, :, d]
                r[:, :, d] = c * m[:, :, d] - s * m[:, :, b]
            else:  # Rodrigues: R = M (I + sin q K + (1 - cos q) K^2)
                c, s = np.cos(q[:, iv])[:, None, None], np.sin(q[:, iv])[:, None, None]
                r = m + s * _matmat(m, k) + (1 - c) * _matmat(m, k @ k)
            rot[j] = r
            pos[j] = pos[parent] + _matvec(rot[parent], place_p)
            axes[j] = _matvec(m, axis)
        return rot, pos, axes

    def _point(self, rot, pos, body: int, local: np.ndarray) -> np.ndarray:
        return pos[body] + _matvec(rot[body], local) if body else np.broadcast_to(local, pos[0].shape)

    def jacobian(self, rot, pos, axes) -> np.ndarray:
        """Loop Jacobian (n, n_rows, nv): world gaps of the point cuts, then the couplings."""
        n = pos[0].shape[0]
        jac = np.zeros((n, self.n_rows, self.nv))
        for c, ((b1, l1), (b2, l2)) in enumerate(self.cuts):
            for sign, body, local in ((1.0, b1, l1), (-1.0, b2, l2)):
                p = self._point(rot, pos, body, local)
                for j, iv in self.support[body]:
                    jac[:, 3 * c : 3 * c + 3, iv] += sign * _cross(axes[j], p - pos[j])
        jac[:, 3 * len(self.cuts) :, :] = self.coupling_rows
        return jac

    def tangent(self, jac: np.ndarray):
        """``G`` (n, nv, n_act) and ``P``, a function applying ``J_p^+`` (the least-squares
        inverse of the passive Jacobian, by its normal equations) to (n, n_rows, k) arrays."""
        n = jac.shape[0]
        G = np.zeros((n, self.nv, self.n_act))
        G[:, self.act_v, np.arange(self.n_act)] = 1.0
        if self.passive_v.size == 0:
            return G, None
        jp = jac[:, :, self.passive_v]
        jpt = jp.transpose(0, 2, 1)
        solve = _spd_solver(jpt @ jp)

        def P(b: np.ndarray) -> np.ndarray:
            return solve(jpt @ b)

        G[:, self.passive_v, :] = -P(jac[:, :, self.act_v])
        return G, P

    def _motion(self, rot, pos, axes, v: np.ndarray, a: np.ndarray):
        """Angular velocity, angular acceleration and origin acceleration (n, 3) of every body."""
        n = v.shape[0]
        zero = np.zeros((n, 3))
        omega, alpha, acc = {0: zero}, {0: zero}, {0: zero}
        for j, parent, iv, *_ in self.joints:
            z = axes[j]
            w0 = omega[parent]
            d = pos[j] - pos[parent]
            omega[j] = w0 + z * v[:, iv : iv + 1]
            alpha[j] = alpha[parent] + z * a[:, iv : iv + 1] + _cross(w0, z) * v[:, iv : iv + 1]
            acc[j] = acc[parent] + _cross(alpha[parent], d) + _cross(w0, _cross(w0, d))
        return omega, alpha, acc

    def drift(self, rot, pos, axes, v: np.ndarray, P) -> np.ndarray:
        """``(dG/dt) theta_dot`` (n, nv) from the cut points' classical accelerations at a = 0."""
        n = v.shape[0]
        out = np.zeros((n, self.nv))
        if not self.cuts or P is None:
            return out
        omega, alpha, acc = self._motion(rot, pos, axes, v, np.zeros_like(v))
        gamma = np.zeros((n, self.n_rows))
        for c, ((b1, l1), (b2, l2)) in enumerate(self.cuts):
            for sign, body, local in ((1.0, b1, l1), (-1.0, b2, l2)):
                r = self._point(rot, pos, body, local) - pos[body]
                w = omega[body]
                gamma[:, 3 * c : 3 * c + 3] += sign * (acc[body] + _cross(alpha[body], r) + _cross(w, _cross(w, r)))
        out[:, self.passive_v] = -P(gamma[:, :, None])[:, :, 0]
        return out

    # -- dynamics -------------------------------------------------------------------------
    def rnea(self, rot, pos, axes, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint torques (n, nv) of the tree (Newton-Euler, world axes, gravity included)."""
        omega, alpha, acc = self._motion(rot, pos, axes, v, a)
        force, moment = {}, {}
        for j, _, _, _, _, _, _, _, mass, lever, inertia in self.joints:
            R = rot[j]
            r = _matvec(R, lever)
            w, al = omega[j], alpha[j]
            a_com = acc[j] + _cross(al, r) + _cross(w, _cross(w, r)) - self.gravity
            f = mass * a_com
            # Euler's equation in body axes (constant inertia), turned back to world axes
            w_body, al_body = (R * w[:, :, None]).sum(axis=1), (R * al[:, :, None]).sum(axis=1)
            n_body = al_body @ inertia.T + _cross(w_body, w_body @ inertia.T)
            n_com = (R * n_body[:, None, :]).sum(axis=2)
            force[j], moment[j] = f, n_com + _cross(r, f)  # moment about the body's origin
        tau = np.zeros_like(v)
        for j, parent, iv, *_ in reversed(self.joints):
            tau[:, iv] = np.einsum("ni,ni->n", axes[j], moment[j])
            if parent:
                force[parent] = force[parent] + force[j]
                moment[parent] = moment[parent] + moment[j] + _cross(pos[j] - pos[parent], force[j])
        return tau

    def body_motion(self, q: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray):
        """Every body's world rotation (n, 3, 3), origin (n, 3), angular velocity and
        acceleration and origin acceleration (n, 3) along a closed motion: dicts by joint
        index (0: the universe)."""
        rot, pos, axes = self.placements(q)
        G, P = self.tangent(self.jacobian(rot, pos, axes))
        v = np.einsum("nva,na->nv", G, theta_dot)
        a = np.einsum("nva,na->nv", G, theta_ddot) + self.drift(rot, pos, axes, v, P)
        omega, alpha, acc = self._motion(rot, pos, axes, v, a)
        return rot, pos, omega, alpha, acc

    def torques(self, q: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Motor torques (n, n_act) [N m] and closed-loop joint velocities (n, nv) [rad/s] at
        closed configurations ``q`` (n, nq) with motor velocities and accelerations (n, n_act)."""
        rot, pos, axes = self.placements(q)
        G, P = self.tangent(self.jacobian(rot, pos, axes))
        v = np.einsum("nva,na->nv", G, theta_dot)
        a = np.einsum("nva,na->nv", G, theta_ddot) + self.drift(rot, pos, axes, v, P)
        tau = self.rnea(rot, pos, axes, v, a)
        return np.einsum("nva,nv->na", G, tau), v


def check_against_pinocchio(robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """Largest |batched RNEA - Pinocchio's rnea| over the samples [N m] (a self-check)."""
    batch = BatchLoopDynamics(robot)
    rot, pos, axes = batch.placements(q)
    tau = batch.rnea(rot, pos, axes, v, a)
    data = robot.model.createData()
    return float(max(np.abs(tau[k] - pin.rnea(robot.model, data, q[k], v[k], a[k])).max() for k in range(len(q))))
