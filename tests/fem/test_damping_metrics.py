"""Rayleigh damping targets and residual-vibration metrics.

Tolerances: the Rayleigh coefficients solve a 2×2 system whose condition number is
2.3e5 for 12 and 480 Hz, so round-off is below κ·ε = 5e-11 (rtol 1e-10); one or two
roundings give 1e-15. The metrics' tolerances are the accuracy of each estimator,
given beside it.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cmrobot import fem


def test_rayleigh_targets_reproduced():
    d = fem.RayleighDamping.from_ratios(12.0, 0.015, 480.0, 0.04)
    assert_allclose(d.ratio_at_hz([12.0, 480.0]), [0.015, 0.04], rtol=1e-10)
    # closed form: alpha = 2 w1 w2 (z1 w2 - z2 w1)/(w2^2 - w1^2), beta = 2 (z2 w2 - z1 w1)/(w2^2 - w1^2)
    w1, w2 = 2 * math.pi * 12.0, 2 * math.pi * 480.0
    assert_allclose(d.alpha_per_s, 2 * w1 * w2 * (0.015 * w2 - 0.04 * w1) / (w2**2 - w1**2), rtol=1e-10)
    assert_allclose(d.beta_s, 2 * (0.04 * w2 - 0.015 * w1) / (w2**2 - w1**2), rtol=1e-10)
    assert_allclose(fem.rayleigh_ratio(2.0, 1e-4, 100.0), 2.0 / 200.0 + 1e-4 * 50.0, rtol=1e-15)  # 3 roundings


def test_rayleigh_matrix_and_validation():
    M, K = np.diag([1.0, 2.0]), np.array([[4.0, -1.0], [-1.0, 3.0]])
    assert_allclose(fem.RayleighDamping(0.5, 0.01).matrix(M, K), 0.5 * M + 0.01 * K, rtol=1e-15)  # 2 roundings
    with pytest.raises(fem.FEMInputError, match="-0.5"):
        fem.RayleighDamping(-0.5, 0.0)
    with pytest.raises(fem.FEMInputError, match="negative Rayleigh"):
        fem.RayleighDamping.from_ratios(10.0, 0.001, 20.0, 0.5)
    with pytest.raises(fem.FEMInputError, match="differ"):
        fem.RayleighDamping.from_ratios(10.0, 0.01, 10.0, 0.02)


def damped_signal(z=0.02, f=20.0, dt=1e-4, T=3.0, A=1e-3, phase=0.3):
    t = np.arange(0.0, T + dt / 2, dt)
    w = 2 * math.pi * f
    wd = w * math.sqrt(1 - z * z)
    return t, A * np.exp(-z * w * t) * np.cos(wd * t - phase), w, wd


def test_metrics_of_damped_sinusoid():
    z, f = 0.02, 20.0
    t, x, w, wd = damped_signal(z, f)
    r = fem.residual_vibration(t, x, threshold_ratio=0.05)
    # successive peaks of a damped cosine are exactly one damped period apart and in the ratio
    # exp(zeta w T_d); the only error is the 3-point parabolic refinement of each sampled peak,
    # O((w dt)^4) = (0.0126)^4 = 2.5e-8 relative and nearly equal for every peak: rtol 1e-6
    assert_allclose(r.damping_ratio, z, rtol=1e-6)
    assert_allclose(r.log_decrement, 2 * math.pi * z / math.sqrt(1 - z * z), rtol=1e-6)
    # mean crossing spacing = (last - first)/(n - 1): each crossing's linear-interpolation error is
    # below zeta (w dt)^2 T = 3e-6 T and enters twice over 59 periods -> < 1e-7 relative
    assert_allclose(r.zero_crossing_period_s, 2 * math.pi / wd, rtol=1e-6)
    # FFT peak: guaranteed to within one bin of the 8x zero-padded spectrum, 1/(8 T_rec f) = 2.1e-3
    assert_allclose(r.dominant_period_s, 2 * math.pi / wd, rtol=2.1e-3)
    assert r.threshold_kind == "relative" and r.threshold_ratio == 0.05
    assert_allclose(r.threshold_m, 0.05 * r.max_amplitude_m, rtol=1e-15)  # one product
    # envelope reaches 5 % of the first peak at ln(20)/(z w) after it; the signal crosses within half a period
    t_env = r.time_of_max_s + math.log(r.max_amplitude_m / r.threshold_m) / (z * w) - r.window_start_s
    assert abs(r.attenuation_time_s - t_env) < 0.5 * 2 * math.pi / wd
    assert r.settled


def test_absolute_threshold_and_unsettled():
    t, x, w, wd = damped_signal(z=0.001, T=0.5)
    r = fem.residual_vibration(t, x, threshold_m=1e-5)
    assert r.threshold_kind == "absolute" and r.threshold_m == 1e-5
    assert not r.settled and math.isnan(r.attenuation_time_s)


def test_mode_matching_and_window_start(make_frame):
    frame, tip = make_frame()
    s = frame.assemble()
    m = fem.modal_analysis(s)
    d = fem.RayleighDamping.from_ratios(m.frequencies_hz[0], 0.02, m.frequencies_hz[5], 0.02)
    res = fem.simulate(s, duration_s=1.0, dt_s=2e-4, outputs=[(tip, "uy"), (tip, "uz")], damping=d, modal=m,
                       initial_displacement=1e-3 * m.modes_full[:, 0] / np.abs(m.modes_full[:, 0]).max())
    met = fem.residual_vibration_metrics(res, modal=m)
    r = met[(tip, "uy")]
    assert r.window_start_s == 0.0 and r.matched_mode == 0
    assert r.matched_mode_frequency_hz == m.frequencies_hz[0]  # the mode's own value is reported
    # within one bin of the 8x zero-padded spectrum of the 1 s record: 1/(8 x 1 s x f1)
    assert_allclose(r.dominant_frequency_hz, m.frequencies_hz[0], rtol=1.0 / (8 * 1.0 * m.frequencies_hz[0]))
    # the initial displacement is the first mode alone, which decays at exactly the ratio set at
    # f1 (0.02): the error is the parabolic peak refinement, O((w1 dt)^4) = 0.031^4 = 9e-7 -> 1e-5
    assert_allclose(r.damping_ratio, 0.02, rtol=1e-5)


def test_metrics_input_validation():
    t = np.linspace(0, 1, 100)
    with pytest.raises(fem.FEMInputError, match="nan"):
        fem.residual_vibration(t, np.full(100, np.nan))
    with pytest.raises(fem.FEMInputError, match="samples"):
        fem.residual_vibration(t, np.sin(t), start_s=0.999)
    with pytest.raises(fem.FEMInputError, match="-0.1"):
        fem.residual_vibration(t, np.sin(t), threshold_m=-0.1)
