"""Calibration of the beam model: it recovers known parameters from its own synthetic
responses, keeps the defaults of what it does not fit, says what the targets cannot
determine, and fails clearly (budget, bad input)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from cmrobot import fem
from cmrobot.cli.main import main
from cmrobot.dynamics.calibration import calibrate, identifiability_at
from cmrobot.dynamics.reference import Reference
from cmrobot.dynamics.signals import residual_start_s
from cmrobot.dynamics.targets import MetricTarget, SeriesTarget, parse_metric_target
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation, simulate_vibration
from cmrobot.errors import IdentifiabilityError, InputError

HOST = np.radians([0.0, 10.0, 40.0, 0.0])
#: The issue's requirement for every identifiable parameter of a synthetic response.
RECOVERY_RTOL = 1e-3


@pytest.fixture
def posed(robots):
    robot = robots["D"]
    return robot, robot.solve(HOST, host=True)


def _truth_response(robot, pose, truth, *, t_end_s, dt_s=1e-4, pulse_s=0.01):
    return simulate_vibration(robot, pose, excitation=Excitation("rectangular", -50.0, pulse_s),
                              damping=fem.RayleighDamping(truth.get("alpha_per_s", DEFAULT_DAMPING.alpha_per_s),
                                                  truth.get("beta_s", DEFAULT_DAMPING.beta_s)),
                              dt_s=dt_s, t_end_s=t_end_s, factors={k: truth[k] for k in ("fIy", "fIz", "fJ", "fA") if k in truth},
                              reducer_stiffness_nm_per_rad=truth.get("reducer_stiffness_nm_per_rad"),
                              extend_record=False)  # a synthetic reference of exactly t_end_s


def test_recovers_its_own_synthetic_series_with_the_defaults(posed):
    """Default free set, start at the defaults, truth 20-45 % away in every parameter (the
    dominant period 1.3 x the start's). The model reproduces the reference exactly (same
    time grid, same pulse sampling), so the optimum is the truth."""
    robot, pose = posed
    truth = {"fIy": 0.7, "fA": 1.3, "reducer_stiffness_nm_per_rad": 7e4, "alpha_per_s": 2.0, "beta_s": 1.5e-4}
    response = _truth_response(robot, pose, truth, t_end_s=0.4)
    result = calibrate(robot, pose, series=SeriesTarget(Reference(response.t_s, response.y_m, response.z_m)), progress=False)
    assert result.converged and result.problems == [] and result.identifiability.undetermined == ()
    assert set(result.free) == set(truth)
    np.testing.assert_allclose([result.values[k] for k in truth], list(truth.values()), rtol=RECOVERY_RTOL)
    assert max(result.series_rms.values()) < 1e-3  # in uncertainties (1 % of the peak)
    assert result.stages[0] == "features" and result.stages[-1] == "series to 0.4 s"
    # the parameters kept are the defaults, exactly
    assert result.values["fIz"] == 1.0 and result.values["fJ"] == 1.0 and result.values["pulse_s"] == 0.01


def test_freeing_one_factor_keeps_the_default_damping(posed):
    """`--free fIy` once set alpha = beta = 0. The targets come from the default damping:
    with alpha = beta = 0 the amplitudes would be ~6 % larger (0 % vs 2 % damping) and
    fIy could not be recovered."""
    robot, pose = posed
    response = _truth_response(robot, pose, {"fIy": 0.6}, t_end_s=0.5)
    targets = [MetricTarget(name, response.metrics[name[-1]].max_amplitude_m * 1e3, "mm") for name in ("max_y", "max_z")]
    result = calibrate(robot, pose, targets=targets, free=("fIy",), window_s=0.5, progress=False)
    assert result.values["alpha_per_s"] == DEFAULT_DAMPING.alpha_per_s and result.values["beta_s"] == DEFAULT_DAMPING.beta_s
    assert result.values["reducer_stiffness_nm_per_rad"] == robot.params["reducer_stiffness_nm_per_rad"]
    np.testing.assert_allclose(result.values["fIy"], 0.6, rtol=RECOVERY_RTOL)
    assert result.converged and not result.poor_fit
    # a Sobol start (8 points in ln fIy) reaches the same optimum, its points counted
    sobol = calibrate(robot, pose, targets=targets, free=("fIy",), window_s=0.5, sobol=8, seed=3, progress=False)
    np.testing.assert_allclose(sobol.values["fIy"], 0.6, rtol=RECOVERY_RTOL)
    assert sobol.settings["sobol"] == 8 and sobol.evaluations >= 8 + 1 + 2 + 3


def test_pulse_duration_and_a_factor_from_metrics(posed):
    """Amplitudes, period and attenuation of a response to a 13 ms pulse with fIy = 0.6.
    The time step is tied to the pulse (dt = pulse / 100): the synthetic targets use the
    same grid and window, so the optimum is the truth; the period tells fIy from the pulse."""
    robot, pose = posed
    truth_pulse = 0.013
    window = 1.0
    response = _truth_response(robot, pose, {"fIy": 0.6}, t_end_s=window, dt_s=truth_pulse / 100, pulse_s=truth_pulse)
    m = response.metrics
    targets = [MetricTarget("max_y", m["y"].max_amplitude_m * 1e3, "mm"), MetricTarget("max_z", m["z"].max_amplitude_m * 1e3, "mm"),
               MetricTarget("period_z", m["z"].dominant_period_s * 1e3, "ms")]
    result = calibrate(robot, pose, targets=targets, free=("fIy", "pulse_s"), window_s=window, progress=False)
    np.testing.assert_allclose([result.values["fIy"], result.values["pulse_s"]], [0.6, truth_pulse], rtol=RECOVERY_RTOL)
    assert result.converged and result.identifiability.undetermined == ()
    np.testing.assert_allclose(result.settings["dt_s"], result.values["pulse_s"] / 100, rtol=1e-12)


def test_residual_clock_series_is_aligned_at_the_first_major_extremum(posed):
    """A reference that starts at its residual vibration (as a measurement does): the model
    is read from its own start, found the same way."""
    robot, pose = posed
    truth = {"fIy": 0.8, "fA": 1.2}
    response = _truth_response(robot, pose, truth, t_end_s=0.6)
    start, _ = residual_start_s(response.t_s, response.y_m, response.z_m)
    t = 1e-4 * np.arange(int((response.t_s[-1] - start) / 1e-4))
    reference = Reference(t, CubicSpline(response.t_s, response.y_m)(start + t), CubicSpline(response.t_s, response.z_m)(start + t),
                          clock="residual")
    result = calibrate(robot, pose, series=SeriesTarget(reference), free=("fIy", "fA"), progress=False)
    np.testing.assert_allclose([result.values["fIy"], result.values["fA"]], [0.8, 1.2], rtol=RECOVERY_RTOL)
    assert result.converged and not result.poor_fit


def test_fIz_and_fJ_cannot_be_calibrated_from_an_in_plane_response(posed):
    robot, pose = posed
    targets = [parse_metric_target(t) for t in ("max_y=0.2mm+-2%", "max_z=0.62mm+-2%", "period_z=60ms+-1%")]
    with pytest.raises(IdentifiabilityError, match="fIz, fJ") as info:
        calibrate(robot, pose, targets=targets, free=("fIy", "fIz", "fJ"), progress=False)
    assert set(info.value.parameters) == {"fIz", "fJ"}
    assert info.value.identifiability.no_effect == ("fIz", "fJ")
    # the detection is real: a lateral force at theta1 = 30 deg moves world y through the
    # out-of-plane modes, which fIz and fJ change
    yawed = robot.solve(np.radians([30.0, 10.0, 40.0, 0.0]), host=True)
    lateral = identifiability_at(robot, yawed, targets=[targets[0]], free=("fIz",), excitation=Excitation("rectangular", -50.0, 0.01, "x"))
    assert lateral.no_effect == () and np.isfinite(lateral.relative_std[0])


def test_two_amplitudes_determine_one_combination(posed):
    """Table 6 gives two amplitudes; fIy, fA, the reducer stiffness and the pulse move
    them almost in proportion: four parameters, one well-determined direction."""
    robot, pose = posed
    targets = [parse_metric_target("max_y=0.553mm+-3%"), parse_metric_target("max_z=1.664mm+-3%")]
    four = ("fIy", "fA", "reducer_stiffness_nm_per_rad", "pulse_s")
    analysis = identifiability_at(robot, pose, targets=targets, free=four)
    assert set(analysis.undetermined) == set(four) and analysis.rank == 2
    assert any("2 target value(s) cannot determine 4 parameters" in line for line in analysis.explain())
    # singular values are in target uncertainties per unit change of ln p: the first (the
    # overall size) is well determined (> 1), the second (the Y/Z ratio) below 1 -- a factor e
    # along it moves the amplitudes by less than one uncertainty
    assert analysis.singular_values[0] > 1.0 > analysis.singular_values[1]
    with pytest.raises(IdentifiabilityError, match="cannot determine"):
        calibrate(robot, pose, targets=targets, free=four, progress=False)
    pair = identifiability_at(robot, pose, targets=targets, free=("fIy", "fA"))
    assert pair.undetermined == ("fIy", "fA") and pair.trade_offs and set(pair.trade_offs[0]["direction"]) == {"fIy", "fA"}


def test_budget_is_bounded_up_front_and_reported(posed):
    robot, pose = posed
    targets = [parse_metric_target("max_z=1.664mm+-3%")]
    # the start (1), the identifiability check (2 n), one Jacobian (n + 1), the final sensitivity (2 n + 1)
    with pytest.raises(InputError, match="need 13 simulations"):
        calibrate(robot, pose, targets=targets, free=("fIy", "fA"), max_evaluations=12, progress=False)
    result = calibrate(robot, pose, targets=[parse_metric_target("max_y=0.3mm+-3%"), *targets], free=("fIy", "fA"),
                       max_evaluations=16, progress=False)
    assert not result.converged and "the budget of 16 simulations is spent" in result.status and result.evaluations == 16
    assert any(p.startswith("not converged") for p in result.problems)


def test_bad_input(posed):
    robot, pose = posed
    target = [parse_metric_target("max_z=1mm")]
    with pytest.raises(InputError, match="needs targets"):
        calibrate(robot, pose, progress=False)
    with pytest.raises(InputError, match="choose among"):
        calibrate(robot, pose, targets=target, free=("fIx",), progress=False)
    with pytest.raises(InputError, match="no pulse duration"):
        calibrate(robot, pose, targets=target, free=("pulse_s",), excitation=Excitation("release"), progress=False)
    with pytest.raises(InputError, match="outside its bounds"):
        calibrate(robot, pose, targets=target, free=("fIy",), bounds={"fIy": (2.0, 3.0)}, progress=False)
    with pytest.raises(InputError, match="not free"):
        calibrate(robot, pose, targets=target, free=("fIy",), bounds={"fA": (0.5, 2.0)}, progress=False)
    with pytest.raises(InputError, match="start > 0"):
        calibrate(robot, pose, targets=target, free=("alpha_per_s",), damping=fem.RayleighDamping(0.0, 1e-4), progress=False)


def test_cli_recovers_the_reducer_stiffness_of_a_vibration_response(tmp_path, capsys):
    """The issue's case: `cmrobot vibration`'s own response of D, calibrated with the
    defaults (here from a model whose reducers are 30 % softer than the defaults)."""
    vib = tmp_path / "vib"
    assert main(["vibration", "--config", "D", "--t-end-s", "0.4", "--set", "reducer_stiffness_nm_per_rad=7e4", "--out", str(vib)]) == 0
    capsys.readouterr()
    out = tmp_path / "cal"
    assert main(["calibrate", "--config", "D", "--reference", str(vib / "response_D.csv"), "--out", str(out), "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert json.loads((out / "calibration.json").read_text()) == doc
    values = {k: v["value"] for k, v in doc["parameters"].items()}
    expected = {"fIy": 1.0, "fA": 1.0, "reducer_stiffness_nm_per_rad": 7e4,
                "alpha_per_s": DEFAULT_DAMPING.alpha_per_s, "beta_s": DEFAULT_DAMPING.beta_s}
    np.testing.assert_allclose([values[k] for k in expected], list(expected.values()), rtol=RECOVERY_RTOL)
    assert doc["converged"] and doc["problems"] == [] and doc["identifiability"]["undetermined"] == []
    assert (out / "fit.png").read_bytes()[:4] == b"\x89PNG" and (out / "model_response.csv").read_text().startswith("t_s,y_m,z_m")


def test_cli_poor_fit_and_bad_input_exit_codes(tmp_path, capsys):
    table6 = ["--target", "max_y=0.553mm+-3%", "--target", "max_z=1.664mm+-3%"]
    assert main(["calibrate", "--config", "D", "--theta", "0,10,40,0", "--host", *table6, "--free", "fIy", "--quiet"]) == 3
    err = capsys.readouterr().err
    assert "warning: poor fit" in err and "max_y" in err
    for argv, message in (
        (["--target", "max_z=1.664"], "has no unit"),
        (["--target", "amplitude=1mm"], "unknown name 'amplitude'"),
        ([*table6, "--free", "fIy,fIq"], "unknown ['fIq']"),
        ([*table6, "--free", "fIy,fIz"], "cannot determine fIz"),
        ([*table6, "--lowpass-hz", "20"], "--lowpass-hz needs --reference"),
        ([*table6, "--bound", "fIy=1"], "NAME=LOWER,UPPER"),
        ([], "give targets"),
    ):
        assert main(["calibrate", "--config", "D", *argv]) == 2, argv
        assert message in capsys.readouterr().err, argv
