"""The fit's optimiser on problems with known answers."""

from __future__ import annotations

import numpy as np

from cmrobot.inertia.broyden_lm import broyden_lm, dead_zone_residual


def counted(function):
    calls = []

    def fun_many(points):
        calls.append(len(points))
        return np.array([function(u) for u in points])

    return fun_many, calls


def test_linear_problem_in_one_jacobian_and_one_step():
    """For linear residuals the forward-difference Jacobian is exact (to round-off), so one
    damped Gauss-Newton step lands within 1e-9 (the damping 1e-3 shortens it by ~1e-3 of
    the first step, then Broyden keeps the exact Jacobian and the next steps finish)."""
    rng = np.random.default_rng(1)
    a = rng.normal(size=(8, 5))
    u_star = rng.uniform(0.2, 0.8, 5)
    fun_many, calls = counted(lambda u: a @ (u - u_star))
    u0 = np.full(5, 0.5)
    result = broyden_lm(fun_many, u0, a @ (u0 - u_star), dead_zone=0.0, stop=1e-9, max_evaluations=40)
    assert result.converged and result.jacobians == 1
    np.testing.assert_allclose(result.u, u_star, atol=1e-8)
    assert sum(calls) == result.evaluations <= 5 + 6


def test_bounds_hold_and_the_constrained_optimum_is_found():
    """Target outside the box: the answer is its projection (a separable problem)."""
    target = np.array([1.4, -0.3, 0.6])
    fun_many, _ = counted(lambda u: u - target)
    u0 = np.full(3, 0.5)
    result = broyden_lm(fun_many, u0, u0 - target, dead_zone=0.0, stop=1e-12, max_evaluations=60)
    assert not result.converged  # |e| cannot vanish: the budget ends it
    assert np.all(result.u >= 0.0) and np.all(result.u <= 1.0)
    np.testing.assert_allclose(result.u, [1.0, 0.0, 0.6], atol=1e-6)


def test_rosenbrock_residuals_converge():
    """The classic curved valley, minimum at (1, 1) in (x, y) = 2u: a nonlinear check."""
    def e(u):
        x, y = 2.0 * u
        return np.array([10.0 * (y - x * x), 1.0 - x])

    fun_many, _ = counted(e)
    u0 = np.array([0.1, 0.6])
    result = broyden_lm(fun_many, u0, e(u0), dead_zone=0.0, stop=1e-8, max_evaluations=400)
    assert result.converged
    np.testing.assert_allclose(2.0 * result.u, [1.0, 1.0], atol=1e-7)


def test_dead_zone_costs_nothing_and_a_start_inside_stops_at_once():
    # round-off of the subtraction only (0.9 - 0.85 is not exactly 0.05 in binary)
    np.testing.assert_allclose(dead_zone_residual([0.5, -0.9, 1.2, -2.0], 0.85), [0.0, -0.05, 0.35, -1.15], rtol=0, atol=1e-15)
    fun_many, calls = counted(lambda u: np.array([0.3, -0.6]))
    result = broyden_lm(fun_many, np.array([0.5]), np.array([0.3, -0.6]), dead_zone=0.85, stop=0.9, max_evaluations=10)
    assert result.converged and result.evaluations == 0 and calls == [] and result.cost == 0.0


def test_budget_is_never_exceeded():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(6, 4))
    fun_many, calls = counted(lambda u: np.tanh(a @ u) + 2.0)  # |e| > 1 everywhere: never converges
    u0 = np.full(4, 0.5)
    for budget in (5, 6, 17, 50):
        calls.clear()
        result = broyden_lm(fun_many, u0, fun_many(u0[None])[0], dead_zone=0.0, stop=0.5, max_evaluations=budget)
        assert not result.converged and sum(calls) - 1 == result.evaluations <= budget
