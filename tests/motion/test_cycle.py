"""Pallet patterns and cycles: boxes where the YAML says, times that add up, settle waits,
motor ratings, bad input, and `cmrobot cycle` writing all of its report or nothing."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
import yaml

import cmrobot
from cmrobot.cli.main import main
from cmrobot.errors import CMRobotError, InputError, WorkspaceError
from cmrobot.motion import cartesian_segment, flexible_response, point_to_point
from cmrobot.motion.cycle import pallet_cycle
from cmrobot.motion.pattern import SHIPPED_PATTERNS, load_pattern, pattern_from_dict, solve_pattern
from cmrobot.rigid.kinematics import forward_kinematics
from cmrobot.rigid.payload import Payload

EXAMPLE = SHIPPED_PATTERNS["pallet_4x3x4"]


def _example_dict() -> dict:
    return yaml.safe_load(EXAMPLE.read_text())


def _small(**changes) -> dict:
    """Two boxes (one row, two columns, one layer) of the example pallet."""
    data = {**_example_dict(), "rows": 1, "columns": 2, "layers": 1}
    data.update(changes)
    return data


@functools.cache
def _small_cycle(config: str = "D"):
    return pallet_cycle(config, pattern_from_dict(_small()), residual_legs="lower", rate_hz=250.0, progress=False)


def test_example_pattern_has_48_boxes_where_the_yaml_says():
    pattern = load_pattern(EXAMPLE)
    data = _example_dict()
    assert pattern.n_boxes == 48 and pattern.source == str(EXAMPLE)
    # the last box placed (row 3, column 2, layer 3): centre at origin + (2.5 fx, 3.5 fy, 3.5 lz), the
    # footprint (fx, fy) = (ly, lx) of the box held with sides (lx, ly, lz) and placed at yaw -90 deg
    lx, ly, lz = data["box_m"]
    assert data["yaw_deg"] == -90.0
    expected = np.array(data["pallet_origin_m"]) + [2.5 * ly, 3.5 * lx, 3.5 * lz]
    assert pattern.indices()[-1] == (3, 2, 3)
    np.testing.assert_allclose(pattern.box_centres_m()[-1], expected, atol=1e-15)  # sums of three floats


@pytest.mark.parametrize("config", ["A", "D"])
def test_a13_is_at_every_place_pose_of_the_example(config):
    """Every box of the shipped pallet is reachable; A13 at each solved place pose is the
    pattern's point to 1e-9 m (the IK is solved to 1e-10 m)."""
    robot = cmrobot.load(config, payload=Payload(20.0, box_m=tuple(_example_dict()["box_m"])))
    pattern = load_pattern(EXAMPLE)
    pick, _, places = solve_pattern(robot, pattern)
    np.testing.assert_allclose(forward_kinematics(robot, pick, host=True).position_m, pattern.pick_m, atol=1e-9)
    targets = pattern.place_a13_m(robot.params)
    for place, target in zip(places, targets):
        end = forward_kinematics(robot, place.place_host_rad, host=True)
        np.testing.assert_allclose(end.position_m, target, atol=1e-9)
        assert math.isclose(end.yaw_rad, math.radians(-90.0), abs_tol=1e-9)
    # A13 above the box top by the gripper plate's underside (1.5 gripper_h_m): the box's
    # centre is where the payload's default centre of mass is
    plate = 1.5 * robot.params["gripper_h_m"]
    np.testing.assert_allclose(targets[:, 2] - pattern.box_centres_m()[:, 2], 0.5 * pattern.box_m[2] + plate, atol=1e-15)


def test_cycle_times_add_up():
    cycle = _small_cycle()
    p = cycle.pattern
    legs = sum(m.duration_s for m in cycle.moves)
    # cycle time = legs + dwells + waits (sums of the same numbers in another order: 1e-12 s)
    np.testing.assert_allclose(cycle.cycle_time_s, legs + p.n_boxes * (p.grip_dwell_s + p.release_dwell_s) + cycle.wait_s.sum(),
                               rtol=1e-12)
    np.testing.assert_allclose(cycle.cycle_time_without_waits_s, cycle.cycle_time_s - cycle.wait_s.sum(), rtol=1e-12)
    np.testing.assert_allclose(cycle.cycles_per_hour, 3600.0 / (cycle.cycle_time_s / p.n_boxes), rtol=1e-12)
    np.testing.assert_allclose(cycle.cycles_per_hour_without_waits, 3600.0 / (cycle.cycle_time_without_waits_s / p.n_boxes),
                               rtol=1e-12)
    # the whole sampled cycle spans the same time, and the legs follow each other
    np.testing.assert_allclose(cycle.t_s[-1] - cycle.t_s[0], cycle.cycle_time_s, rtol=1e-12)
    assert [m.leg for m in cycle.moves[:6]] == ["lift", "travel", "lower", "retreat", "return", "approach"]
    assert [m.loaded for m in cycle.moves[:6]] == [True, True, True, False, False, False]
    for a, b in zip(cycle.moves[:-1], cycle.moves[1:]):
        if (a.leg, b.leg) not in (("lower", "retreat"), ("approach", "lift")):  # waits and dwells there
            np.testing.assert_allclose(b.start_s, a.start_s + a.duration_s, rtol=1e-12)


def test_settle_wait_is_the_chained_lower_legs_settling_time():
    """The wait before each release is the settling time of the lower leg's flexible response
    computed here on its own, started from the vibration the travel left (itself started from
    the lift's, the lift from rest): the legs follow each other without a pause. The lower
    leg alone from rest (what the cycle waited for before) gives another wait."""
    cycle = _small_cycle()
    pattern = cycle.pattern
    robot = cmrobot.load("D", payload=Payload(pattern.box_mass_kg, box_m=tuple(pattern.box_m.tolist())))
    pick, above_pick, places = solve_pattern(robot, pattern)
    place = places[1]
    up = np.array([0.0, 0.0, pattern.approach_height_m])
    line = {"waypoints": 7, "gridpoints": 30, "rate_hz": 250.0}
    lift = cartesian_segment(robot, pattern.pick_m, pattern.pick_m + up, yaw_rad=pattern.pick_yaw_rad, host_guess_rad=pick, **line)
    travel = point_to_point(robot, above_pick, place.above_host_rad, host=True, rate_hz=250.0)
    lower = cartesian_segment(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                              **line)
    state = None
    for leg in (lift, travel):
        state = flexible_response(robot, leg, n_modes=20, initial=state).final_state
    flex = flexible_response(robot, lower, n_modes=20, initial=state)
    alone = flexible_response(robot, lower, n_modes=20)
    # the same computation in another process state: equal to round-off (1e-9 s)
    np.testing.assert_allclose(cycle.wait_s[1], flex.settle_s, atol=1e-9)
    assert abs(alone.settle_s - flex.settle_s) > 1e-3  # the travel's ringing changes the wait
    lowers = [m for m in cycle.moves if m.leg == "lower"]
    np.testing.assert_allclose(cycle.wait_s, [m.settle_s for m in lowers], rtol=0, atol=0)
    # A13 ends the lower leg on the place point (IK to 1e-10 m; continuation to 1e-9 m)
    np.testing.assert_allclose(forward_kinematics(robot, lower.theta_rad[-1]).position_m, place.place_m, atol=1e-9)
    assert len(cycle.residuals) == pattern.n_boxes
    t, d = cycle.residuals[1]
    # after the wait A13 stays within the tolerance (the wait is read on an upper envelope)
    assert t[0] == 0.0 and d.shape == t.shape and t[-1] > cycle.wait_s[1]
    assert np.all(d[t > cycle.wait_s[1]] <= cycle.tolerance_m)


def test_every_leg_chained_carries_the_ringing_through_the_dwells_and_into_the_next_box():
    """The default (residual_legs="all"): every leg's response starts from the vibration the leg before left,
    decayed analytically through the dwell in between (the settle wait and the release dwell
    after the lower leg; the grip dwell before the next lift, where the box is gripped: the
    state projected on the loaded arm's modes). The second box's wait against that chain
    written out leg by leg here: the same computation but for the retreat's waypoints (the
    cycle takes the lower leg's reversed, here they are solved afresh: IK to 1e-9 m), measured
    1.9e-7 s: 1e-6 s."""
    pattern = pattern_from_dict(_small())
    cycle = pallet_cycle("D", pattern, rate_hz=250.0, progress=False)  # the default is the complete chain
    assert cycle.settings["residual_legs"] == "all"
    loaded = cmrobot.load("D", payload=Payload(pattern.box_mass_kg, box_m=tuple(pattern.box_m.tolist())))
    empty = cmrobot.load("D")
    pick, above_pick, places = solve_pattern(loaded, pattern)
    up = np.array([0.0, 0.0, pattern.approach_height_m])
    line = {"waypoints": 7, "gridpoints": 30, "rate_hz": 250.0}
    lift = cartesian_segment(loaded, pattern.pick_m, pattern.pick_m + up, yaw_rad=pattern.pick_yaw_rad, host_guess_rad=pick, **line)
    approach = cartesian_segment(empty, pattern.pick_m + up, pattern.pick_m, yaw_rad=pattern.pick_yaw_rad,
                                 host_guess_rad=above_pick, **line)

    def chain(legs, state):
        for robot, leg in legs:
            response = flexible_response(robot, leg, n_modes=20, initial=state)
            state = response.final_state
        return response

    first, second = places
    travel = point_to_point(loaded, above_pick, first.above_host_rad, host=True, rate_hz=250.0)
    lower = cartesian_segment(loaded, first.above_m, first.place_m, yaw_rad=first.yaw_rad, host_guess_rad=first.above_host_rad,
                              **line)
    placed = chain([(loaded, lift), (loaded, travel), (loaded, lower)], None)
    np.testing.assert_allclose(cycle.wait_s[0], placed.settle_s, atol=1e-9)
    retreat = cartesian_segment(empty, first.place_m, first.above_m, yaw_rad=first.yaw_rad, host_guess_rad=first.place_host_rad,
                                **line)
    back = point_to_point(empty, first.above_host_rad, above_pick, host=True, rate_hz=250.0)
    released = placed.final_state.decayed(placed.settle_s + pattern.release_dwell_s)
    returned = chain([(empty, retreat), (empty, back), (empty, approach)], released)
    travel = point_to_point(loaded, above_pick, second.above_host_rad, host=True, rate_hz=250.0)
    lower = cartesian_segment(loaded, second.above_m, second.place_m, yaw_rad=second.yaw_rad,
                              host_guess_rad=second.above_host_rad, **line)
    placed = chain([(loaded, lift), (loaded, travel), (loaded, lower)], returned.final_state.decayed(pattern.grip_dwell_s))
    np.testing.assert_allclose(cycle.wait_s[1], placed.settle_s, rtol=0, atol=1e-6)
    assert np.all(np.isfinite([m.peak_residual_m for m in cycle.moves]))  # every leg has its response


def test_the_example_pallet_stays_within_the_motor_ratings_or_the_report_says_so():
    from cmrobot.report.cycle import cycle_markdown

    cycle = _small_cycle()
    assert cycle.within_ratings, cycle.motors
    for m in cycle.motors.values():
        assert m["shaft_peak_torque_nm"] <= m["peak_torque_nm"] and m["shaft_rms_torque_nm"] <= m["rated_torque_nm"]
    assert "**NO**" not in cycle_markdown({"D": cycle})
    # a motor 2 rated far below what the big arm needs to hold the box: flagged
    weak = pallet_cycle("D", pattern_from_dict(_small(columns=1)), params={"motor2_rated_torque_nm": 0.01},
                        residual_legs="lower", rate_hz=250.0, progress=False)
    assert not weak.within_ratings and weak.motors["M2"]["within_ratings"] is False
    text = cycle_markdown({"D": weak})
    assert "**NO**" in text and "exceeds a motor rating" in text


@pytest.mark.parametrize(("change", "words"), [
    ({"rows": None}, ["'rows'", "lacks"]),
    ({"box_m": [0.1, -0.2, 0.1]}, ["'box_m'", "[0.1, -0.2, 0.1]", "(0, 2]"]),
    ({"box_m": "big"}, ["'box_m'", "'big'"]),
    ({"approach_height_m": float("nan")}, ["'approach_height_m'", "nan", "(0, 2] m"]),
    ({"approach_height_m": 0.0}, ["'approach_height_m'", "(0, 2] m"]),
    ({"layers": 2.5}, ["'layers'", "2.5", "integer in [1, 100]"]),
    ({"grip_dwell_s": "1 s"}, ["'grip_dwell_s'", "'1 s'", "[0, 60] s"]),
    ({"yaw_deg": [0.0, 1.0, 2.0]}, ["'yaw_deg'", "2 numbers"]),
    ({"colour": "red"}, ["unknown", "'colour'"]),
    ({"rows": 100, "columns": 100, "layers": 100}, ["100 x 100 x 100 = 1000000 boxes", "MAX_PATTERN_BOXES = 1000",
                                                    "fewer rows, columns or layers"]),
    ({"rows": 11, "columns": 10, "layers": 10}, ["11 x 10 x 10 = 1100 boxes"]),
])
def test_bad_patterns_name_the_key_the_value_the_range_and_the_file(tmp_path, change, words):
    data = _small()
    for key, value in change.items():
        if value is None:
            del data[key]
        else:
            data[key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError) as info:
        load_pattern(path)
    for word in [*words, str(path)]:
        assert word in str(info.value), (word, str(info.value))


@pytest.mark.parametrize("command", [["cycle", "--config", "D"], ["shaping", "--config", "D"],
                                     ["design", "--space", "d_sections_reducers", "--evaluations", "20"]])
def test_a_pattern_of_too_many_boxes_is_refused_in_well_under_a_second(tmp_path, capsys, command):
    import time

    big = tmp_path / "big.yaml"
    big.write_text(yaml.safe_dump(_small(rows=100, columns=100, layers=100)))
    out = tmp_path / "never"
    start = time.perf_counter()
    assert main([*command, "--pattern", str(big), "--out", str(out), "--quiet"]) == 2
    elapsed_s = time.perf_counter() - start
    err = capsys.readouterr().err
    assert "1000000 boxes" in err and "MAX_PATTERN_BOXES" in err and err.count("\n") == 1, err
    assert elapsed_s < 1.0 and not out.exists()  # refused by the loader, before any robot is built (~1 s each)


def test_a_box_out_of_reach_names_the_box_and_the_joint_limit():
    # the pallet 0.5 m lower: the first box is below the lowest pose (big arm and forearm
    # both at their lower limits)
    data = _example_dict()
    data["pallet_origin_m"] = [data["pallet_origin_m"][0], data["pallet_origin_m"][1], data["pallet_origin_m"][2] - 0.5]
    robot = cmrobot.load("D")
    with pytest.raises(WorkspaceError) as info:
        solve_pattern(robot, pattern_from_dict(data))
    text = str(info.value)
    assert "box (row 0, column 0, layer 0)" in text
    assert "host theta2 at its lower limit -7.49 deg" in text and "host theta3 at its lower limit 18.03 deg" in text


def test_overload_is_refused_unless_allowed():
    with pytest.raises(InputError, match="rated"):
        pallet_cycle("D", pattern_from_dict(_small(columns=1)), payload_kg=35.0, progress=False)


def test_a_box_that_never_settles_is_an_error_not_a_nan_cycle(monkeypatch):
    """A wait that is NaN (the flexible response's "not settled within its 30 s record")
    dropped the release from the clock and made cycles/h NaN without a word. The flexible
    response is replaced by one that has not settled (at the tolerances a user can give, a
    real one settles: ln(7 mm / 1 nm) = 16 decay constants of 0.8 s fit in 30 s)."""
    import dataclasses

    import cmrobot.motion.cycle as cycle

    def unsettled(*args, **kwargs):
        return dataclasses.replace(flexible_response(*args, **kwargs), settle_s=float("nan"))

    monkeypatch.setattr(cycle, "flexible_response", unsettled)
    with pytest.raises(CMRobotError, match=r"box \(0, 0, 0\) has not settled to \+-0.0001 m within 30 s"):
        pallet_cycle("A", pattern_from_dict(_small(columns=1)), payload_kg=20.0, rate_hz=250.0, progress=False)


def test_cycle_command_writes_the_report_folder(tmp_path, capsys):
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(_small(columns=1)))
    out = tmp_path / "report"
    assert main(["cycle", "--config", "A,D", "--pattern", str(small), "--payload-kg", "20", "--out", str(out), "--quiet",
                 "--residual-legs", "lower", "--rate-hz", "250"]) == 0
    assert "wrote" in capsys.readouterr().err
    names = {p.relative_to(out).as_posix() for p in out.rglob("*")}
    assert {"report.md", "report.html", "report.json", "moves.csv", "figures/cycles_per_hour.png", "figures/place_residuals.png",
            "figures/profiles_A.png", "figures/profiles_D.png"} <= names
    doc = json.loads((out / "report.json").read_text())
    assert doc["payload_kg"] == 20.0 and set(doc["configs"]) == {"A", "D"}
    assert len(doc["configs"]["D"]["moves"]) == 6
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4 and "<img" in html
    rows = (out / "moves.csv").read_text().splitlines()
    assert rows[0].startswith("config,row,column,layer,leg") and len(rows) == 1 + 12


def test_a_failed_cycle_command_leaves_no_folder(tmp_path, capsys):
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(_small(columns=1)))
    out = tmp_path / "never"
    assert main(["cycle", "--config", "D", "--pattern", str(small), "--payload-kg", "35", "--out", str(out), "--quiet"]) == 2
    assert "rated" in capsys.readouterr().err
    broken = tmp_path / "broken.yaml"
    broken.write_text("pick_m: [0, 1.2, 1.0]\n")
    assert main(["cycle", "--config", "D", "--pattern", str(broken), "--out", str(out), "--quiet"]) == 2
    assert "lacks" in capsys.readouterr().err
    assert not out.exists() and set(tmp_path.iterdir()) == {small, broken}  # no partial folder either


def test_cycles_on_an_executor_give_the_serial_numbers():
    """One block per configuration on an executor: the same legs and waits as a cycle run
    directly (the robots are cached and their solvers reset: the numbers depend on the
    inputs only; 1e-9 s covers the closure's continuation round-off)."""
    from cmrobot.executors import Executor
    from cmrobot.motion.cycle import pallet_cycles

    direct = _small_cycle()
    blocks = pallet_cycles(["D"], direct.pattern, executor=Executor("serial"), residual_legs="lower", rate_hz=250.0,
                           progress=False)
    assert list(blocks) == ["D"]
    np.testing.assert_allclose(blocks["D"].wait_s, direct.wait_s, atol=1e-9)
    np.testing.assert_allclose([m.duration_s for m in blocks["D"].moves], [m.duration_s for m in direct.moves], atol=1e-9)
    with pytest.raises(InputError, match="rated"):  # every configuration's rating before any block runs
        pallet_cycles(["A", "D"], direct.pattern, executor=Executor("serial"), payload_kg=21.0, progress=False)


def test_a_shipped_pattern_is_found_by_its_name_anywhere(tmp_path, monkeypatch):
    """`--pattern pallet_4x3x4` works outside a checkout (the pattern is package data); a file
    of that name in the working folder wins."""
    monkeypatch.chdir(tmp_path)
    assert load_pattern("pallet_4x3x4").n_boxes == 48
    (tmp_path / "pallet_4x3x4").write_text(SHIPPED_PATTERNS["pallet_4x3x4"].read_text().replace("layers: 4", "layers: 1"))
    assert load_pattern("pallet_4x3x4").n_boxes == 12
    with pytest.raises(InputError, match="cannot read the pallet pattern 'pallet_9x9'"):
        load_pattern("pallet_9x9")


def test_progress_is_reported_per_box_and_a_cancellation_stops_between_boxes():
    """on_progress gets the boxes done after each box; cancelled() is asked before each box
    and stops the cycle with SweepCancelled naming how far it got."""
    from cmrobot.errors import SweepCancelled

    seen = []
    with pytest.raises(SweepCancelled, match="cancelled after 1 of 2 boxes") as info:
        pallet_cycle("D", pattern_from_dict(_small()), residual_legs="lower", rate_hz=250.0, progress=False,
                     on_progress=seen.append, cancelled=lambda: len(seen) >= 1)
    assert seen == [1] and (info.value.blocks_done, info.value.blocks_total) == (1, 2)
    done = []
    cycle = pallet_cycle("D", pattern_from_dict(_small()), residual_legs="lower", rate_hz=250.0, progress=False,
                         on_progress=done.append, cancelled=lambda: False)
    assert done == [1, 2]
    assert cycle.box_time_s.tolist() == _small_cycle("D").box_time_s.tolist()  # the hooks change no number


@pytest.mark.parametrize("config", ["A", "D"])
def test_every_reachable_point_is_inside_the_reach_envelope(config):
    # random host angles over the whole workspace box (theta1, theta4 too): A13 never outside
    # the sampled-and-widened envelope, and the widening is small against the arm's reach
    from cmrobot.motion.pattern import reach_envelope

    robot = cmrobot.load(config)
    envelope = reach_envelope(robot)
    lower, upper = robot.workspace.host_lower_rad, robot.workspace.host_upper_rad
    rng = np.random.default_rng(7)
    for host in lower + rng.random((200, 4)) * (upper - lower):
        end = forward_kinematics(robot, host, host=True).position_m
        assert envelope.outside(end) is None, (host, end)
    assert envelope.margin_m < 0.15 * envelope.radius_m[1]  # 11 nodes over ~50 deg: about 0.14 m of 1.44 m


def test_a_pick_far_out_of_reach_is_refused_fast_naming_the_reach():
    import time

    data = _example_dict()
    data["pick_m"] = [0.0, 8.0, 1.0]
    robot = cmrobot.load("D")
    start = time.perf_counter()
    with pytest.raises(WorkspaceError) as info:
        solve_pattern(robot, pattern_from_dict(data))
    elapsed_s = time.perf_counter() - start
    assert "the pick point" in str(info.value) and "distance from the base axis 8 m" in str(info.value)
    assert elapsed_s < 2.0  # the envelope (~0.1 s for D), not the inverse-kinematics search (~2.5 s for D before)
