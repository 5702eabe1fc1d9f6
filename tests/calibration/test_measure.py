"""Camera-tracked marker -> displacement -> metrics, on synthetic tracks (pixel-quantised,
noisy, seeded) of a known damped response; tolerances from the noise and the sampling."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from cmrobot import fem
from cmrobot.cli.main import main
from cmrobot.dynamics.measure import MarkerTrack, load_marker_csv, measure_track, scale_from_points
from cmrobot.dynamics.reference import load_reference_csv
from cmrobot.dynamics.signals import lowpass
from cmrobot.errors import InputError

#: The synthetic oscillator: 12 Hz, 2 % damping, a 10 ms rectangular pulse at t0.
F_HZ, ZETA, PULSE_S, ONSET_S = 12.0, 0.02, 0.01, 0.3
OMEGA = 2 * np.pi * F_HZ
OMEGA_D = OMEGA * np.sqrt(1 - ZETA**2)
#: Z amplitude scale [m] and Y / Z ratio; image scale [m/px], pixel noise [px], frame rate.
STEP_M, Y_RATIO, M_PER_PX, NOISE_PX, FPS = 3.2e-3, 0.3, 0.02e-3, 0.3, 1000.0
REST_PX = (640.0, 480.0)


def _step(t):
    """Unit-step response of the oscillator, scaled so the static deflection is STEP_M."""
    t = np.maximum(t, 0.0)
    a = ZETA * OMEGA
    return np.where(t > 0, STEP_M * (1 - np.exp(-a * t) * (np.cos(OMEGA_D * t) + a / OMEGA_D * np.sin(OMEGA_D * t))), 0.0)


def z_true(t):
    """Response to the pulse [m] (the world z displacement of the marker)."""
    return _step(t - ONSET_S) - _step(t - ONSET_S - PULSE_S)


@dataclass(frozen=True)
class Known:
    start_s: float
    max_z_m: float


def _known() -> Known:
    """The first major extremum, from the analytic response on a 1 us grid."""
    t = ONSET_S + np.arange(0, 0.2, 1e-6)
    z = z_true(t)
    k = int(np.argmax(np.abs(z)))
    return Known(float(t[k]), float(abs(z[k])))


def make_track(seed: int, *, duration_s: float = 4.0, drift_px_per_s: float = 0.0, noise_px: float = NOISE_PX) -> MarkerTrack:
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * FPS)) / FPS
    z = z_true(t)
    y = Y_RATIO * z
    x_px = REST_PX[0] + y / M_PER_PX + drift_px_per_s * t + rng.normal(0, noise_px, t.size)
    y_px = REST_PX[1] - z / M_PER_PX + rng.normal(0, noise_px, t.size)  # image y points down: world z up
    return MarkerTrack(t, np.round(x_px), np.round(y_px), source=f"synthetic seed {seed}")


def _noise_after_filter_m(cutoff_hz: float, noise_px: float = NOISE_PX) -> float:
    """Per-sample noise [m] after the zero-phase low-pass: pixel noise and the rounding
    (uniform, 1/12 px^2) through |H|^4 of a 4th-order Butterworth, whose equivalent noise
    bandwidth is 0.96 cutoff: sigma_f = sigma sqrt(2 * 0.96 * cutoff / fps)."""
    sigma = M_PER_PX * np.sqrt(noise_px**2 + 1 / 12)
    return float(sigma * np.sqrt(2 * 0.96 * cutoff_hz / FPS))


def _clean_metrics(start_s: float) -> dict:
    """The metric definitions applied to the noise-free response at the camera's samples."""
    t = np.arange(int(4.0 * FPS)) / FPS
    z = z_true(t)
    return {"y": fem.residual_vibration(t, Y_RATIO * z, start_s=start_s), "z": fem.residual_vibration(t, z, start_s=start_s)}


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_known_metrics_are_recovered_within_the_noise(seed):
    measured = measure_track(make_track(seed), m_per_px=M_PER_PX)
    known = _known()
    cutoff = measured.lowpass_hz
    np.testing.assert_allclose(cutoff, 5 * F_HZ, rtol=0.01)  # auto: 5 x the dominant frequency (FFT peak)
    sigma_f = _noise_after_filter_m(cutoff)
    dt = 1 / FPS
    # start: the parabola's vertex moves by sigma_f / (sqrt(2) A omega^2 dt) per unit noise: 4 sigma
    start_tol = 4 * sigma_f / (np.sqrt(2) * known.max_z_m * OMEGA**2 * dt)
    np.testing.assert_allclose(measured.start_s, known.start_s, atol=start_tol)
    assert measured.start_axis == "z" and measured.detrend == "linear"  # the 4 s record ends at rest
    clean = _clean_metrics(known.start_s)
    rest_error = 3 * M_PER_PX * np.sqrt(NOISE_PX**2 + 1 / 12) / np.sqrt(0.1 * FPS)  # mean of 100 rest samples, 3 sigma
    for axis, ratio in (("y", Y_RATIO), ("z", 1.0)):
        m, c = measured.metrics[axis], clean[axis]
        amplitude = ratio * known.max_z_m
        # max |x|: 4 sigma of filtered noise, the rest-position error (twice: lead and
        # trail of the linear detrend), and the sampled peak below the true one, (omega dt)^2 / 8
        np.testing.assert_allclose(m.max_amplitude_m, amplitude, atol=4 * sigma_f + 2 * rest_error + amplitude * (OMEGA * dt) ** 2 / 8)
        # dominant period: the clean metric's value (the FFT peak of a damped sine sits within
        # zeta^2 of the damped period), noise moving it by < T sigma_f / A (10 x the Cramer-Rao bound)
        np.testing.assert_allclose(c.dominant_period_s, 2 * np.pi / OMEGA_D, rtol=2 * ZETA**2 + 1e-3)
        np.testing.assert_allclose(m.dominant_period_s, c.dominant_period_s, atol=c.dominant_period_s * sigma_f / amplitude * 4)
        # attenuation: the last peak above the threshold can flip (one period: a residual
        # offset of the rest position favours one sign), plus the envelope's delay to
        # cross a level error delta: ln(1 + delta / threshold) / (zeta omega), delta = the
        # threshold's own error (5 % of the max's), the offset (2 rest errors), 4 sigma_f
        threshold = 0.05 * amplitude
        delta = 0.05 * (4 * sigma_f + 2 * rest_error) + 2 * rest_error + 4 * sigma_f
        att_tol = 2 * np.pi / OMEGA_D + np.log1p(delta / threshold) / (ZETA * OMEGA) + start_tol
        assert m.settled and c.settled
        np.testing.assert_allclose(m.attenuation_time_s, c.attenuation_time_s, atol=att_tol)
    assert measured.warnings == ()


def test_drift_is_removed_by_the_linear_detrend():
    """A camera drifting 20 px/s along image x (0.4 mm/s on Y): the linear detrend takes
    it out; the offset-only conversion leaves a ramp of 1.6 mm over the record."""
    known = _known()
    sigma_f = _noise_after_filter_m(5 * F_HZ)
    linear = measure_track(make_track(4, drift_px_per_s=20.0), m_per_px=M_PER_PX, lowpass_hz=5 * F_HZ)
    assert linear.detrend == "linear"
    np.testing.assert_allclose(linear.metrics["y"].max_amplitude_m, Y_RATIO * known.max_z_m, atol=6 * sigma_f + 1e-5 * 0)
    offset = measure_track(make_track(4, drift_px_per_s=20.0), m_per_px=M_PER_PX, lowpass_hz=5 * F_HZ, detrend="offset")
    assert offset.metrics["y"].max_amplitude_m > 1.4e-3  # the drift at the end of the record dominates


def test_reference_starts_at_the_start_and_loads_back(tmp_path):
    measured = measure_track(make_track(5), m_per_px=M_PER_PX)
    reference = measured.reference()
    assert reference.clock == "residual" and reference.t_s[0] == 0.0
    np.testing.assert_allclose(reference.dt_s, 1 / FPS, rtol=1e-9)
    # at t = 0 the reference sits at the first major extremum: its |z| is the measured max
    np.testing.assert_allclose(abs(reference.z_m[0]), measured.metrics["z"].max_amplitude_m, rtol=2e-3)


def test_frames_and_calibration_points_give_the_same_answer(tmp_path):
    track = make_track(6)
    by_time = tmp_path / "time.csv"
    by_frame = tmp_path / "frame.csv"
    by_time.write_text("t_s,x_px,y_px\n" + "".join(f"{float(t)!r},{float(x)!r},{float(y)!r}\n" for t, x, y in zip(track.t_s, track.x_px, track.y_px)))
    by_frame.write_text("frame,u,v\n" + "".join(f"{k + 17},{float(x)!r},{float(y)!r}\n" for k, (x, y) in enumerate(zip(track.x_px, track.y_px))))
    a = load_marker_csv(by_time)
    b = load_marker_csv(by_frame, fps=FPS, x_column="u", y_column="v")
    np.testing.assert_allclose(b.t_s, a.t_s, atol=1e-12)
    scale = scale_from_points((100.0, 200.0), (400.0, 600.0), 500 * M_PER_PX)  # 500 px apart
    np.testing.assert_allclose(scale, M_PER_PX, rtol=1e-12)
    ma, mb = measure_track(a, m_per_px=M_PER_PX), measure_track(b, m_per_px=scale)
    np.testing.assert_allclose(mb.metrics["z"].max_amplitude_m, ma.metrics["z"].max_amplitude_m, rtol=1e-12)


def test_bad_tracks(tmp_path):
    path = tmp_path / "track.csv"
    rows = "".join(f"{k / FPS!r},{640 + np.sin(k):.3f},{480.0}\n" for k in range(40))
    path.write_text("time,x_px,y_px\n" + rows)
    with pytest.raises(InputError, match="no column 't_s'.*found \\['time', 'x_px', 'y_px'\\].*--fps"):
        load_marker_csv(path)
    with pytest.raises(InputError, match="no column 'xx'"):
        load_marker_csv(path, time_column="time", x_column="xx")
    path.write_text("t_s,x_px,y_px\n" + rows.replace("0.005,", "0.001,", 1))
    with pytest.raises(InputError, match="not strictly increasing"):
        load_marker_csv(path)
    path.write_text("t_s,x_px,y_px\n" + "".join(r for k, r in enumerate(rows.splitlines(keepends=True)) if k != 20))
    with pytest.raises(InputError, match="dropped frame"):
        load_marker_csv(path)
    path.write_text("t_s,x_px,y_px\n" + rows.replace(",480.0\n", ",nan\n", 1))
    with pytest.raises(InputError, match="row 2: y_px is 'nan'"):
        load_marker_csv(path)
    path.write_text("t_s,x_px,y_px\n" + rows.replace(",480.0\n", ",\n", 1))
    with pytest.raises(InputError, match="row 2: y_px = '' is missing"):
        load_marker_csv(path)
    path.write_text("t_s,x_px,y_px\n" + "".join(rows.splitlines(keepends=True)[:10]))
    with pytest.raises(InputError, match="10 samples; need at least 16"):
        load_marker_csv(path)
    with pytest.raises(InputError, match="fps"):
        load_marker_csv(path, fps=0.0)
    track = make_track(7, duration_s=1.0)
    with pytest.raises(InputError, match="scale"):
        measure_track(track, m_per_px=0.0)
    with pytest.raises(InputError, match="coincide"):
        scale_from_points((1.0, 2.0), (1.0, 2.0), 0.1)
    with pytest.raises(InputError, match="Nyquist"):
        measure_track(track, m_per_px=M_PER_PX, lowpass_hz=500.0)
    with pytest.raises(InputError, match="needs at least 5000 samples"):  # 5 periods of 1 Hz at 1 kHz
        measure_track(track, m_per_px=M_PER_PX, lowpass_hz=1.0)
    with pytest.raises(InputError, match="not at rest"):
        measure_track(track, m_per_px=M_PER_PX, rest_s=0.4)
    with pytest.raises(InputError, match="image axes"):
        measure_track(track, m_per_px=M_PER_PX, axes="y=x,z=x")
    with pytest.raises(InputError, match="detrend=linear needs"):
        measure_track(track, m_per_px=M_PER_PX, detrend="linear")  # 1 s: still vibrating at the end


def test_lowpass_is_zero_phase():
    """A sine well inside the band passes unchanged in phase and (to |H|^2) in amplitude."""
    t = np.arange(4000) / FPS
    x = np.sin(2 * np.pi * 10 * t)
    y = lowpass(x, dt_s=1 / FPS, cutoff_hz=100.0)
    inner = slice(500, 3500)  # away from the ends' padding
    np.testing.assert_allclose(y[inner], x[inner] / (1 + (10 / 100) ** 8), atol=1e-6)


def test_measure_cli_writes_a_calibration_reference(tmp_path, capsys):
    track = make_track(8, duration_s=2.0)
    path = tmp_path / "track.csv"
    path.write_text("frame,x_px,y_px\n" + "".join(f"{k},{float(x)!r},{float(y)!r}\n" for k, (x, y) in enumerate(zip(track.x_px, track.y_px))))
    out = tmp_path / "meas"
    assert main(["measure", str(path), "--fps", str(FPS), "--calibration", f"0,0,300,400,{500 * M_PER_PX * 1e3!r}",
                 "--config", "D", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert json.loads((out / "metrics.json").read_text()) == doc
    library = measure_track(load_marker_csv(path, fps=FPS), m_per_px=M_PER_PX)
    np.testing.assert_allclose(doc["measured"]["metrics"]["z"]["max_amplitude_m"], library.metrics["z"].max_amplitude_m, rtol=1e-12)
    assert doc["measured"]["detrend"] == "offset"  # 2 s: the record still vibrates at its end
    assert doc["model"]["config"] == "D" and doc["model"]["metrics"]["z"]["max_amplitude_m"] > 0
    reference = load_reference_csv(out / "reference.csv", clock="residual")
    np.testing.assert_allclose(reference.z_m, library.reference().z_m, rtol=1e-12)
    assert (out / "measured.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "displacement.csv").read_text().startswith("t_s,y_m,z_m\n")
    assert main(["measure", str(path), "--fps", str(FPS), "--out", str(out)]) == 2
    assert "give the scale" in capsys.readouterr().err
    assert main(["measure", str(path), "--out", str(out), "--mm-per-px", "0.02"]) == 2
    assert "no column 't_s'" in capsys.readouterr().err


def test_a_measured_track_calibrates_the_model(robots):
    """End to end: D's response with fIy = 0.6, filmed at 2 kHz (0.01 mm/px, 0.3 px noise,
    rounded to pixels), converted, and calibrated on its residual clock. The fitted fIy
    lies within 4 sigma of the truth, sigma being the 1-sigma relative uncertainty that the
    identifiability analysis derives from the per-sample uncertainty of the track."""
    from cmrobot.dynamics.calibration import calibrate
    from cmrobot.dynamics.targets import SeriesTarget
    from cmrobot.dynamics.vibration import simulate_vibration

    robot = robots["D"]
    pose = robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]), host=True)
    response = simulate_vibration(robot, pose, dt_s=1e-4, t_end_s=1.0, factors={"fIy": 0.6})
    fps, scale, noise_px, rest = 2000.0, 0.01e-3, 0.3, 400
    y = np.concatenate([np.zeros(rest), response.y_m[::5]])  # every 5th sample of 0.1 ms: 2 kHz
    z = np.concatenate([np.zeros(rest), response.z_m[::5]])
    rng = np.random.default_rng(21)
    t = np.arange(y.size) / fps
    track = MarkerTrack(t, np.round(500 + y / scale + rng.normal(0, noise_px, t.size)),
                        np.round(400 - z / scale + rng.normal(0, noise_px, t.size)))
    cutoff = 300.0  # above D's in-plane modes that matter (the 190-200 Hz pair is attenuated by 4 %)
    measured = measure_track(track, m_per_px=scale, lowpass_hz=cutoff)
    # per-sample uncertainty: pixel noise and rounding (1/12 px^2), through the filter
    sigma = scale * np.sqrt(noise_px**2 + 1 / 12) * np.sqrt(2 * 0.96 * cutoff / fps)
    result = calibrate(robot, pose, series=SeriesTarget(measured.reference(), sigma), free=("fIy",), progress=False)
    relative_std = result.identifiability.relative_std[0]
    assert relative_std < 1e-3
    np.testing.assert_allclose(result.values["fIy"], 0.6, rtol=4 * relative_std)
    assert result.converged and not result.poor_fit  # the misfit is the track's noise: ~1 uncertainty RMS


def test_absolute_threshold_and_a_record_too_short_to_settle():
    """threshold_m: an absolute attenuation threshold [m]; a 1.2 s track of the 2 %, 12 Hz
    oscillator (its envelope still ~26 % of the peak at the end: e^{-zeta omega 0.9 s} = 0.26)
    is "not settled within the record" and says so."""
    measured = measure_track(make_track(7), m_per_px=M_PER_PX, threshold_m=0.2e-3)
    z = measured.metrics["z"]
    assert z.threshold_kind == "absolute" and z.threshold_m == 0.2e-3 and z.settled
    after = measured.t_s >= z.window_start_s + z.attenuation_time_s
    assert np.abs(measured.z_m[after]).max() <= 0.2e-3  # the filtered series, from the settling time to the end
    short = measure_track(make_track(7, duration_s=1.2), m_per_px=M_PER_PX, detrend="offset")
    assert not short.metrics["z"].settled and np.isnan(short.metrics["z"].attenuation_time_s)
    # the residual over the record's last period is the envelope there, well above the 5 % threshold
    assert short.metrics["z"].residual_amplitude_m > 3 * short.metrics["z"].threshold_m
    assert any("z: not settled within the record" in w for w in short.warnings)
