"""Metric targets with units and uncertainties, reference CSVs, and their bad input."""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot.dynamics.reference import Reference, load_reference_csv, write_reference_csv
from cmrobot.dynamics.targets import MetricTarget, SeriesTarget, parse_metric_target, parse_uncertainty_m
from cmrobot.errors import InputError


@pytest.mark.parametrize("text, name, si, sigma_si", [
    ("max_z=1.664mm+-0.05mm", "max_z", 1.664e-3, 0.05e-3),
    ("max_y = 0.553 mm ± 3 %", "max_y", 0.553e-3, 0.03 * 0.553e-3),
    ("period_z=60ms+-1ms", "period_z", 0.060, 0.001),
    ("period_y=0.06s+/-2ms", "period_y", 0.06, 0.002),
    ("attenuation_z=2.6s", "attenuation_z", 2.6, 0.02 * 2.6),  # default: 2 % of the value
    ("max_z=1.664e-3m+-50um", "max_z", 1.664e-3, 50e-6),
])
def test_parse_targets(text, name, si, sigma_si):
    target = parse_metric_target(text)
    assert target.name == name
    np.testing.assert_allclose([target.value_si, target.uncertainty_si], [si, sigma_si], rtol=1e-12)


@pytest.mark.parametrize("text, message", [
    ("max_z=1.664", "no unit"),
    ("max_q=1mm", "unknown name 'max_q'"),
    ("max_z=1.664s", "not a length unit"),
    ("period_z=60mm", "not a time unit"),
    ("max_z=1.664mm+-0.05", "uncertainty 0.05 has no unit"),
    ("max_z", "must read NAME=VALUE"),
    ("max_z=-1mm", "must be finite and > 0"),
    ("max_z=1mm+-0mm", "uncertainty"),
])
def test_bad_targets(text, message):
    with pytest.raises(InputError, match=message):
        parse_metric_target(text)


def test_target_from_python_needs_a_known_name_and_a_unit():
    with pytest.raises(InputError, match="unknown target"):
        MetricTarget("amplitude", 1.0, "mm")
    with pytest.raises(InputError, match="no unit"):
        MetricTarget("max_z", 1.0, "")


def _reference(n=100, dt=1e-3, clock="load"):
    t = dt * np.arange(n)
    return Reference(t, 1e-4 * np.sin(40 * t), -3e-4 * np.sin(40 * t), clock=clock, source="test")


def test_series_uncertainty():
    reference = _reference()
    peak = float(np.max(np.abs(reference.z_m)))
    assert SeriesTarget(reference).uncertainty_m == pytest.approx(0.01 * peak, rel=1e-12)
    assert parse_uncertainty_m("2%", reference) == pytest.approx(0.02 * peak, rel=1e-12)
    assert parse_uncertainty_m("0.01 mm", reference) == pytest.approx(1e-5, rel=1e-12)
    with pytest.raises(InputError, match="with its unit"):
        parse_uncertainty_m("0.01", reference)
    with pytest.raises(InputError, match="unit 's'"):
        parse_uncertainty_m("0.01s", reference)


def test_reference_csv_round_trip(tmp_path):
    reference = _reference()
    path = tmp_path / "ref.csv"
    write_reference_csv(path, reference)
    back = load_reference_csv(path, clock="residual")
    np.testing.assert_array_equal(back.z_m, reference.z_m)  # repr floats read back bit for bit
    assert back.clock == "residual" and back.dt_s == pytest.approx(1e-3, rel=1e-12)


def test_bad_reference_csv(tmp_path):
    bad = tmp_path / "ref.csv"
    bad.write_text("t_s,y_m,z_m\n0,0,0\n0.001,1e-4,\n")
    with pytest.raises(InputError, match="row 3"):
        load_reference_csv(bad)
    rows = "\n".join(f"{t},0.0,0.0" for t in [0, 0.001, 0.002, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007])
    bad.write_text("t_s,y_m,z_m\n" + rows + "\n")
    with pytest.raises(InputError, match="strictly increasing"):
        load_reference_csv(bad)
    rows = "\n".join(f"{t},0.0,0.0" for t in [0, 0.001, 0.002, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009])
    bad.write_text("t_s,y_m,z_m\n" + rows + "\n")
    with pytest.raises(InputError, match="uniformly sampled"):
        load_reference_csv(bad)
    bad.write_text("time,y\n0,0\n")
    with pytest.raises(InputError, match="columns"):
        load_reference_csv(bad)
    with pytest.raises(InputError, match="cannot read"):
        load_reference_csv(tmp_path / "missing.csv")
    with pytest.raises(InputError, match="clock"):
        _reference(clock="camera")
    with pytest.raises(InputError, match="at least 8"):
        _reference(n=5)


def test_lowpassed_reference_keeps_the_band_and_drops_the_noise():
    rng = np.random.default_rng(4)
    t = 1e-3 * np.arange(2000)
    clean = 1e-3 * np.sin(2 * np.pi * 5 * t)
    noisy = Reference(t, clean + 1e-5 * rng.standard_normal(t.size), clean.copy())
    filtered = noisy.lowpassed(50.0)
    inner = slice(200, 1800)  # away from the ends
    # 5 Hz passes with |H|^2 = 1 / (1 + (5/50)^8); the white noise keeps sqrt(2 * 0.96 * 50 / 1000) of its RMS
    np.testing.assert_allclose(filtered.z_m[inner], clean[inner] / (1 + 0.1**8), atol=1e-12)
    residual = np.std(filtered.y_m[inner] - clean[inner])
    # 30 %: the RMS of ~160 independent samples (1600 at 1 kHz, 100 Hz of noise band) scatters by 6 %: 5 sigma
    assert residual < 1e-5 * np.sqrt(2 * 0.96 * 50 / 1000) * 1.3
    with pytest.raises(InputError, match="Nyquist"):
        noisy.lowpassed(600.0)
