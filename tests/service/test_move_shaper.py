"""/v1/move with an input shaper: the answer is the in-process shaped move, to the last bit;
a bad shaper is a 422 naming the field."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.motion import drive_limits, point_to_point
from cmrobot.shaping import design_shaper, shape_move
from cmrobot.shaping.design import modal_damping_ratio

MOVE = {"config": "A", "from_theta_rad": np.radians([0.0, 5.0, 40.0, 0.0]).tolist(),
        "to_theta_rad": np.radians([20.0, 15.0, 50.0, 5.0]).tolist(), "host": True, "rate_hz": 250.0, "n_modes": 8}


def test_shaped_move_is_the_in_process_one(client):
    body = {**MOVE, "shaper": {"kind": "zvd", "frequencies_hz": [10.3, 16.5]}}
    answer = client.post("/v1/move", json=body)
    assert answer.status_code == 200, answer.text
    doc = answer.json()
    robot = cmrobot.load("A")
    limits = drive_limits(robot.params)
    move = point_to_point(robot, MOVE["from_theta_rad"], MOVE["to_theta_rad"], host=True, rate_hz=250.0, limits=limits)
    from cmrobot.dynamics.vibration import DEFAULT_DAMPING

    shaper = design_shaper("zvd", [10.3, 16.5], modal_damping_ratio(DEFAULT_DAMPING, [10.3, 16.5]))
    shaped = shape_move(move, shaper, robot=robot, limits=limits)
    np.testing.assert_array_equal(doc["theta_rad"], shaped.trajectory.theta_rad)
    np.testing.assert_array_equal(doc["t_s"], shaped.trajectory.t_s)
    assert doc["shaping"]["delay_s"] == shaped.delay_s
    assert doc["shaping"]["shaper"]["kind"] == "ZVD*ZVD"
    assert doc["duration_s"] == pytest.approx(move.duration_s + shaped.delay_s, abs=1.0 / 250.0)
    assert doc["shaping"]["unshaped_duration_s"] == move.duration_s
    assert "residual" in doc


@pytest.mark.parametrize(("shaper", "field"), [({"kind": "xx", "frequencies_hz": [5.0]}, "kind"),
                                                ({"kind": "zv", "frequencies_hz": [0.0]}, "frequencies_hz"),
                                                ({"kind": "zv", "frequencies_hz": [5.0], "damping_ratios": [1.0]}, "damping_ratios"),
                                                ({"kind": "ei", "frequencies_hz": [5.0], "tolerable_vibration": 1.0},
                                                 "tolerable_vibration")])
def test_bad_shaper_is_422(client, shaper, field):
    answer = client.post("/v1/move", json={**MOVE, "rigid_only": True, "shaper": shaper})
    assert answer.status_code == 422
    assert field in answer.text


def test_damping_ratios_per_mode_mismatch_is_422(client):
    # two damping ratios for one frequency: refused before the move is shaped
    answer = client.post("/v1/move", json={**MOVE, "rigid_only": True,
                                           "shaper": {"kind": "zv", "frequencies_hz": [5.0], "damping_ratios": [0.01, 0.02]}})
    assert answer.status_code == 422
    assert "damping_ratios" in answer.text
