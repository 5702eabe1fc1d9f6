"""The pallet cycle solves a pattern once per linkage: what the cache gives is what solving
afresh gives, to the bit, and a changed input (linkage, pattern, gripper) is solved afresh."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from cmrobot.motion import pattern as pattern_module
from cmrobot.motion.pattern import SHIPPED_PATTERNS, pattern_from_dict, solve_pattern, solve_pattern_once
from cmrobot.rigid.cache import robot_for
from cmrobot.rigid.payload import Payload


def _small(**changes):
    """Two boxes (one row, two columns, one layer) of the shipped pallet."""
    data = {**yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text()), "rows": 1, "columns": 2, "layers": 1}
    return pattern_from_dict({**data, **changes})


def _loaded(params: dict, pattern):
    box = Payload(pattern.box_mass_kg, box_m=tuple(pattern.box_m.tolist()), name="pallet box")
    return robot_for("D", params, payload=box)


def _same(a, b) -> None:
    """Two pattern solves equal to the bit."""
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and len(a[2]) == len(b[2])
    for p, q in zip(a[2], b[2]):
        assert p.index == q.index and p.yaw_rad == q.yaw_rad
        for name in ("place_m", "above_m", "place_host_rad", "above_host_rad"):
            assert np.array_equal(getattr(p, name), getattr(q, name)), name


@pytest.fixture()
def solves(monkeypatch):
    """The robots solve_pattern_once solved afresh (an empty cache to start with)."""
    monkeypatch.setattr(pattern_module, "_SOLVED", pattern_module.OrderedDict())
    solved = []
    real = pattern_module.solve_pattern
    monkeypatch.setattr(pattern_module, "solve_pattern", lambda robot, pattern: solved.append(robot) or real(robot, pattern))
    return solved


def test_a_design_of_the_same_linkage_takes_the_cached_solve_which_is_a_fresh_one(solves):
    pattern = _small()
    shipped = _loaded({}, pattern)
    thicker = _loaded({"big_arm_h_m": 0.15, "forearm_wall_m": 0.009, "reducer_stiffness_nm_per_rad": 5e5}, pattern)
    first = solve_pattern_once(shipped, pattern)
    cached = solve_pattern_once(thicker, pattern)
    assert solves == [shipped]
    _same(cached, solve_pattern(thicker, pattern))  # afresh, for the robot that took the cached one
    _same(cached, first)
    with pytest.raises(ValueError, match="read-only"):
        cached[2][0].place_host_rad[0] = 0.0  # shared by every caller: nobody may change it
    cached[2].clear()  # the list is the caller's own
    assert len(solve_pattern_once(thicker, pattern)[2]) == 2


@pytest.mark.parametrize("change", ["forearm_length_m", "gripper_h_m", "pick_m", "yaw_deg", "approach_height_m"])
def test_a_changed_input_misses_the_cache(solves, change):
    """Another linkage, another gripper (the place poses move), another pick, yaw or
    approach height: solved afresh, and what a fresh solve gives."""
    pattern = _small()
    shipped = _loaded({}, pattern)
    solve_pattern_once(shipped, pattern)
    robot, other = shipped, pattern
    if change in ("forearm_length_m", "gripper_h_m"):
        robot = _loaded({change: float(shipped.params[change]) * 1.01}, pattern)
    else:
        data = yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text())
        moved = {"pick_m": [data["pick_m"][0] + 0.01, *data["pick_m"][1:]], "yaw_deg": data["yaw_deg"] + 1.0,
                 "approach_height_m": data["approach_height_m"] + 0.01}[change]
        other = _small(**{change: moved})
    fresh = solve_pattern_once(robot, other)
    assert solves == [shipped, robot]
    _same(fresh, solve_pattern(robot, other))
