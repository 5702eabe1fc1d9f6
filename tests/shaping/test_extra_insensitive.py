"""EI, 2-hump and 3-hump EI: the undamped closed forms of Singhose et al. (1994, 1997) and
the defining constraints (humps equal to V, zeros between), for damped designs too."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cmrobot.shaping import ei, residual_vibration, sensitivity_curve, three_hump_ei, two_hump_ei

F_HZ = 2.5
#: The solver's constraints are met to 1e-10 (CONSTRAINT_TOLERANCE); checks of V use 1e-9.
SOLVER_TOL = 1e-9


def _undamped(kind: str, v: float) -> np.ndarray:
    if kind == "EI":
        return np.array([(1 + v) / 4, (1 - v) / 2, (1 + v) / 4])
    if kind == "EI2":
        x = (v ** 2 * (math.sqrt(1 - v ** 2) + 1)) ** (1 / 3)
        a1 = (3 * x ** 2 + 2 * x + 3 * v ** 2) / (16 * x)
        return np.array([a1, 0.5 - a1, 0.5 - a1, a1])
    a1 = (1 + 3 * v + 2 * math.sqrt(2 * v * (v + 1))) / 16
    a2 = (1 - v) / 4
    return np.array([a1, a2, 1 - 2 * (a1 + a2), a2, a1])


DESIGNS = {"EI": ei, "EI2": two_hump_ei, "EI3": three_hump_ei}


@pytest.mark.parametrize("kind", DESIGNS)
@pytest.mark.parametrize("v", [0.01, 0.05, 0.1, 0.2])
def test_undamped_designs_are_the_closed_forms(kind, v):
    shaper = DESIGNS[kind](F_HZ, tolerable_vibration=v)
    period_s = 1 / F_HZ
    # 1e-10: the solver's tolerance on its unknowns
    np.testing.assert_allclose(shaper.times_s, np.arange(shaper.n_impulses) * period_s / 2, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(shaper.amplitudes, _undamped(kind, v), rtol=1e-10, atol=1e-12)
    assert shaper.kind == kind and shaper.tolerable_vibration == v and shaper.is_positive


@pytest.mark.parametrize("offset", [-0.20, -0.05, 0.05, 0.20])
def test_undamped_off_design_against_the_closed_forms(offset):
    """V(r) at zeta = 0 from the symmetric sequences: EI |(1+V)/2 cos(pi r) + (1-V)/2|,
    EI2 |2A1 cos(3 pi r/2) + 2A2 cos(pi r/2)|, EI3 |2A1 cos(2 pi r) + 2A2 cos(pi r) + A3|."""
    r, v = 1 + offset, 0.05
    a2, a3 = _undamped("EI2", v), _undamped("EI3", v)
    expected = {
        "EI": abs((1 + v) / 2 * math.cos(math.pi * r) + (1 - v) / 2),
        "EI2": abs(2 * a2[0] * math.cos(1.5 * math.pi * r) + 2 * a2[1] * math.cos(0.5 * math.pi * r)),
        "EI3": abs(2 * a3[0] * math.cos(2 * math.pi * r) + 2 * a3[1] * math.cos(math.pi * r) + a3[2]),
    }
    for kind, design in DESIGNS.items():
        # 1e-9: the design's amplitudes and times are the solver's (1e-10)
        np.testing.assert_allclose(residual_vibration(design(F_HZ), r * F_HZ), expected[kind], atol=SOLVER_TOL)


def _extrema(shaper, zeta):
    """Local minima and maxima of V on a fine grid of ratios, refined by a parabola."""
    r = np.linspace(0.3, 1.9, 16001)
    v = residual_vibration(shaper, r * shaper.design_frequency_hz, zeta)
    i = np.arange(1, r.size - 1)
    minima = i[(v[i] < v[i - 1]) & (v[i] <= v[i + 1])]
    maxima = i[(v[i] > v[i - 1]) & (v[i] >= v[i + 1])]
    return r, v, minima, maxima


@pytest.mark.parametrize(("kind", "zeta"), [(k, z) for k in DESIGNS for z in (0.0, 0.03, 0.1, 0.2)]
                         + [("EI", 0.3), ("EI", 0.45), ("EI2", 0.3)])
def test_humps_touch_v_and_zeros_between(kind, zeta):
    v_tol = 0.05
    shaper = DESIGNS[kind](F_HZ, damping_ratio=zeta, tolerable_vibration=v_tol)
    at_design = residual_vibration(shaper, F_HZ, zeta)
    if kind == "EI2":
        assert at_design < SOLVER_TOL  # the 2-hump EI's zero is at the design frequency
    else:
        np.testing.assert_allclose(at_design, v_tol, atol=SOLVER_TOL)  # EI, EI3: a hump there
    r, v, minima, maxima = _extrema(shaper, zeta)
    n_humps = {"EI": 1, "EI2": 2, "EI3": 3}[kind]
    near = maxima[np.argsort(np.abs(r[maxima] - 1))][:n_humps]
    # the humps equal V_tol: 1e-7 covers the grid's step (V is flat to second order there)
    np.testing.assert_allclose(v[near], v_tol, atol=1e-7)
    zeros = minima[(r[minima] > r[near].min() - 0.5) & (r[minima] < r[near].max() + 0.5)]
    lo, hi = r[near].min(), r[near].max()
    inner_zeros = [m for m in zeros if lo < r[m] < hi]
    outer_low = [m for m in zeros if r[m] < lo]
    assert len(inner_zeros) == n_humps - 1 and outer_low, (r[zeros], r[near])
    # the zeros are zeros: the grid's step (1e-4 in r) leaves at most ~1e-4 * |dV/dr|
    assert np.max(v[inner_zeros + [outer_low[-1]]]) < 2e-3
    # inside the band the humps are the maxima: V <= V_tol everywhere between the outer zeros
    curve = sensitivity_curve(shaper, ratios=r, tolerance=v_tol)
    band = (r > curve.band_low_ratio) & (r < curve.band_high_ratio)
    assert np.max(v[band]) <= v_tol * (1 + 1e-6)
    assert curve.band_low_ratio < r[near].min() and (curve.band_clipped or curve.band_high_ratio > r[near].max())


def test_ei_insensitivity_at_five_percent():
    """At zeta = 0 the EI band (V <= 5 %) is where (1+V)/2 cos(pi r) + (1-V)/2 <= V:
    cos(pi r) >= (3V - 1)/(1 + V), the issue's +-20 %."""
    v = 0.05
    half = 1 - math.acos((3 * v - 1) / (1 + v)) / math.pi
    curve = sensitivity_curve(ei(F_HZ, tolerable_vibration=v), tolerance=v)
    # 1e-8: the solver's 1e-10 on the design, amplified by the slope of V at the band edge
    np.testing.assert_allclose([curve.band_low_ratio, curve.band_high_ratio], [1 - half, 1 + half], atol=1e-8)
    np.testing.assert_allclose(half, 0.20, atol=0.001)  # 0.1997: the figure


def test_hump_count_widens_the_band():
    widths = [sensitivity_curve(d(F_HZ)).insensitivity for d in (ei, two_hump_ei, three_hump_ei)]
    # Singhose et al. 1997, Fig. 6 (V = 5 %): about 0.40, 0.72, 0.96
    np.testing.assert_allclose(widths, [0.40, 0.72, 0.96], atol=0.01)


def test_damped_ei_against_the_published_curve_fit():
    """Singhose's curve fit of the damped EI's first amplitude (accurate to ~1e-3 for
    V <= 0.15, zeta <= 0.3): A1 = 0.24968 + 0.24961 V + 0.80008 z + 1.23328 V z
    + 0.49599 z^2 + 3.17316 V z^2."""
    for v, z in [(0.05, 0.05), (0.05, 0.15), (0.1, 0.1)]:
        fit = 0.24968 + 0.24961 * v + 0.80008 * z + 1.23328 * v * z + 0.49599 * z * z + 3.17316 * v * z * z
        np.testing.assert_allclose(ei(F_HZ, damping_ratio=z, tolerable_vibration=v).amplitudes[0], fit, atol=2e-3)


#: Damping below which each design exists for V_tol <= 0.1 (the branch ends where damping
#: lifts the outer minima of V above zero: EI3 at zeta ~0.20, EI2 ~0.29, EI ~0.55 for V = 0.1).
ZETA_CAP = {"EI": 0.3, "EI2": 0.28, "EI3": 0.19}


@settings(max_examples=25, deadline=None)
@given(u=st.floats(0.0, 1.0, exclude_max=True), f_hz=st.floats(0.05, 200.0), v=st.floats(0.02, 0.1))
def test_constraints_hold_for_random_designs(u, f_hz, v):
    for kind, design in DESIGNS.items():
        zeta = u * ZETA_CAP[kind]
        shaper = design(f_hz, damping_ratio=zeta, tolerable_vibration=v)
        np.testing.assert_allclose(shaper.amplitudes.sum(), 1.0, rtol=1e-14)
        assert shaper.is_positive and np.all(np.diff(shaper.times_s) > 0)
        at_design = residual_vibration(shaper, f_hz, zeta)
        np.testing.assert_allclose(at_design, 0.0 if design is two_hump_ei else v, atol=SOLVER_TOL)
        # a hump at the design frequency: V below V_tol just beside it (second order)
        if design is not two_hump_ei:
            assert np.all(residual_vibration(shaper, f_hz * np.array([0.99, 1.01]), zeta) <= v + SOLVER_TOL)


def test_beyond_the_branch_is_an_error():
    from cmrobot.errors import ShapingError

    with pytest.raises(ShapingError, match=r"damping_ratio = 0\.3\b.*zvd"):
        three_hump_ei(F_HZ, damping_ratio=0.3)


@pytest.mark.parametrize("kind", DESIGNS)
def test_the_analytic_jacobian_is_the_derivative(kind):
    from cmrobot.shaping.extra_insensitive import _equations, _initial_guess, _jacobian

    x = _initial_guess(kind, 0.07, 0.05) + 1e-3   # off the solution: every term non-zero
    h = 1e-7
    numeric = np.column_stack([(_equations(x + h * e, kind, 0.07, 0.05) - _equations(x - h * e, kind, 0.07, 0.05)) / (2 * h)
                               for e in np.eye(x.size)])
    # central differences with h = 1e-7: truncation ~h^2, round-off ~1e-16 / h = 1e-9
    np.testing.assert_allclose(_jacobian(x, kind, 0.07, 0.05), numeric, atol=1e-7)


@pytest.mark.parametrize("kind", DESIGNS)
def test_designs_follow_one_branch_in_damping(kind):
    """No jump to another solution of the constraints as zeta grows (continuation)."""
    cap = {"EI": 0.55, "EI2": 0.35, "EI3": 0.25}[kind]
    zetas = np.arange(0.0, cap, 0.005)
    shapers = [DESIGNS[kind](1.0, damping_ratio=float(z)) for z in zetas]
    times = np.array([s.times_s for s in shapers])
    amplitudes = np.array([s.amplitudes for s in shapers])
    # a step of 0.005 in zeta moves an impulse by < 0.05 design periods (branch jumps seen
    # without continuation moved them by 0.1-0.15) and an amplitude by < 0.02
    assert np.abs(np.diff(times, axis=0)).max() < 0.05
    assert np.abs(np.diff(amplitudes, axis=0)).max() < 0.02
