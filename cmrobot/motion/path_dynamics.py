"""Torques along a straight path in motor angles, from a few exact evaluations.

On a path ``theta = a + s d`` (a phase-synchronised point-to-point move is one) the
closed-loop torques take the form the time-optimal path planners use,

    tau(t) = m(s) s_ddot + c(s) s_dot^2 + g(s),

with ``m(s) = tau(s; s_dot = 0, s_ddot = 1) - g(s)``, ``c(s) = tau(s; 1, 0) - g(s)`` and
``g(s) = tau(s; 0, 0)`` functions of the path coordinate only (the velocity terms of the
closed-loop dynamics are quadratic in the velocity). They are evaluated exactly
(:class:`~cmrobot.motion.batch_dynamics.BatchLoopDynamics` at closed poses) at the
Chebyshev-Lobatto points of the path's range and interpolated (barycentric formula):
analytic functions of ``s``, they converge geometrically in the number of points. The
interpolation error is estimated by the nested interpolant on every other point and
returned with the torques.
"""

from __future__ import annotations

import numpy as np

from cmrobot.motion.batch_dynamics import BatchLoopDynamics
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Robot

__all__ = ["DEFAULT_NODES", "straight_path", "torques_on_path"]

#: Chebyshev-Lobatto points on the path (2^k + 1 so that every other point is the nested
#: interpolant of the error estimate).
DEFAULT_NODES = 33
#: A motion is on a straight path when it leaves the line by less than this share of its length.
STRAIGHT_RTOL = 1e-10


def straight_path(theta: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray):
    """``(a, d, s, s_dot, s_ddot)`` when the motion is ``theta = a + s d`` (every sample, its
    velocity and acceleration along ``d``), else None."""
    a = theta[0]
    d = theta[-1] - a
    length2 = float(d @ d)
    if length2 == 0.0:
        return None
    u = d / length2
    s, s_dot, s_ddot = (theta - a) @ u, theta_dot @ u, theta_ddot @ u
    scale = np.sqrt(length2)
    for x, xs in ((theta - a, s), (theta_dot, s_dot), (theta_ddot, s_ddot)):
        size = max(1.0, float(np.abs(xs).max()))
        if np.abs(x - np.outer(xs, d)).max() > STRAIGHT_RTOL * scale * size:
            return None
    return a, d, s, s_dot, s_ddot


def _lobatto(lo: float, hi: float, n: int) -> np.ndarray:
    k = np.arange(n)
    return lo + (hi - lo) * 0.5 * (1.0 - np.cos(np.pi * k / (n - 1)))


def _barycentric_matrix(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Matrix (len(x), len(nodes)) of the Chebyshev-Lobatto barycentric interpolant."""
    n = nodes.size
    w = (-1.0) ** np.arange(n)
    w[0] *= 0.5
    w[-1] *= 0.5
    diff = x[:, None] - nodes[None, :]
    exact = diff == 0.0
    diff[exact] = 1.0
    weights = w / diff
    out = weights / weights.sum(axis=1, keepdims=True)
    hit = exact.any(axis=1)
    out[hit] = exact[hit].astype(float)
    return out


def torques_on_path(robot: Robot, solver, a: np.ndarray, d: np.ndarray, s: np.ndarray, s_dot: np.ndarray,
                    s_ddot: np.ndarray, *, nodes: int = DEFAULT_NODES, batch: BatchLoopDynamics | None = None,
                    start=None):
    """Torques (n, n_act) [N m] on ``theta = a + s d``, and the interpolation error estimate [N m].

    Args:
        robot: The robot.
        solver: A closure solver of it.
        a, d: Start and direction of the path in motor angles [rad].
        s, s_dot, s_ddot: Path coordinate and its derivatives at the samples [1, 1/s, 1/s^2].
        nodes: Chebyshev-Lobatto points (odd, >= 5).
        batch: A :class:`BatchLoopDynamics` of the robot to reuse.
        start: The closed pose (a ``ClosureResult`` or ``ClosureState``) the sweep of the
            path's points continues from (default: the solver's cold start).
    """
    batch = BatchLoopDynamics(robot) if batch is None else batch
    lo, hi = float(s.min()), float(s.max())
    if hi - lo <= 0.0:
        hi = lo + 1e-9
    sn = _lobatto(lo, hi, nodes)
    qs, _ = close_sequence(solver, a + np.outer(sn, d), start=start)
    zero = np.zeros((nodes, d.size))
    line = np.broadcast_to(d, (nodes, d.size))
    q3 = np.concatenate([qs, qs, qs])
    dot = np.concatenate([zero, line, zero])
    ddot = np.concatenate([zero, zero, line])
    tau, _ = batch.torques(q3, dot, ddot)
    g, c, m = tau[:nodes], tau[nodes : 2 * nodes] - tau[:nodes], tau[2 * nodes :] - tau[:nodes]
    coeffs = np.concatenate([m, c, g], axis=1)  # (nodes, 3 n_act)
    interp = _barycentric_matrix(sn, s)
    coarse = _barycentric_matrix(sn[::2], s)

    def combine(values: np.ndarray) -> np.ndarray:
        k = d.size
        return values[:, :k] * s_ddot[:, None] + values[:, k : 2 * k] * (s_dot**2)[:, None] + values[:, 2 * k :]

    fine = combine(interp @ coeffs)
    error = float(np.abs(fine - combine(coarse @ coeffs[::2])).max())
    return fine, error
