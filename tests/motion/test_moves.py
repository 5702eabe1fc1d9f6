"""Ruckig point-to-point moves: limits kept, time-optimal against a closed form, straight in
motor angles, sampled as asked; drive limits from the parameter set; bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import InputError, ParameterError, WorkspaceError
from cmrobot.motion import closed_loop_torques, drive_limits, point_to_point, rating_summary


@pytest.fixture(scope="module")
def robot_d():
    return cmrobot.load("D")


def test_a_long_single_axis_move_takes_the_closed_form_time_optimal_duration(robot_d):
    """Rest-to-rest over D with cruise at v, jerk-limited ramps (v >= a^2/j and D >= v (v/a +
    a/j)): T = D/v + v/a + a/j (the textbook seven-segment profile). 1e-9 s: Ruckig solves
    the profile to machine precision."""
    limits = drive_limits(robot_d.params)
    v, a, j = limits.joint_max_speed_rad_s[0], limits.max_accel_rad_s2[0], limits.max_jerk_rad_s3[0]
    distance = np.pi
    assert v >= a**2 / j and distance >= v * (v / a + a / j)  # the closed form's case
    move = point_to_point(robot_d, np.radians([-90, 10, 40, 0]), np.radians([90, 10, 40, 0]), host=True)
    np.testing.assert_allclose(move.duration_s, distance / v + v / a + a / j, rtol=0, atol=1e-9)


def test_a_move_keeps_every_limit_is_straight_and_sampled_at_the_rate(robot_d):
    limits = drive_limits(robot_d.params)
    move = point_to_point(robot_d, np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30]), host=True, rate_hz=1000.0)
    t = move.t_s
    np.testing.assert_allclose(np.diff(t[:-1]), 1e-3, rtol=1e-9)  # 1 kHz, plus the exact end
    assert 0 < t[-1] - t[-2] <= 1e-3 + 1e-12
    a, b = np.array(move.settings["start_rad"]), np.array(move.settings["end_rad"])
    np.testing.assert_allclose(move.theta_rad[0], a, atol=1e-12)
    np.testing.assert_allclose(move.theta_rad[-1], b, atol=0)
    np.testing.assert_allclose(move.theta_dot_rad_s[[0, -1]], 0.0, atol=1e-12)
    # limits, 1e-9 relative: Ruckig's profile touches them exactly
    slack = 1 + 1e-9
    assert np.all(np.abs(move.theta_dot_rad_s) <= limits.joint_max_speed_rad_s * slack)
    assert np.all(np.abs(move.theta_ddot_rad_s2) <= limits.max_accel_rad_s2 * slack)
    jerk = np.diff(move.theta_ddot_rad_s2, axis=0) / np.diff(t)[:, None]  # mean jerk of each step <= its bound
    assert np.all(np.abs(jerk) <= limits.max_jerk_rad_s3 * slack)
    # time-optimal: the yaw (the longest move for its limits) holds its acceleration limit on a
    # plateau of the profile, which the 1 kHz samples hit
    np.testing.assert_allclose(np.abs(move.theta_ddot_rad_s2[:, 0]).max(), limits.max_accel_rad_s2[0], rtol=1e-9)
    # phase-synchronised: a straight line in motor angles (round-off of Ruckig's profiles)
    u = (b - a) / np.linalg.norm(b - a)
    off_line = (move.theta_rad - a) - np.outer((move.theta_rad - a) @ u, u)
    np.testing.assert_allclose(off_line, 0.0, atol=1e-9)
    # D's theta3 is absolute (thetaA3 + theta2): the start is motor angles of the host pose
    np.testing.assert_allclose(np.degrees(a[2]), 30.0 + 0.0, atol=1e-12)


def test_time_synchronisation_also_finishes_all_motors_together(robot_d):
    phase = point_to_point(robot_d, np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30]), host=True)
    timed = point_to_point(robot_d, np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30]), host=True, synchronization="time")
    # the same limiting axis sets the time in both modes (Ruckig's time-optimal duration)
    np.testing.assert_allclose(timed.duration_s, phase.duration_s, rtol=1e-9)


def test_the_drive_limits_and_ratings_come_from_the_parameter_set(robot_d):
    limits = drive_limits(robot_d.params)
    np.testing.assert_allclose(limits.joint_max_speed_rad_s, np.array([314.159] * 4) / np.array([81, 81, 81, 50]), rtol=1e-15)
    assert "assumed catalogue class" in cmrobot.rigid.params.DRIVE_SOURCE
    move = point_to_point(robot_d, np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30]), host=True, rate_hz=200.0)
    torques = closed_loop_torques(robot_d, move)
    summary = rating_summary(torques, limits)
    m2 = summary["M2"]
    # the shaft torque is the joint torque / ratio plus the rotor's J N theta_ddot: bounded by both
    np.testing.assert_allclose(m2["joint_peak_torque_nm"], torques.peak_torque_nm()[1], rtol=1e-15)
    k = int(np.argmax(np.abs(torques.torque_nm[:, 1])))
    assert m2["shaft_peak_torque_nm"] >= abs(torques.torque_nm[k, 1] / 81 + 1.3e-4 * 81 * move.theta_ddot_rad_s2[k, 1]) - 1e-12
    assert all(summary[f"M{i}"]["within_ratings"] for i in range(1, 5))
    with pytest.raises(ParameterError, match="motor2_peak_torque_nm"):
        cmrobot.load("D", motor2_peak_torque_nm=-1.0)


@pytest.mark.parametrize(("kwargs", "error", "named"), [
    ({"max_velocity_rad_s": [1, 1, 0, 1]}, InputError, "max_velocity_rad_s = [1, 1, 0, 1]"),
    ({"max_accel_rad_s2": [1, 1, float("nan"), 1]}, InputError, "finite numbers > 0 in rad/s^2"),
    ({"max_jerk_rad_s3": [1, 1, 1]}, InputError, "4 finite numbers"),
    ({"rate_hz": 0.0}, InputError, "rate_hz = 0.0 must be in [1, 100000] Hz"),
    ({"synchronization": "none"}, InputError, "phase, time"),
    # limits so small that the move would outlast Ruckig's range (its result code -101, which the
    # binding cannot name: was a raw ValueError traceback from `cmrobot move --set joint1_max_accel_rad_s2=1e-9`)
    ({"max_accel_rad_s2": [1e-9, 1, 1, 1]}, InputError, "acceleration [1e-09, 1.0, 1.0, 1.0] rad/s^2"),
])
def test_bad_move_input_names_the_value_and_the_range(robot_d, kwargs, error, named):
    with pytest.raises(error) as info:
        point_to_point(robot_d, np.radians([0, 0, 30, 0]), np.radians([10, 10, 40, 0]), host=True, **kwargs)
    assert named in str(info.value)


def test_a_move_to_a_pose_outside_the_workspace_is_refused(robot_d):
    with pytest.raises(WorkspaceError, match=r"host theta3 = 80.0000 deg not in \[18.03, 70.00\] deg"):
        point_to_point(robot_d, np.radians([0, 0, 30, 0]), np.radians([0, 10, 80, 0]), host=True)
