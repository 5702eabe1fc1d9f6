"""One-box cycles of the same robots and pick share their pick legs (the lift with its
flexible response, the approach): the second cycle is what a fresh one gives, to the bit,
and another robot or other leg settings plan their own."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from cmrobot.design.evaluate import _one_box
from cmrobot.motion import cycle as cycle_module
from cmrobot.motion.cycle import pallet_cycle
from cmrobot.motion.pattern import SHIPPED_PATTERNS, pattern_from_dict

SETTINGS = {"residual_legs": "lower", "rate_hz": 250.0, "n_modes": 10, "progress": False}


def _boxes():
    """The first and the last box of a 2-box cut of the shipped pallet, each a one-box pattern."""
    data = {**yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text()), "rows": 1, "columns": 2, "layers": 1}
    pattern = pattern_from_dict(data)
    return _one_box(pattern, 0), _one_box(pattern, 1)


def _same(a, b) -> None:
    """Two cycles equal to the bit."""
    for name in ("wait_s", "box_time_s", "t_s", "theta_rad", "torque_nm"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert _equal(a.moves, b.moves) and _equal(a.motors, b.motors)
    for (ta, da), (tb, db) in zip(a.residuals, b.residuals):
        assert np.array_equal(ta, tb) and np.array_equal(da, db)


def _equal(x, y) -> bool:
    """Equal to the bit, NaN equal to NaN (a leg without a response has NaN residuals)."""
    if dataclasses.is_dataclass(x):
        return type(x) is type(y) and _equal(dataclasses.astuple(x), dataclasses.astuple(y))
    if isinstance(x, dict):
        return x.keys() == y.keys() and all(_equal(x[k], y[k]) for k in x)
    if isinstance(x, (tuple, list)):
        return len(x) == len(y) and all(_equal(p, q) for p, q in zip(x, y))
    if isinstance(x, (float, np.ndarray, np.floating)):
        return bool(np.array_equal(x, y, equal_nan=True))
    return x == y


@pytest.fixture()
def planned(monkeypatch):
    """The pick legs planned afresh (an empty cache to start with)."""
    monkeypatch.setattr(cycle_module, "_PICK_LEGS", cycle_module.OrderedDict())
    calls = []
    real = cycle_module._pick_legs
    monkeypatch.setattr(cycle_module, "_pick_legs", lambda *args: calls.append(args[0].rate_hz) or real(*args))
    return calls


def test_the_second_box_takes_the_first_boxs_pick_legs_which_are_fresh_ones(planned):
    first, last = _boxes()
    pallet_cycle("D", first, **SETTINGS)
    shared = pallet_cycle("D", last, **SETTINGS)
    assert len(planned) == 1
    cycle_module._PICK_LEGS.clear()
    fresh = pallet_cycle("D", last, **SETTINGS)
    assert len(planned) == 2
    _same(shared, fresh)


def test_another_robot_or_other_settings_plan_their_own_pick_legs(planned):
    first, last = _boxes()
    pallet_cycle("D", first, **SETTINGS)
    pallet_cycle("D", last, **{**SETTINGS, "rate_hz": 200.0})
    pallet_cycle("D", last, params={"forearm_wall_m": 0.009}, **SETTINGS)
    pallet_cycle("D", last, **{**SETTINGS, "n_modes": 12})
    assert planned == [250.0, 200.0, 250.0, 250.0]


def test_a_complete_chain_does_not_depend_on_a_cycle_run_before(planned):
    """With residual_legs="all" every box's lift after the first starts from the approach's
    ringing and reuses the sets of modes of the lift's first response: that first response
    must be the same (the lift from rest) whether the pick legs were planned afresh or taken
    from an earlier cycle, so the result does not depend on what ran before (to the bit)."""
    two_boxes = pattern_from_dict({**yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text()), "rows": 1, "columns": 2,
                                   "layers": 1})
    settings = {**SETTINGS, "residual_legs": "all"}
    fresh = pallet_cycle("D", two_boxes, **settings)
    again = pallet_cycle("D", two_boxes, **settings)  # the pick legs from the cache
    assert len(planned) == 1
    _same(again, fresh)
