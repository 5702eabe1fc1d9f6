"""The one settling rule (fem.settling_time) and its use by fem.residual_vibration.

A response settles at the time after which |x| stays within the tolerance for the rest of
the record, and only if the record runs min_periods_after (default 2) dominant periods
past that time. The signals here are exact closed forms, so every expected value is
computed independently of the function under test (closed form or root finding on the
analytic signal), never by the same call.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from cmrobot import fem


def decaying_sine(zeta: float, f_hz: float, t_end_s: float, dt_s: float = 1e-4):
    """x = e^{-zeta w t} sin(w_d t) sampled on [0, t_end_s]; returns (t, x, sigma, w_d)."""
    w = 2 * math.pi * f_hz
    sigma, wd = zeta * w, w * math.sqrt(1 - zeta * zeta)
    t = np.arange(round(t_end_s / dt_s) + 1) * dt_s
    return t, np.exp(-sigma * t) * np.sin(wd * t), sigma, wd


def analytic_settling_time(sigma: float, wd: float, tol: float) -> float:
    """Last time |e^{-sigma t} sin(w_d t)| = tol, by root finding on the analytic signal.

    |x| peaks at t_k = (atan(w_d/sigma) + k pi)/w_d with |x(t_k)| = e^{-sigma t_k} sin(atan(w_d/sigma));
    the last crossing lies between the last peak above tol and the zero after it."""
    phase = math.atan2(wd, sigma)
    k = math.floor((math.log(math.sin(phase) / tol) / sigma * wd - phase) / math.pi)  # last peak with |x| >= tol
    t_peak = (phase + k * math.pi) / wd
    t_zero = (k + 1) * math.pi / wd
    assert math.exp(-sigma * t_peak) * math.sin(phase) > tol > math.exp(-sigma * (t_peak + math.pi / wd)) * math.sin(phase)
    return brentq(lambda t: abs(math.exp(-sigma * t) * math.sin(wd * t)) - tol, t_peak, t_zero, xtol=1e-15, rtol=1e-15)


def test_lightly_damped_10hz_decay_in_a_2s_record_is_not_settled():
    # zeta = 0.5 %, 10 Hz: the envelope at 2 s is e^{-0.005 * 2 pi 10 * 2} = 53 % of the start, far
    # above a 5 % tolerance. The record ends at a zero crossing (2 s = 20 periods), so its last
    # sample is below the tolerance: the old "last sample" rule called it settled at ~1.99 s.
    t, x, sigma, wd = decaying_sine(0.005, 10.0, 2.0)
    assert abs(x[-1]) < 0.05 * np.abs(x).max()  # the trap: the last sample is inside the tolerance
    s = fem.settling_time(t, x, tolerance_ratio=0.05, period_s=2 * math.pi / wd)
    assert not s.settled and math.isnan(s.settling_time_s)
    assert s.record_end_s == t[-1] and s.record_start_s == 0.0
    # the residual is the envelope over the last period, between e^{-sigma t_end} and e^{-sigma (t_end - T)};
    # |x|'s peak is below the envelope by 1 - w_d/w = 1.3e-5 and a sample below the peak by (w dt/2)^2/2 = 5e-6: 5e-5 covers both
    T = 2 * math.pi / wd
    assert math.exp(-sigma * 2.0) * (1 - 5e-5) <= s.residual_amplitude_m <= math.exp(-sigma * (2.0 - T))
    assert s.time_within_s < 0.25 * T  # the last excursion above 5 % of the peak is within a quarter period of the end
    r = fem.residual_vibration(t, x)
    assert not r.settled and math.isnan(r.attenuation_time_s)
    assert_allclose(r.residual_amplitude_m, s.residual_amplitude_m, rtol=0.02)  # FFT period within one bin (0.6 %) of the exact one: the max moves far less


def test_exact_decaying_sine_settles_at_its_analytic_time():
    zeta, f, dt = 0.02, 10.0, 1e-4
    t, x, sigma, wd = decaying_sine(zeta, f, 4.0, dt)
    tol = 0.05 * 0.8  # absolute: 4 % of the initial envelope, independent of the sampled peak
    expected = analytic_settling_time(sigma, wd, tol)
    assert expected < 4.0 - 2 * 2 * math.pi / wd  # the record runs two periods past it
    s = fem.settling_time(t, x, tolerance_m=tol, period_s=2 * math.pi / wd)
    assert s.settled and s.tolerance_kind == "absolute" and s.tolerance_m == tol
    # the rule is stated on samples: the crossing lies between the last sample outside the
    # tolerance and the next one, so the settling time is exact to one sample (dt)
    assert_allclose(s.settling_time_s, expected, atol=dt, rtol=0)
    assert s.last_exceedance_s == s.settling_time_s
    # the same time through residual_vibration (window from t = 0, the FFT's period for the margin)
    r = fem.residual_vibration(t, x, threshold_m=tol)
    assert r.settled
    assert_allclose(r.attenuation_time_s, expected, atol=dt, rtol=0)  # one sample, as above
    # every sample after the settling time is inside the tolerance, and one just before is not
    after = t > s.settling_time_s
    assert np.abs(x[after]).max() <= tol and np.abs(x[np.flatnonzero(after)[0] - 1]) > tol


def test_a_response_near_zero_at_the_end_but_still_large_is_not_settled():
    # an undamped 10 Hz sine over exactly 10 periods: its last samples are within 6e-3 of zero,
    # inside a 5 % tolerance, though the oscillation still has its full amplitude 1
    t = np.arange(10_001) * 1e-4
    x = np.sin(2 * math.pi * 10.0 * t)
    assert np.abs(x[-5:]).max() < 0.05
    s = fem.settling_time(t, x, tolerance_ratio=0.05, period_s=0.1)
    assert not s.settled and math.isnan(s.settling_time_s)
    assert_allclose(s.residual_amplitude_m, 1.0, rtol=1e-5)  # a sampled sine's peak: within (w dt/2)^2/2 = 5e-6
    r = fem.residual_vibration(t, x)
    assert not r.settled and math.isnan(r.attenuation_time_s)


def test_the_record_must_run_the_required_periods_past_the_settling_time():
    zeta, f, dt = 0.05, 10.0, 1e-4
    t, x, sigma, wd = decaying_sine(zeta, f, 3.0, dt)
    T, tol = 2 * math.pi / wd, 0.05
    settle = analytic_settling_time(sigma, wd, tol)
    short = t <= settle + 1.5 * T  # 1.5 periods past the settling time
    s2 = fem.settling_time(t[short], x[short], tolerance_m=tol, period_s=T)
    assert not s2.settled and math.isnan(s2.settling_time_s)
    assert_allclose(s2.last_exceedance_s, settle, atol=dt, rtol=0)  # found, one sample, but too close to the end
    assert_allclose(s2.time_within_s, 1.5 * T, atol=dt, rtol=0)  # the record ends at the last sample <= settle + 1.5 T: one sample
    assert s2.required_within_s == 2 * T
    s1 = fem.settling_time(t[short], x[short], tolerance_m=tol, period_s=T, min_periods_after=1)
    assert s1.settled
    assert_allclose(s1.settling_time_s, settle, atol=dt, rtol=0)  # one sample
    assert "not settled within the record" in s2.describe() and "settled after" in s1.describe()


def test_zero_response_and_times_from_the_first_sample():
    t = 5.0 + np.arange(100) * 1e-3  # a window that does not start at 0
    s = fem.settling_time(t, np.zeros(100), tolerance_ratio=0.05, period_s=math.nan)
    assert s.settled and s.settling_time_s == 0.0 and s.residual_amplitude_m == 0.0
    r = fem.residual_vibration(t, np.zeros(100), start_s=5.0)
    assert r.settled and r.attenuation_time_s == 0.0


def test_settling_input_validation():
    t = np.linspace(0.0, 1.0, 101)
    x = np.sin(20 * t)
    with pytest.raises(fem.FEMInputError, match="exactly one"):
        fem.settling_time(t, x, period_s=0.3)
    with pytest.raises(fem.FEMInputError, match="exactly one"):
        fem.settling_time(t, x, tolerance_m=0.1, tolerance_ratio=0.05, period_s=0.3)
    with pytest.raises(fem.FEMInputError, match="1.5"):
        fem.settling_time(t, x, tolerance_ratio=1.5, period_s=0.3)
    with pytest.raises(fem.FEMInputError, match="-0.1"):
        fem.settling_time(t, x, tolerance_m=-0.1, period_s=0.3)
    with pytest.raises(fem.FEMInputError, match="NaN"):
        fem.settling_time(t, x, tolerance_m=0.1, period_s=math.nan)
    with pytest.raises(fem.FEMInputError, match="-2"):
        fem.settling_time(t, x, tolerance_m=0.1, period_s=-2.0)
    with pytest.raises(fem.FEMInputError, match="0.5"):
        fem.settling_time(t, x, tolerance_m=0.1, period_s=0.3, min_periods_after=0.5)
    with pytest.raises(fem.FEMInputError, match="increasing"):
        fem.settling_time(t[::-1], x, tolerance_m=0.1, period_s=0.3)
    with pytest.raises(fem.FEMInputError, match="shapes"):
        fem.settling_time(t, x[:-1], tolerance_m=0.1, period_s=0.3)
