"""The measured-vs-model figure draws the measurement's own numbers and aligns the model
at its start of residual vibration."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from cmrobot.dynamics.measure import MarkerTrack, measure_track  # noqa: E402
from cmrobot.dynamics.signals import residual_start_s  # noqa: E402
from cmrobot.dynamics.vibration import simulate_vibration  # noqa: E402
from cmrobot.errors import InputError  # noqa: E402
from cmrobot.viz import measure_plots as mp  # noqa: E402


def _line(ax, label):
    return next(line for line in ax.get_lines() if line.get_label() == label)


@pytest.fixture(scope="module")
def measured_and_model(robot_pose):
    robot, pose = robot_pose("D")
    model = simulate_vibration(robot, pose, dt_s=1e-4, t_end_s=1.0)
    rng = np.random.default_rng(2)
    rest = 200
    z = np.concatenate([np.zeros(rest), 1.2 * model.z_m[::10]])  # 1 kHz camera, a 20 % larger response
    y = np.concatenate([np.zeros(rest), 1.2 * model.y_m[::10]])
    t = np.arange(z.size) / 1000.0
    track = MarkerTrack(t, np.round(300 + y / 1e-5 + rng.normal(0, 0.3, t.size)), np.round(200 - z / 1e-5 + rng.normal(0, 0.3, t.size)))
    return measure_track(track, m_per_px=1e-5), model


def test_plot_measured_draws_the_data_and_aligns_the_model(measured_and_model, monkeypatch):
    monkeypatch.setattr(plt, "show", lambda *a, **k: (_ for _ in ()).throw(AssertionError("show() called")))
    measured, model = measured_and_model
    fig = mp.plot_measured(measured, model)
    ax_y, ax_z = fig.axes[:2]
    for ax, axis in ((ax_y, "y"), (ax_z, "z")):
        np.testing.assert_allclose(_line(ax, "filtered").get_ydata(), getattr(measured, f"{axis}_m") * 1e3)
        np.testing.assert_allclose(_line(ax, "filtered").get_xdata(), measured.t_s - measured.start_s)
        np.testing.assert_allclose(_line(ax, "unfiltered").get_ydata(), getattr(measured, f"unfiltered_{axis}_m") * 1e3)
        threshold = _line(ax, "attenuation threshold").get_ydata()[0]
        np.testing.assert_allclose(threshold, measured.metrics[axis].threshold_m * 1e3, rtol=1e-12)
        assert _line(ax, mp.START_LABEL).get_xdata()[0] == 0.0
        assert ax.get_ylabel() == f"{axis.upper()} displacement [mm]"
    drawn = _line(ax_z, "model D")
    # the model's first major extremum is drawn at t = 0 (its start, found the same way)
    start, _ = residual_start_s(drawn.get_xdata(), 0 * drawn.get_ydata(), drawn.get_ydata())
    np.testing.assert_allclose(start, 0.0, atol=1e-9)
    assert ax_z.get_xlabel() == "time since the residual vibration starts [s]"
    plt.close(fig)


def test_plot_measured_alone_and_bad_axes(measured_and_model):
    measured, _ = measured_and_model
    fig = mp.plot_measured(measured, title=False)
    assert all(line.get_label() != "model D" for line in fig.axes[0].get_lines())
    plt.close(fig)
    fig, ax = plt.subplots()
    with pytest.raises(InputError, match="two axes"):
        mp.plot_measured(measured, axes=[ax])
    plt.close(fig)
