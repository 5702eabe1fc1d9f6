"""Designs for the arm's modes: multi-mode, S-curve, Rayleigh damping, the robust minimax design."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmrobot import fem
from cmrobot.errors import ShapingError
from cmrobot.shaping import ei, residual_vibration, zv, zvd
from cmrobot.shaping.design import design_shaper, modal_damping_ratio, residual_at, robust_shaper, scurve_shaper


def test_multi_mode_design_is_the_product_of_its_modes():
    shaper = design_shaper("zv", [7.1, 11.2], [0.015, 0.012])
    f = np.linspace(2.0, 20.0, 37)
    for zeta in (0.015, 0.012):
        expected = residual_vibration(zv(7.1, damping_ratio=0.015), f, zeta) * residual_vibration(zv(11.2, damping_ratio=0.012), f, zeta)
        np.testing.assert_allclose(residual_vibration(shaper, f, zeta), expected, rtol=1e-10, atol=1e-13)
    assert shaper.kind == "ZV*ZV"
    assert design_shaper("ei", 5.0, 0.02).tolerable_vibration == 0.05


def test_modal_damping_ratio_is_rayleigh():
    damping = fem.RayleighDamping.from_ratios(5.0, 0.02, 60.0, 0.02)
    np.testing.assert_allclose(modal_damping_ratio(damping, [5.0, 60.0]), [0.02, 0.02], rtol=1e-12)
    np.testing.assert_allclose(modal_damping_ratio(damping, 17.0), damping.ratio_at_hz(17.0), rtol=1e-12)


def test_residual_at_matches_the_scalar_function():
    shaper = zvd(4.0, damping_ratio=0.03)
    f = np.array([3.0, 4.0, 5.5])
    z = np.array([0.01, 0.03, 0.05])
    expected = [residual_vibration(shaper, fi, zi) for fi, zi in zip(f, z)]
    np.testing.assert_allclose(residual_at(shaper, f, z), expected, rtol=1e-12, atol=1e-15)


def test_scurve_cancels_its_mode():
    dt = 1e-3
    shaper = scurve_shaper(5.0, dt_s=dt)
    # equal impulses every dt over one period: the phasors close a polygon, V = 0 undamped
    assert residual_vibration(shaper, shaper.design_frequency_hz, 0.0) < 1e-12
    assert shaper.duration_s == pytest.approx(0.2 - dt, abs=1e-12)
    assert abs(shaper.design_frequency_hz - 5.0) <= 5.0 * dt * 5.0  # period rounded to the step
    # the S-curve of one period is the box filter: V = |sin(pi r) / (pi r)| off the design (undamped,
    # the continuous window; the sampled one differs by O((omega dt)^2))
    r = np.array([0.5, 1.5, 2.5])
    box = np.abs(np.sin(np.pi * r) / (np.pi * r))
    np.testing.assert_allclose(residual_vibration(shaper, r * shaper.design_frequency_hz, 0.0), box, atol=5e-3)
    with pytest.raises(ShapingError, match="dt_s"):
        scurve_shaper(5.0, dt_s=0.2)
    with pytest.raises(ShapingError, match="frequency"):
        scurve_shaper(0.0, dt_s=1e-3)


def test_robust_minimax_beats_the_designs_of_its_length():
    rng = np.random.default_rng(3)
    f = rng.uniform(7.0, 10.5, 300)  # A's first in-plane mode over the workspace, empty and loaded
    zeta = 0.015
    longest = 1.0 / 7.0
    shaper = robust_shaper(f, zeta, n_impulses=4, max_duration_s=longest)
    worst = float(residual_at(shaper, f, zeta).max())
    assert shaper.tolerable_vibration == pytest.approx(worst, rel=1e-9)
    assert shaper.duration_s <= longest * (1 + 1e-9)
    assert np.all(shaper.amplitudes >= 0) and math.isclose(shaper.amplitudes.sum(), 1.0, rel_tol=1e-12)
    centre = math.sqrt(7.0 * 10.5)
    for other in (zvd(centre, damping_ratio=zeta), ei(centre, damping_ratio=zeta)):
        assert other.duration_s <= longest
        assert worst < float(residual_at(other, f, zeta).max())


def test_bad_designs():
    with pytest.raises(ShapingError, match="not one of"):
        design_shaper("zz", 4.0, 0.01)
    with pytest.raises(ShapingError, match=r"outside \[0, 1\)"):
        design_shaper("zv", 4.0, 1.0)
    with pytest.raises(ShapingError, match="finite and > 0"):
        design_shaper("zvd", float("nan"), 0.01)
    with pytest.raises(ShapingError, match=r"outside \(0, 1\)"):
        design_shaper("ei", 4.0, 0.01, tolerable_vibration=1.0)
    with pytest.raises(ShapingError, match="finite and > 0"):
        robust_shaper([4.0, -1.0], 0.01)
    with pytest.raises(ShapingError, match="n_impulses"):
        robust_shaper([4.0, 5.0], 0.01, n_impulses=9)
    with pytest.raises(ShapingError, match=r"outside \[0, 1\)"):
        robust_shaper([4.0, 5.0], 1.5)
