"""An independent check of V(omega, zeta): a damped oscillator x'' + 2 zeta w x' + w^2 x =
w^2 u(t) driven by the shaped step u = sum A_i H(t - t_i), integrated exactly (the state
propagated by the matrix exponential over each interval of constant u)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from cmrobot.shaping import ei, impulse_sequence, multi_mode, residual_vibration, three_hump_ei, two_hump_ei, zv, zvd, zvdd


def _residual_amplitude(times_s, amplitudes, f_hz: float, zeta: float, after_s: float) -> float:
    """Envelope R e^{-zeta w t} of x - 1 at ``after_s`` past the last step, from the exact state."""
    w = 2 * math.pi * f_hz
    a = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    state, level = np.zeros(2), 0.0
    ends = list(times_s[1:]) + [times_s[-1] + after_s]
    for start, end, step in zip(times_s, ends, amplitudes):
        level += step
        state = expm(a * (end - start)) @ (state - [level, 0.0]) + [level, 0.0]
    y, v = state[0] - level, state[1]
    wd = w * math.sqrt(1 - zeta * zeta)
    return math.hypot(y, (v + zeta * w * y) / wd)


def _simulated_ratio(shaper, f_hz, zeta, after_s=0.37):
    shaped = _residual_amplitude(shaper.times_s, shaper.amplitudes, f_hz, zeta, after_s)
    unshaped = _residual_amplitude(np.array([0.0]), np.array([1.0]), f_hz, zeta, after_s)
    return shaped / unshaped


DESIGNS = [zv, zvd, zvdd, ei, two_hump_ei, three_hump_ei]


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("ratio", [0.8, 0.95, 1.0, 1.05, 1.2, 1.7])
def test_simulated_residual_is_v(design, ratio):
    shaper = design(4.0, damping_ratio=0.04)
    plant_zeta = 0.06  # not the design damping: V(omega, zeta) is for any plant
    # 1e-6 of the unshaped amplitude: the bar (the exact integration reaches ~1e-13)
    np.testing.assert_allclose(_simulated_ratio(shaper, 4.0 * ratio, plant_zeta),
                               residual_vibration(shaper, 4.0 * ratio, plant_zeta), atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(zeta=st.floats(0.0, 0.3, exclude_max=True), plant_zeta=st.floats(0.0, 0.3, exclude_max=True),
       f_hz=st.floats(0.2, 50.0), ratio=st.floats(0.5, 1.5), which=st.sampled_from([zv, zvd, zvdd, ei]))
def test_simulated_residual_is_v_everywhere(zeta, plant_zeta, f_hz, ratio, which):
    shaper = which(f_hz, damping_ratio=zeta)
    np.testing.assert_allclose(_simulated_ratio(shaper, f_hz * ratio, plant_zeta, after_s=0.5 / f_hz),
                               residual_vibration(shaper, f_hz * ratio, plant_zeta), atol=1e-6)


def test_the_ratio_does_not_depend_on_when_it_is_measured():
    shaper = zv(3.0, damping_ratio=0.1)
    ratios = [_simulated_ratio(shaper, 3.3, 0.1, after_s=t) for t in (0.0, 0.21, 1.3)]
    np.testing.assert_allclose(ratios, residual_vibration(shaper, 3.3, 0.1), rtol=1e-9)  # exact up to expm round-off


def test_multi_mode_cancels_both_modes():
    first, second = zv(2.0, damping_ratio=0.02), zvd(7.3, damping_ratio=0.05)
    shaper = multi_mode(first, second)
    assert shaper.kind == "ZV*ZVD" and shaper.frequencies_hz == (2.0, 7.3)
    np.testing.assert_allclose(shaper.duration_s, first.duration_s + second.duration_s, rtol=1e-15)
    for f_hz, zeta in [(2.0, 0.02), (7.3, 0.05)]:
        assert residual_vibration(shaper, f_hz, zeta) < 1e-12                  # the closed form
        assert _simulated_ratio(shaper, f_hz, zeta) < 1e-9                     # the oscillator
    # elsewhere the residual is the product of the components' (exactly, up to round-off)
    f = np.linspace(0.5, 12.0, 50)
    np.testing.assert_allclose(residual_vibration(shaper, f, 0.03),
                               residual_vibration(first, f, 0.03) * residual_vibration(second, f, 0.03), rtol=1e-10, atol=1e-15)


def test_convolution_merges_coincident_impulses():
    # ZV * ZV at one frequency is ZVD: the two middle impulses coincide
    merged = zv(5.0, damping_ratio=0.1).convolve(zv(5.0, damping_ratio=0.1))
    reference = zvd(5.0, damping_ratio=0.1)
    assert merged.n_impulses == 3
    np.testing.assert_allclose(merged.times_s, reference.times_s, rtol=1e-12)
    np.testing.assert_allclose(merged.amplitudes, reference.amplitudes, rtol=1e-12)


def test_custom_sequence():
    shaper = impulse_sequence([0.1, 0.2, 0.35], [0.3, 0.5, 0.2])
    assert shaper.kind == "custom" and shaper.designs == ()
    np.testing.assert_allclose(shaper.times_s, [0.0, 0.1, 0.25], atol=1e-15)  # shifted to start at 0
    np.testing.assert_allclose(_simulated_ratio(shaper, 3.1, 0.02), residual_vibration(shaper, 3.1, 0.02), atol=1e-6)
