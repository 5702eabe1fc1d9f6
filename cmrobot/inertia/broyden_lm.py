"""Bounded Levenberg-Marquardt with Broyden updates, for residuals that are costly to evaluate.

Minimises ``0.5 sum rho(e_i(u))^2`` over the unit box ``0 <= u <= 1``, where ``e(u)`` is a
smooth residual vector and ``rho(e) = sign(e) max(|e| - dead_zone, 0)`` (a residual costs
nothing inside the dead zone; ``dead_zone = 0`` is plain least squares). The Jacobian of
``e`` is taken by forward differences -- all its columns in one call of ``fun_many``, so
that they can run in parallel -- and then kept up to date by Broyden's rank-one secant
update after every step, which costs one evaluation instead of ``n + 1``. It is
recomputed when steps keep failing or after ``refresh_every`` updates. Each step solves
the damped linearised problem within the box with :func:`scipy.optimize.lsq_linear`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["LMResult", "broyden_lm", "dead_zone_residual"]


def dead_zone_residual(e: np.ndarray, dead_zone: float) -> np.ndarray:
    """``sign(e) max(|e| - dead_zone, 0)``: zero inside the dead zone."""
    e = np.asarray(e, dtype=float)
    return np.sign(e) * np.maximum(np.abs(e) - dead_zone, 0.0)


@dataclass(frozen=True)
class LMResult:
    """Outcome of :func:`broyden_lm`.

    Attributes:
        u: Best point found (unit box).
        e: Its residual vector (before the dead zone).
        cost: ``0.5 sum rho(e)^2`` there.
        evaluations: Residual vectors evaluated (the start's not counted).
        jacobians: Finite-difference Jacobians taken.
        converged: Whether ``max |e| <= stop`` was reached.
    """

    u: np.ndarray
    e: np.ndarray
    cost: float
    evaluations: int
    jacobians: int
    converged: bool


def broyden_lm(
    fun_many: Callable[[np.ndarray], np.ndarray],
    u0: np.ndarray,
    e0: np.ndarray,
    *,
    dead_zone: float,
    stop: float,
    max_evaluations: int,
    step: float = 1e-3,
    refresh_every: int = 12,
) -> LMResult:
    """Refine ``u0`` (whose residual ``e0`` is known) until ``max |e| <= stop`` or the budget ends.

    Args:
        fun_many: Residual vectors of the rows of a (k, n) array of points, as (k, m).
        u0: Start in the unit box, shape (n,).
        e0: Its residual vector, shape (m,).
        dead_zone: Residuals within it cost nothing.
        stop: Success when every |e_i| <= stop (>= dead_zone).
        max_evaluations: Budget of residual vectors (>= n + 1: one Jacobian and a step).
        step: Forward-difference step in the unit box (backward at the upper bound).
        refresh_every: Broyden updates before the Jacobian is taken afresh.
    """
    from scipy.optimize import lsq_linear  # here, not at import: scipy.optimize costs ~0.2-0.5 s to import

    u, e = np.array(u0, dtype=float), np.array(e0, dtype=float)
    n = u.size
    count = {"evaluations": 0, "jacobians": 0}

    def evaluate(points: np.ndarray) -> np.ndarray:
        count["evaluations"] += len(points)
        return np.asarray(fun_many(points), dtype=float)

    def jacobian(u: np.ndarray, e: np.ndarray) -> np.ndarray:
        count["jacobians"] += 1
        h = np.where(u + step <= 1.0, step, -step)
        return ((evaluate(u[None, :] + np.diag(h)) - e[None, :]) / h[:, None]).T

    def cost(e: np.ndarray) -> float:
        r = dead_zone_residual(e, dead_zone)
        return 0.5 * float(r @ r)

    c = cost(e)
    damping, failures, updates = 1e-3, 0, 0
    jac = None
    while np.abs(e).max() > stop and count["evaluations"] + (n if jac is None else 1) <= max_evaluations:
        if jac is None:
            jac, failures, updates = jacobian(u, e), 0, 0
            continue
        active = np.abs(e) > dead_zone  # rows that cost something: their linearised residual
        a = jac * active[:, None]
        r = dead_zone_residual(e, dead_zone)
        du = lsq_linear(np.vstack([a, np.sqrt(damping) * np.eye(n)]), np.concatenate([-r, np.zeros(n)]),
                        bounds=(-u, 1.0 - u)).x
        if float(du @ du) < 1e-24:  # no move left in this model: take the Jacobian afresh
            jac = None
            continue
        e_new = evaluate((u + du)[None, :])[0]
        jac = jac + np.outer(e_new - e - jac @ du, du) / float(du @ du)  # Broyden's secant update
        updates += 1
        c_new = cost(e_new)
        predicted = 0.5 * float(np.sum((r + a @ du) ** 2))
        if c_new < c:
            if c - c_new > 0.5 * (c - predicted):  # the linear model was good: trust it more
                damping = max(damping / 3.0, 1e-9)
            u, e, c, failures = u + du, e_new, c_new, 0
        else:
            damping, failures = damping * 4.0, failures + 1
        if failures >= 3 or updates >= refresh_every:
            jac = None
    return LMResult(u, e, c, count["evaluations"], count["jacobians"], bool(np.abs(e).max() <= stop))
