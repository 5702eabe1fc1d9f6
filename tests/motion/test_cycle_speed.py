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


def _boxes(*, columns: int):
    """The shipped pallet cut down to one row, ``columns`` columns and one layer."""
    import yaml

    data = yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text())
    return pattern_from_dict({**data, "rows": 1, "columns": columns, "layers": 1})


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


@pytest.mark.parametrize("kind", ["processes", "auto"])
def test_a_cycle_on_two_processes_gives_the_serial_numbers(kind, request):
    """Two configurations as blocks of a 2-process pool, or of this process and a worker
    (``auto``, the command's default; its worker surely runs one): the same leg times and waits
    as in this process (each worker builds its robots afresh; 1e-9 s covers the closure's
    continuation round-off)."""
    if kind == "auto":
        request.getfixturevalue("auto_worker_first")
    from cmrobot.executors import Executor
    from cmrobot.motion.cycle import pallet_cycle, pallet_cycles

    pattern = _boxes(columns=2)
    options = {"rate_hz": 250.0, "n_modes": 10, "progress": False}
    pooled = pallet_cycles(["A", "D"], pattern, executor=Executor(kind, workers=2), **options)
    for config in ("A", "D"):
        serial = pallet_cycle(config, pattern, **options)
        np.testing.assert_allclose([m.duration_s for m in pooled[config].moves], [m.duration_s for m in serial.moves], atol=1e-9)
        np.testing.assert_allclose(pooled[config].wait_s, serial.wait_s, atol=1e-9)
    assert pooled["A"].cycle_time_s != pytest.approx(pooled["D"].cycle_time_s, rel=1e-3)  # two different robots


@pytest.mark.parametrize(("option", "value", "words"), [
    ("tolerance_m", float("nan"), ["tolerance_m = nan", "[1e-09, 1] m"]),
    ("tolerance_m", -1e-4, ["tolerance_m = -0.0001", "[1e-09, 1] m"]),
    ("rate_hz", 0.0, ["rate_hz = 0.0", "[10, 10000] Hz"]),
    ("n_modes", 0, ["n_modes = 0", "integer in [1, 200]"]),
    ("gridpoints", 2.5, ["gridpoints = 2.5", "integer in [10, 10000]"]),
    ("residual_legs", "some", ["'some'", "all, lower"]),
])
def test_bad_cycle_settings_are_refused_before_any_work(option, value, words, monkeypatch):
    """Refused by name, value and range before a robot is built (robot_for is never called)."""
    from cmrobot.errors import InputError
    from cmrobot.motion import cycle

    def never(*args, **kwargs):
        raise AssertionError("a robot was built before the settings were checked")

    monkeypatch.setattr("cmrobot.rigid.cache.robot_for", never)
    pattern = load_pattern(SHIPPED_PATTERNS["pallet_4x3x4"])
    for run in (lambda: cycle.pallet_cycle("D", pattern, progress=False, **{option: value}),
                lambda: cycle.pallet_cycles(["A", "D"], pattern, progress=False, **{option: value})):
        with pytest.raises(InputError) as info:
            run()
        for word in words:
            assert word in str(info.value), (word, str(info.value))


def test_the_cycle_command_refuses_a_nan_tolerance_in_one_line_and_writes_nothing(tmp_path, capsys):
    from cmrobot.cli.main import main

    out = tmp_path / "never"
    assert main(["cycle", "--config", "D", "--pattern", "pallet_4x3x4", "--tolerance-m", "nan", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "tolerance_m = nan" in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_an_overload_is_computed_when_allowed():
    """25 kg on a 20 kg rating: refused, and with allow_overload a cycle whose box is 25 kg."""
    from cmrobot.errors import InputError
    from cmrobot.motion.cycle import pallet_cycle

    pattern = _boxes(columns=1)
    with pytest.raises(InputError, match="rated"):
        pallet_cycle("D", pattern, payload_kg=25.0, rate_hz=250.0, progress=False)
    heavy = pallet_cycle("D", pattern, payload_kg=25.0, allow_overload=True, rate_hz=250.0, n_modes=10, progress=False)
    assert heavy.payload_kg == 25.0 and heavy.settings["payload"]["mass_kg"] == 25.0


def test_the_cycles_toppra_grid_costs_under_one_percent_of_the_time_optimal_leg(lowering):
    """The cycle's straight legs use 30 toppra gridpoints (cartesian_segment's default is 100):
    the lower leg of the shipped pallet's last box takes at most 1 % longer than on a 400-point
    grid (toppra's grid discretisation is conservative: a finer grid is never slower, and the
    durations converge from above; measured +0.4 % for D). 1 % is the bar: a cycle time's
    share of the grid, well under the settle waits' spread between configurations."""
    import inspect

    from cmrobot.motion.cycle import pallet_cycle

    robot, place = lowering
    gridpoints = inspect.signature(pallet_cycle).parameters["gridpoints"].default
    thetas = line_waypoints(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                            waypoints=7)

    def duration(points: int) -> float:
        return cartesian_segment(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, waypoints=7, gridpoints=points,
                                 rate_hz=500.0, waypoints_rad=thetas).duration_s

    coarse, fine = duration(gridpoints), duration(400)
    assert fine <= coarse * (1 + 1e-9) and coarse <= 1.01 * fine


def test_the_batched_torque_constraint_is_toppras_per_gridpoint_one(lowering):
    """The straight legs' torque constraint evaluates every gridpoint in one batch; toppra's
    own JointTorqueConstraint calling the per-gridpoint Pinocchio evaluator three times per
    gridpoint gives the same coefficients a, b, c (to 1e-8 of the largest torque: the batched
    dynamics match Pinocchio's RNEA to 1e-9 relative, and the poses closed by one continuation
    sweep instead of per gridpoint Newton differ by the 1e-10 m closure tolerance), and the
    same timed leg."""
    import toppra as ta
    import toppra.constraint as constraint

    from cmrobot.motion.cartesian import _batched_torque_constraint

    robot, place = lowering
    limits = drive_limits(robot.params)
    thetas = line_waypoints(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                            waypoints=7)
    path = ta.SplineInterpolator(np.linspace(0, 1, 7), thetas, bc_type="not-a-knot")
    grid = np.linspace(0.0, 1.0, 31)
    tau = limits.joint_peak_torque_nm
    reference = constraint.JointTorqueConstraint(_ClosedLoopInverseDynamics(robot, limits, thetas[0]),
                                                 np.column_stack([-tau, tau]), np.zeros(4))
    batched = _batched_torque_constraint(robot, limits, thetas[0])
    want, got = reference.compute_constraint_params(path, grid), batched.compute_constraint_params(path, grid)
    scale = float(np.abs(want[2]).max())
    assert scale > 1.0  # the gravity torques of a 20 kg box are tens of N m: a real comparison
    for w, g in zip(want[:3], got[:3]):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-8 * scale)
    np.testing.assert_array_equal(got[3], want[3])
    np.testing.assert_array_equal(got[4], want[4])
    # the leg timed by toppra with either constraint (the rest of the problem the same)
    import toppra.algorithm as algo

    def duration(torque) -> float:
        v, a = limits.joint_max_speed_rad_s, limits.max_accel_rad_s2
        cons = [constraint.JointVelocityConstraint(np.column_stack([-v, v])),
                constraint.JointAccelerationConstraint(np.column_stack([-a, a])), torque]
        return float(algo.TOPPRA(cons, path, gridpoints=grid, parametrizer="ParametrizeConstAccel").compute_trajectory(0, 0).duration)

    assert duration(batched) == pytest.approx(duration(reference), rel=1e-8)


def test_forward_kinematics_by_continuation_is_the_cold_start_one(lowering):
    """follow() closes each forward kinematics from the iterate's pose instead of the cold
    start: A13's position agrees with the cold-start forward kinematics to 1e-11 m (both
    Newton solves stop at 1e-2 of the 1e-10 m closure tolerance; a 10x margin for the lever
    from the closure gap to A13) and the yaw to 1e-10 rad (a 1e-12 m gap across a link of a
    few cm turns it by some 1e-11 rad; 1e-10 is 10x under the 1e-9 rad follow() stops at),
    over a 0.05 rad step (the largest follow() takes)."""
    from cmrobot.motion.cartesian import _end_point

    robot, place = lowering
    near = robot.solve(place.above_host_rad, host=True)
    for step in (np.array([0.05, -0.05, 0.05, 0.05]), np.array([1e-6, 0, 0, 0])):
        position, yaw, _ = _end_point(robot, place.above_host_rad + step, near)
        cold = forward_kinematics(robot, place.above_host_rad + step, host=True)
        np.testing.assert_allclose(position, cold.position_m, rtol=0, atol=1e-11)
        assert abs(yaw - cold.yaw_rad) <= 1e-10


def test_a_box_out_of_reach_on_a_pool_is_the_workers_own_workspace_error(monkeypatch):
    """With an executor the workspace checks run in the workers (in parallel, not serially
    in the parent first: the parent's solve_pattern is never called), and a box out of reach
    comes back as the WorkspaceError naming the box (not a SweepError after the executor's
    retries, which are for lost workers); no cycle is returned."""
    import yaml

    from cmrobot.errors import WorkspaceError
    from cmrobot.executors import Executor
    from cmrobot.motion.cycle import pallet_cycles

    data = yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text())
    origin = data["pallet_origin_m"]
    data = {**data, "rows": 1, "columns": 1, "layers": 1, "pallet_origin_m": [origin[0], origin[1], origin[2] - 0.5]}
    def never(*args, **kwargs):
        raise AssertionError("the parent solved the pattern")

    monkeypatch.setattr("cmrobot.motion.cycle.solve_pattern", never)
    monkeypatch.setattr("cmrobot.motion.pattern.solve_pattern", never)  # what pallet_cycle's solve_pattern_once calls
    with pytest.raises(WorkspaceError, match=r"box \(row 0, column 0, layer 0\)"):
        pallet_cycles(["A", "D"], pattern_from_dict(data), executor=Executor("processes", workers=2),
                      rate_hz=250.0, n_modes=10, progress=False)
