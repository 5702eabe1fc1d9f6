"""Bad shapers on /v1/move: a 422 naming the field and the value (not a damping ratio the
request never gave), and no mode named twice."""

from __future__ import annotations

import numpy as np
import pytest

MOVE = {"config": "A", "from_theta_rad": np.radians([0.0, 5.0, 40.0, 0.0]).tolist(),
        "to_theta_rad": np.radians([20.0, 15.0, 50.0, 5.0]).tolist(), "host": True, "rate_hz": 250.0, "rigid_only": True}


@pytest.mark.parametrize("frequencies_hz", [[1e-9], [0.01], [1e4], [5.0, 1e4]])
def test_a_frequency_the_rayleigh_damping_over_damps_is_named(client, frequencies_hz):
    """At the default damping (2 % at 5 and 60 Hz) zeta >= 1 below ~0.05 Hz and above ~3 kHz:
    the answer names shaper.frequencies_hz and the frequency (it named only a damping ratio of
    92307692 the request never gave)."""
    answer = client.post("/v1/move", json={**MOVE, "shaper": {"kind": "zv", "frequencies_hz": frequencies_hz}})
    assert answer.status_code == 422
    message = answer.json()["error"]["message"]
    assert message.startswith("shaper.frequencies_hz [") and "over-damped" in message
    assert "5.0" not in message.split("Hz")[0]  # only the over-damped frequency is named
    assert str(frequencies_hz[-1]) in message


def test_given_damping_ratios_still_decide(client):
    """With damping_ratios given, a high frequency is the user's choice (a valid 422-free design)."""
    answer = client.post("/v1/move", json={**MOVE, "shaper": {"kind": "zv", "frequencies_hz": [1e4], "damping_ratios": [0.02]}})
    assert answer.status_code == 200, answer.text


@pytest.mark.parametrize("frequencies_hz", [[5.0, 5.0], [5.0, 8.0, 5.0]])
def test_a_mode_named_twice_is_422(client, frequencies_hz):
    """It was accepted: the shaper convolved with itself, twice as long as asked."""
    answer = client.post("/v1/move", json={**MOVE, "shaper": {"kind": "zv", "frequencies_hz": frequencies_hz}})
    assert answer.status_code == 422
    error = answer.json()["error"]
    assert error["errors"][0]["field"] == "shaper.frequencies_hz" and "names a mode twice" in error["message"]
