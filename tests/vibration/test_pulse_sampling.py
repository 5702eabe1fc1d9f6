"""simulate_vibration / cmrobot vibration refuse a load the time step does not resolve.

The solvers see a load through its samples at the time steps (they integrate the samples'
piecewise-linear interpolation), so a rectangular pulse shorter than one step was seen as
amplitude x dt / 2 whatever its duration: ``--pulse-s 1e-9`` at the default dt 1e-4 s
printed max |Z| 0.0021 mm (exit 0) where the pulse's impulse, 5e-8 N s, gives ~4e-8 mm;
``--pulse-s 1e-5`` printed 5 times the amplitude of a step that resolves it. Found by
running the command on small and odd pulse lengths against a fine-step recomputation.
"""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.cli.main import main
from cmrobot.dynamics.vibration import PULSE_IMPULSE_RTOL, Excitation, simulate_vibration
from cmrobot.errors import InputError

HOST = np.radians([0.0, 10.0, 40.0, 0.0])


@pytest.fixture(scope="module")
def posed():
    robot = cmrobot.load("D")
    return robot, robot.solve(HOST, host=True)


@pytest.mark.parametrize("duration_s", [1e-9, 1e-5, 3e-5])
def test_a_pulse_shorter_than_the_step_is_refused(posed, duration_s):
    robot, pose = posed
    with pytest.raises(InputError, match=r"duration_s = .* s at dt_s = 0\.0001 s.*divides the pulse"):
        simulate_vibration(robot, pose, excitation=Excitation(duration_s=duration_s), dt_s=1e-4, t_end_s=0.05, extend_record=False)


def test_a_half_sine_of_too_few_steps_is_refused(posed):
    """20 steps of a half-sine: the trapezoid of its samples is (pi/40) cot(pi/40) - 1 = -0.21 % off."""
    robot, pose = posed
    expected = (np.pi / 40) / np.tan(np.pi / 40) - 1.0
    assert abs(expected) > PULSE_IMPULSE_RTOL
    with pytest.raises(InputError, match=r"half-sine pulse of duration_s = 0\.002 s .*off by 0\.206 %"):
        simulate_vibration(robot, pose, excitation=Excitation("half-sine", duration_s=2e-3), dt_s=1e-4, t_end_s=0.05,
                           extend_record=False)


def test_a_short_pulse_resolved_by_its_step_gives_the_impulse_amplitude(posed):
    """Accepted when the step divides the pulse: a 10 us pulse at dt = 1 us and a 50 us pulse
    at dt = 10 us excite the modes (>= 17 Hz, periods >= 300 times the pulse) as impulses, so
    their amplitudes are in the ratio of their impulses, 1 : 5; the first-order error of that
    (the pulse's own length against the shortest period that matters, ~5e-4 s) is below 1 %.
    The old code gave the 10 us pulse at dt = 0.1 ms the amplitude of the 50 us one."""
    robot, pose = posed
    short = simulate_vibration(robot, pose, excitation=Excitation(duration_s=1e-5), dt_s=1e-6, t_end_s=0.1, extend_record=False)
    longer = simulate_vibration(robot, pose, excitation=Excitation(duration_s=5e-5), dt_s=1e-5, t_end_s=0.1, extend_record=False)
    np.testing.assert_allclose(5 * short.metrics["z"].max_amplitude_m, longer.metrics["z"].max_amplitude_m, rtol=1e-2)


def test_the_command_line_says_so_in_one_line(tmp_path, capsys):
    out = tmp_path / "vib"
    status = main(["vibration", "--config", "D", "--theta", "0,10,40,0", "--host", "--pulse-s", "1e-9", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    assert "Traceback" not in err and err.count("\n") == 1
    assert "duration_s = 1e-09 s at dt_s = 0.0001 s" in err
    assert not out.exists()


def test_a_force_series_the_steps_do_not_resolve_is_refused_with_its_own_fix(posed):
    """A series is zero outside its times: one ending on 5 N is seen as a ramp to zero over the
    next step (+5 N x dt / 2 of impulse: 5 % of its 5e-3 N s); one sampled finer than dt is
    seen through the steps only. Both were integrated silently; the message says what to change."""
    robot, pose = posed
    ends_high = Excitation("series", series_t_s=(0.0, 1e-3), series_f_n=(5.0, 5.0))
    with pytest.raises(InputError, match=r"an impulse of 0\.00525 N s instead of 0\.005 N s.*end at zero force"):
        simulate_vibration(robot, pose, excitation=ends_high, dt_s=1e-4, t_end_s=0.05, extend_record=False)
    t = np.linspace(0.0, 2e-4, 21)  # 1e-5 s apart: finer than the step
    fine = Excitation("series", series_t_s=tuple(t), series_f_n=tuple(-50.0 * np.sin(np.pi * t / 2e-4)))
    with pytest.raises(InputError, match=r"1e-05 s apart at least.*samples on the time steps"):
        simulate_vibration(robot, pose, excitation=fine, dt_s=1e-4, t_end_s=0.05, extend_record=False)
    ends_at_zero = Excitation("series", series_t_s=(0.0, 1e-3, 1.1e-3), series_f_n=(5.0, 5.0, 0.0))
    result = simulate_vibration(robot, pose, excitation=ends_at_zero, dt_s=1e-4, t_end_s=0.05, extend_record=False)
    assert result.metrics["z"].max_amplitude_m > 0


def test_a_load_outlasting_the_longest_record_is_refused_at_once(posed):
    """A force series ending after the longest record leaves no residual to measure; it is
    refused before its samples are taken (at 1e6 s and dt 1e-4 s they would be 1e10)."""
    import time

    robot, pose = posed
    long = Excitation("series", series_t_s=(0.0, 1e-3, 1e6), series_f_n=(0.0, -50.0, 0.0))
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"lasts until 1e\+06 s.*longest record \(30 s\)"):
        simulate_vibration(robot, pose, excitation=long)
    assert time.perf_counter() - start < 5.0
