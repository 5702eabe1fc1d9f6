"""ZV, ZVD, ZVDD against the closed forms of Singer & Seering (1990)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cmrobot.shaping import residual_vibration, sensitivity_curve, zv, zvd, zvdd

FREQUENCY_HZ = 3.7


def _k_and_half_period(f_hz: float, zeta: float) -> tuple[float, float]:
    root = math.sqrt(1 - zeta ** 2)
    return math.exp(-zeta * math.pi / root), 1 / (2 * f_hz * root)


@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.1, 0.3, 0.7])
def test_impulse_sequences_match_the_closed_forms(zeta):
    k, half = _k_and_half_period(FREQUENCY_HZ, zeta)
    # closed forms written out term by term; 1e-12: round-off of a few products
    expected = {
        zv: ([0, half], [1 / (1 + k), k / (1 + k)]),
        zvd: ([0, half, 2 * half], [1 / (1 + k) ** 2, 2 * k / (1 + k) ** 2, k * k / (1 + k) ** 2]),
        zvdd: ([0, half, 2 * half, 3 * half], [1 / (1 + k) ** 3, 3 * k / (1 + k) ** 3, 3 * k * k / (1 + k) ** 3, k ** 3 / (1 + k) ** 3]),
    }
    for design, (times, amplitudes) in expected.items():
        shaper = design(FREQUENCY_HZ, damping_ratio=zeta)
        np.testing.assert_allclose(shaper.times_s, times, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(shaper.amplitudes, amplitudes, rtol=1e-12, atol=1e-15)
        assert shaper.is_positive and shaper.kind == design.__name__.upper()
        assert shaper.design_frequency_hz == FREQUENCY_HZ and shaper.damping_ratio == zeta
        assert shaper.tolerable_vibration is None
        np.testing.assert_allclose(shaper.duration_s, times[-1], rtol=1e-15)


@pytest.mark.parametrize("design", [zv, zvd, zvdd])
@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2, 0.5])
def test_no_residual_at_the_design_point(design, zeta):
    shaper = design(FREQUENCY_HZ, damping_ratio=zeta)
    # 1e-12: the exact cancellation leaves round-off of O(1) terms
    assert residual_vibration(shaper, FREQUENCY_HZ, zeta) < 1e-12


@pytest.mark.parametrize("offset", [-0.20, -0.05, 0.05, 0.20])
def test_undamped_off_design_against_cos_powers(offset):
    r = 1 + offset
    for order, design in enumerate((zv, zvd, zvdd), start=1):
        # V = |cos(pi r / 2)|^n at zeta = 0 (ZVD = ZV * ZV, ZVDD = ZV * ZV * ZV); 1e-13: round-off
        np.testing.assert_allclose(residual_vibration(design(FREQUENCY_HZ), r * FREQUENCY_HZ, 0.0),
                                   abs(math.cos(math.pi * r / 2)) ** order, rtol=1e-12, atol=1e-13)


def _damped_zv_closed_form(r: float, design_zeta: float, plant_zeta: float) -> float:
    """|A1 a + A2 exp(j phi)|: a = exp(-zeta_p omega t2), phi = omega_d,p t2 (ZV, two impulses)."""
    k, half = _k_and_half_period(1.0, design_zeta)
    omega = 2 * math.pi * r
    a = math.exp(-plant_zeta * omega * half)
    phi = omega * math.sqrt(1 - plant_zeta ** 2) * half
    return math.sqrt(a * a + 2 * k * a * math.cos(phi) + k * k) / (1 + k)


@pytest.mark.parametrize("offset", [-0.20, -0.05, 0.0, 0.05, 0.20])
@pytest.mark.parametrize(("design_zeta", "plant_zeta"), [(0.05, 0.05), (0.1, 0.1), (0.1, 0.02), (0.0, 0.15)])
def test_damped_off_design_against_the_closed_form(offset, design_zeta, plant_zeta):
    r = 1 + offset
    expected = _damped_zv_closed_form(r, design_zeta, plant_zeta)
    # 1e-12 relative (+1e-14 absolute for the zero): round-off; ZVD, ZVDD are its powers
    for order, design in enumerate((zv, zvd, zvdd), start=1):
        got = residual_vibration(design(2.0, damping_ratio=design_zeta), 2.0 * r, plant_zeta)
        np.testing.assert_allclose(got, expected ** order, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(("design", "half_width"), [
    (zv, 1 - 2 * math.acos(0.05) / math.pi),             # |cos(pi r/2)| = 0.05: the issue's +-3.2 %
    (zvd, 1 - 2 * math.acos(math.sqrt(0.05)) / math.pi),  # cos^2 = 0.05: +-14 %
    (zvdd, 1 - 2 * math.acos(0.05 ** (1 / 3)) / math.pi),
])
def test_insensitivity_at_five_percent(design, half_width):
    curve = sensitivity_curve(design(FREQUENCY_HZ), tolerance=0.05)
    # band edges by root-finding to 1e-13; 1e-10 covers it
    np.testing.assert_allclose([curve.band_low_ratio, curve.band_high_ratio], [1 - half_width, 1 + half_width], rtol=1e-10)
    np.testing.assert_allclose(curve.insensitivity, 2 * half_width, rtol=1e-9)
    assert not curve.band_clipped


def test_quoted_insensitivities():
    """The issue's figures: ZV +-3.2 %, ZVD +-14 % (5 % residual, zeta = 0), to their printed digits."""
    half = {d.__name__: sensitivity_curve(d(1.0)).insensitivity / 2 for d in (zv, zvd)}
    np.testing.assert_allclose(half["zv"], 0.032, atol=0.0005)   # 0.0318
    np.testing.assert_allclose(half["zvd"], 0.14, atol=0.005)    # 0.1436


@settings(max_examples=60, deadline=None)
@given(zeta=st.floats(0.0, 0.3, exclude_max=True), f_hz=st.floats(0.05, 200.0))
def test_properties(zeta, f_hz):
    for design in (zv, zvd, zvdd):
        shaper = design(f_hz, damping_ratio=zeta)
        np.testing.assert_allclose(shaper.amplitudes.sum(), 1.0, rtol=1e-14)
        assert shaper.is_positive
        assert residual_vibration(shaper, f_hz, zeta) < 1e-12  # exact zero up to round-off
        # the duration is (order / 2) damped periods
        np.testing.assert_allclose(shaper.duration_s, (shaper.n_impulses - 1) / (2 * f_hz * math.sqrt(1 - zeta ** 2)), rtol=1e-13)
