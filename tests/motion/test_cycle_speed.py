"""The pallet cycle's shortcuts give the numbers of the long way: the quasi-Newton
continuation lands A13 on the line, a line's waypoints reused reversed are the reversed
line's own, toppra's cached closure solve gives the fresh torques, and a cycle on a process
pool gives the serial numbers."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.motion.cartesian import _ClosedLoopInverseDynamics, cartesian_segment, line_waypoints
from cmrobot.motion.limits import drive_limits
from cmrobot.motion.pattern import SHIPPED_PATTERNS, load_pattern, pattern_from_dict, solve_pattern
from cmrobot.rigid.kinematics import forward_kinematics
from cmrobot.rigid.payload import Payload


@pytest.fixture(scope="module")
def lowering():
    """Configuration D with a 20 kg box, above the last box of the shipped pallet and at it."""
    pattern = load_pattern(SHIPPED_PATTERNS["pallet_4x3x4"])
    robot = cmrobot.load("D", payload=Payload(20.0, box_m=tuple(pattern.box_m.tolist())))
    _, _, places = solve_pattern(robot, pattern)
    return robot, places[-1]


def test_the_continuation_puts_a13_on_the_line_at_every_waypoint(lowering):
    """Independent check by forward kinematics: every waypoint within the 1e-9 m the
    iteration stops at (rounded up by 1e-12 m for the closure's own round-off)."""
    robot, place = lowering
    thetas = line_waypoints(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                            waypoints=9)
    for s, theta in zip(np.linspace(0, 1, 9), thetas):
        end = forward_kinematics(robot, theta)
        np.testing.assert_allclose(end.position_m, place.above_m + s * (place.place_m - place.above_m), atol=1e-9 + 1e-12)
        assert abs(np.angle(np.exp(1j * (end.yaw_rad - place.yaw_rad)))) <= 1e-9 + 1e-12


def test_a_line_solved_the_other_way_round_has_the_same_waypoints_reversed(lowering):
    """The retreat (place -> above, empty) solved by itself lands on the lower leg's
    (above -> place, loaded) waypoints reversed: the kinematics do not depend on the payload.
    Both solutions are within 1e-9 m of the same points; the closure's Jacobian there is
    O(1) m/rad, so the angles agree to 1e-7 rad (a 100x margin on the conditioning)."""
    robot, place = lowering
    empty = cmrobot.load("D")
    down = line_waypoints(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                          waypoints=7)
    up = line_waypoints(empty, place.place_m, place.above_m, yaw_rad=place.yaw_rad, host_guess_rad=place.place_host_rad,
                        waypoints=7)
    np.testing.assert_allclose(up, down[::-1], atol=1e-7)
    # and the timed leg with the reused waypoints is the leg solved from scratch: toppra's
    # duration is continuous in the waypoints (1e-6 relative covers 1e-7 rad of 0.02 rad legs)
    direct = cartesian_segment(empty, place.place_m, place.above_m, yaw_rad=place.yaw_rad, host_guess_rad=place.place_host_rad,
                               waypoints=7, gridpoints=30, rate_hz=500.0)
    reused = cartesian_segment(empty, place.place_m, place.above_m, yaw_rad=place.yaw_rad, waypoints=7, gridpoints=30,
                               rate_hz=500.0, waypoints_rad=down[::-1])
    assert reused.duration_s == pytest.approx(direct.duration_s, rel=1e-6)
    np.testing.assert_allclose(reused.theta_rad, direct.theta_rad, atol=1e-6)


def test_toppras_torques_with_the_kept_pose_are_the_fresh_ones(lowering):
    """The kept closure solve is used only at the very same angles: asking A, B, A gives what
    a fresh evaluator gives at A (exactly: the same arithmetic on the same pose)."""
    robot, place = lowering
    limits = drive_limits(robot.params)
    thetas = line_waypoints(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                            waypoints=3)
    a, b = thetas[0], thetas[-1]
    rng = np.random.default_rng(3)
    qd, qdd = rng.normal(size=4), rng.normal(size=4)
    kept = _ClosedLoopInverseDynamics(robot, limits, a)
    kept(a, qd, qdd)
    kept(b, qd, qdd)
    again = kept(a, 2 * qd, qdd)
    fresh = _ClosedLoopInverseDynamics(robot, limits, a)(a, 2 * qd, qdd)
    np.testing.assert_array_equal(again, fresh)
    assert not np.allclose(kept(b, 2 * qd, qdd), fresh)  # the pose does matter


def test_a_cycle_on_two_processes_gives_the_serial_numbers():
    """Two configurations as blocks of a 2-process pool: the same leg times and waits as in
    this process (each worker builds its robots afresh; 1e-9 s covers the closure's
    continuation round-off)."""
    from cmrobot.executors import Executor
    from cmrobot.motion.cycle import pallet_cycle, pallet_cycles

    data = {**load_pattern(SHIPPED_PATTERNS["pallet_4x3x4"]).to_dict(), "rows": 1, "columns": 2, "layers": 1}
    for key in ("n_boxes", "source"):
        data.pop(key)
    pattern = pattern_from_dict(data)
    options = {"rate_hz": 250.0, "n_modes": 10, "progress": False}
    pooled = pallet_cycles(["A", "D"], pattern, executor=Executor("processes", workers=2), **options)
    for config in ("A", "D"):
        serial = pallet_cycle(config, pattern, **options)
        np.testing.assert_allclose([m.duration_s for m in pooled[config].moves], [m.duration_s for m in serial.moves], atol=1e-9)
        np.testing.assert_allclose(pooled[config].wait_s, serial.wait_s, atol=1e-9)
    assert pooled["A"].cycle_time_s != pytest.approx(pooled["D"].cycle_time_s, rel=1e-3)  # two different robots
