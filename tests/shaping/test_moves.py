"""Shaped moves: the residual the project's own flexible response gives for a shaped move
against the closed-form V(omega, zeta), and the limits re-checked after shaping.

The single-mode system: configuration A's beam model (``flexible_response(n_modes=1)``: one
damped mode, exactly -- modal superposition on one mode, integrated exactly for a
piecewise-linear load, closed-form free decay), driven by a tiny rest-to-rest move of
theta2 (a quintic of 1e-6 rad). Why this makes the comparison exact:

* the response is linear in the move to first order; the move's loads are
  ``J(theta) theta_ddot + (terms in theta_dot^2) + gravity(theta)``, whose nonlinear parts are
  O(amplitude) relative: 7.7e-7 of the unshaped residual at 1e-4 rad, 2e-9 at 1e-6 rad
  (measured), below the round-off of subtracting the static gravity sag from the
  deflection (which grows as the move shrinks: 3e-7 at 1e-8 rad);
* the flexible response is time-invariant on its sampling grid (exact propagator per step),
  so with impulse times on the grid (the sampling step chosen as T_d / 80 of the design)
  the shaped response is exactly sum A_i y(t - t_i) and its residual amplitude at the
  shaped move's end is exactly V |Z_unshaped|;
* the amplitude is read from the record: a single damped mode's free decay is
  Re(Z exp(s t)) with s from the mode's frequency and Rayleigh damping, fitted by least
  squares (what the fit leaves is round-off, < 1e-7 of the signal).

So |A_shaped - V A_unshaped| <= 1e-6 A_unshaped (the issue's bar) holds with three orders of
margin. Off the design point (the mode at 0.8, 0.95, 1.05, 1.2 x the design frequency) the
same comparison holds. An EI shaper's damped impulse times are not on any grid: the
convolution interpolates linearly between samples, which is exactly a sequence of 2N
impulses on the grid; its V is matched to 1e-6, and the nominal V within the interpolation
bound sum |A_i| (omega dt)^2 / 8.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmrobot.errors import ShapingError
from cmrobot.motion.limits import drive_limits
from cmrobot.motion.trajectory import Trajectory
from cmrobot.shaping import ei, impulse_sequence, residual_vibration, zv, zvd
from cmrobot.shaping.moves import shape_move

#: The issue's bar: shaped residual against V x unshaped, relative to the unshaped amplitude.
BAR = 1e-6
#: Move amplitude [rad]: linearisation error ~1e-2 x this, round-off ~3e-15 / this.
EPSILON_RAD = 1e-6


@pytest.fixture(scope="module")
def single_mode():
    from cmrobot.dynamics.vibration import DEFAULT_DAMPING
    from cmrobot.motion import flexible_response
    from cmrobot.rigid.cache import robot_for

    robot = robot_for("A", {})
    start = robot.workspace.from_host(np.radians([0.0, 15.0, 45.0, 0.0]))
    probe = flexible_response(robot, _quintic(start, 1e-3, 0.2), n_modes=1, residual_s=0.2)
    f1 = float(probe.frequencies_hz[0])
    return robot, start, f1, float(DEFAULT_DAMPING.ratio_at_hz(f1)), DEFAULT_DAMPING


def _quintic(start, dt_s, duration_s, amplitude_rad=EPSILON_RAD):
    n = int(round(duration_s / dt_s))
    duration = n * dt_s
    t = dt_s * np.arange(n + 1)
    s = t / duration
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    v = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    a = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    d = np.array([0.0, amplitude_rad, 0.0, 0.0])
    return Trajectory("A", t, start + np.outer(p, d), np.outer(v, d), np.outer(a, d), {"planner": "test quintic"})


def _amplitude(response, f_hz, damping) -> float:
    """|Z| of the single mode's free decay Re(Z exp(s tau)) after the move (least squares)."""
    k = (2 * math.pi * f_hz) ** 2
    sigma = 0.5 * (damping.alpha_per_s + damping.beta_s * k)
    wd = math.sqrt(k - sigma**2)
    after = response.t_s >= response.move_end_s - 1e-12
    tau = response.t_s[after] - response.move_end_s
    y = response.deflection_m[after]
    e = np.exp((-sigma + 1j * wd) * tau)
    basis = np.stack([e.real, -e.imag], axis=1)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    # one mode, exactly: the fit leaves only the round-off of subtracting the ~1 mm gravity sag
    # (~1e-18 m) from a ~1e-9 m deflection, far below the bar
    np.testing.assert_allclose(basis @ coef, y, rtol=0, atol=1e-7 * np.abs(y).max())
    return float(np.sqrt((coef**2).sum()))


def _ratio(single_mode, shaper, dt_s):
    from cmrobot.motion import flexible_response

    robot, start, f1, _, damping = single_mode
    move = _quintic(start, dt_s, 0.2)
    unshaped = _amplitude(flexible_response(robot, move, n_modes=1, residual_s=0.5), f1, damping)
    shaped_move = shape_move(move, shaper, limits=drive_limits(robot.params))
    shaped = _amplitude(flexible_response(robot, shaped_move.trajectory, n_modes=1, residual_s=0.5), f1, damping)
    return shaped, unshaped, shaped_move


@pytest.mark.parametrize("design", [zv, zvd])
@pytest.mark.parametrize("ratio", [1.0, 0.8, 0.95, 1.05, 1.2])
def test_shaped_move_residual_is_the_closed_form(single_mode, design, ratio):
    _, _, f1, zeta, _ = single_mode
    shaper = design(f1 / ratio, damping_ratio=zeta)  # the mode at `ratio` x the design frequency
    dt = shaper.times_s[1] / 40  # impulse times on the sampling grid
    shaped, unshaped, move = _ratio(single_mode, shaper, dt)
    v = float(residual_vibration(shaper, f1, zeta))
    assert abs(shaped - v * unshaped) <= BAR * unshaped
    assert move.delay_s == pytest.approx(shaper.duration_s, abs=1e-12)


def _on_grid(shaper, dt_s):
    """The impulses shape_reference's linear interpolation applies: each split onto its two samples."""
    shifts = shaper.times_s / dt_s
    whole = np.floor(shifts + 1e-9)
    frac = np.clip(shifts - whole, 0.0, None)
    times = np.concatenate([whole, whole + 1]) * dt_s
    amps = np.concatenate([shaper.amplitudes * (1 - frac), shaper.amplitudes * frac])
    order = np.argsort(times, kind="stable")
    return impulse_sequence(times[order], amps[order])


@pytest.mark.parametrize("ratio", [1.0, 0.8, 1.2])
def test_ei_shaped_move_off_the_grid(single_mode, ratio):
    _, _, f1, zeta, _ = single_mode
    shaper = ei(f1 / ratio, damping_ratio=zeta, tolerable_vibration=0.05)
    dt = 1e-3
    shaped, unshaped, _ = _ratio(single_mode, shaper, dt)
    assert abs(shaped - float(residual_vibration(_on_grid(shaper, dt), f1, zeta)) * unshaped) <= BAR * unshaped
    bound = np.abs(shaper.amplitudes).sum() * (2 * math.pi * f1 * dt) ** 2 / 8
    assert abs(shaped / unshaped - float(residual_vibration(shaper, f1, zeta))) <= bound


def _ptp(robot):
    from cmrobot.motion import point_to_point

    return point_to_point(robot, np.radians([0.0, 5.0, 40.0, 0.0]), np.radians([30.0, 20.0, 55.0, 10.0]), host=True,
                          rate_hz=500.0)


def test_positive_shaper_keeps_the_move_within_its_limits(robots):
    robot = robots["A"]
    move = _ptp(robot)
    shaped = shape_move(move, zvd(4.0, damping_ratio=0.02), robot=robot)
    t = shaped.trajectory
    np.testing.assert_allclose(t.theta_rad[-1], move.theta_rad[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(t.theta_dot_rad_s[-1], 0.0, atol=1e-12)
    assert t.duration_s == pytest.approx(move.duration_s + shaped.delay_s, abs=2.0 / 500)
    assert shaped.delay_s >= zvd(4.0, damping_ratio=0.02).duration_s - 1e-12
    # a convex combination of samples: no peak speed or acceleration above the unshaped ones
    for i in range(4):
        assert np.abs(t.theta_dot_rad_s[:, i]).max() <= np.abs(move.theta_dot_rad_s[:, i]).max() * (1 + 1e-12)
        assert np.abs(t.theta_ddot_rad_s2[:, i]).max() <= np.abs(move.theta_ddot_rad_s2[:, i]).max() * (1 + 1e-12)
    limits = drive_limits(robot.params)
    for i, row in enumerate(shaped.peaks.values()):
        assert row["shaft_speed_rad_s"] <= limits.max_speed_rad_s[i] * (1 + 1e-6)
        assert row["shaft_torque_nm"] <= limits.peak_torque_nm[i] * (1 + 1e-6)


def test_negative_impulse_over_the_limits_is_refused_or_stretched(robots):
    robot = robots["A"]
    move = _ptp(robot)
    # a shaper with a negative impulse doubles the move's first half: speeds beyond the drives
    over = impulse_sequence([0.0, 0.05], [2.0, -1.0])
    with pytest.raises(ShapingError, match=r"motor M\d's .*> limit"):
        shape_move(move, over, robot=robot)
    stretched = shape_move(move, over, robot=robot, stretch=True)
    assert stretched.stretch > 1.0
    limits = drive_limits(robot.params)
    for i, row in enumerate(stretched.peaks.values()):
        assert row["shaft_speed_rad_s"] <= limits.max_speed_rad_s[i] * (1 + 1e-6)
        assert row["joint_accel_rad_s2"] <= limits.max_accel_rad_s2[i] * (1 + 1e-6)


def test_bad_shaped_moves(robots):
    robot = robots["A"]
    move = _ptp(robot)
    with pytest.raises(ShapingError, match="max_delay_s"):
        shape_move(move, zvd(2.0), robot=robot, max_delay_s=0.1)
    with pytest.raises(ShapingError, match="max_delay_s"):
        shape_move(move, zvd(2.0), robot=robot, max_delay_s=float("nan"))
    with pytest.raises(ShapingError, match="must be a Shaper"):
        shape_move(move, [0.0, 0.1], robot=robot)
    with pytest.raises(ShapingError, match="robot or its drive limits"):
        shape_move(move, zv(4.0))
    moving = Trajectory("A", move.t_s[:50], move.theta_rad[:50], move.theta_dot_rad_s[:50], move.theta_ddot_rad_s2[:50])
    with pytest.raises(ShapingError, match="not at rest at its end"):
        shape_move(moving, zv(4.0), robot=robot)


def test_the_stretch_aims_at_the_bound_a_violation_is_judged_by(robots):
    """A limit the unshaped move already exceeded binds only at the unshaped move's peak (it
    may not get worse): the stretch must aim at that bound. Aiming at the nominal limit (the
    old value / limit) slowed such a move by twice what it needed here."""
    import dataclasses

    robot = robots["A"]
    move = _ptp(robot)
    nominal = drive_limits(robot.params)
    loose = dataclasses.replace(nominal, max_speed_rad_s=nominal.max_speed_rad_s * 1e6, max_accel_rad_s2=np.full(4, 1e12),
                                max_jerk_rad_s3=np.full(4, 1e15), peak_torque_nm=np.full(4, 1e9))
    shaper = impulse_sequence([0.0, 0.3], [1.5, -0.5])  # a negative impulse: peaks above the unshaped ones
    unshaped = np.abs(move.theta_dot_rad_s).max(axis=0) * nominal.reducer_ratio
    shaped = np.array([row["shaft_speed_rad_s"] for row in shape_move(move, shaper, limits=loose).peaks.values()])
    moving = unshaped > 1e-9 * unshaped.max()
    needed = float(np.max(shaped[moving] / unshaped[moving]))
    assert needed > 1.05
    # the drives' speed limit at half the unshaped move's peaks: the unshaped move already exceeds it twice over
    tight = dataclasses.replace(loose, max_speed_rad_s=np.where(moving, 0.5 * unshaped, nominal.max_speed_rad_s))
    stretched = shape_move(move, shaper, limits=tight, stretch=True)
    # speed scales exactly as 1 / stretch; the Hermite resampling of the stretched move moves
    # the peak by < 1e-3 (one more step of 1e-3 at most): the stretch is what is needed, to 0.5 %
    assert needed <= stretched.stretch * (1 + 1e-6) and stretched.stretch <= needed * 1.005
    for i, row in enumerate(stretched.peaks.values()):
        assert row["shaft_speed_rad_s"] <= max(tight.max_speed_rad_s[i], unshaped[i]) * (1 + 1e-6)
