"""/v1/vibration answers with the one settling rule: the record extended until the response
settles (opt-out, capped), an absolute tolerance beside the relative one, and the record
and residual when it has not settled. Checked against the returned response itself."""

from __future__ import annotations

import numpy as np
import pytest

HOST = np.radians([0.0, 10.0, 40.0, 0.0]).tolist()
BODY = {"config": "D", "theta_rad": HOST, "host": True, "dt_s": 2e-4}


@pytest.fixture(scope="module", autouse=True)
def _warm(reference):
    """The first beam model of a process computes its sections (~20 s on a loaded 2-core
    machine): done once here, in-process, so no request meets the server's time limit."""
    from cmrobot.dynamics import simulate_vibration

    robot = reference("D")
    simulate_vibration(robot, robot.solve(HOST, host=True), t_end_s=0.05, extend_record=False)


def test_default_answer_is_settled_in_the_returned_series(client):
    response = client.post("/v1/vibration", json={**BODY, "include_response": True})
    assert response.status_code == 200, response.text
    doc = response.json()
    assert doc["settled"] and doc["settling"]["extend_record"] and doc["t_end_s"] == 2.0
    # include_response caps the record at the response it may return: 20 000 steps of 0.2 ms
    assert doc["settling"]["max_record_s"] == pytest.approx(4.0, rel=1e-12)
    t, z = np.asarray(doc["t_s"]), np.asarray(doc["z_m"])
    assert doc["record_s"] == pytest.approx(t[-1], abs=1e-9)
    m = doc["metrics"]["z"]
    after = t >= m["window_start_s"] + m["attenuation_time_s"]
    assert np.abs(z[after]).max() <= m["threshold_m"]  # within the threshold from then on
    assert t[-1] - (m["window_start_s"] + m["attenuation_time_s"]) >= 2 * m["dominant_period_s"]  # for two periods


def test_fixed_record_and_absolute_tolerance(client):
    response = client.post("/v1/vibration", json={**BODY, "t_end_s": 0.5, "extend_record": False, "settle_tolerance_m": 1e-4})
    assert response.status_code == 200, response.text
    doc = response.json()
    z = doc["metrics"]["z"]
    assert not doc["settled"] and z["settled"] is False and z["attenuation_time_s"] is None and doc["record_s"] == 0.5
    assert z["threshold_kind"] == "absolute" and z["threshold_m"] == 1e-4 and z["residual_amplitude_m"] > 1e-4


@pytest.mark.parametrize("field, value, words", [
    ("settle_tolerance_m", -1e-4, "settle_tolerance_m"),
    ("threshold_ratio", 1.5, "threshold_ratio"),
    ("max_record_s", 31.0, "max_record_s"),
    ("extend_record", "yes", "extend_record"),
])
def test_bad_settling_fields_are_named(client, field, value, words):
    response = client.post("/v1/vibration", json={**BODY, field: value})
    assert response.status_code == 422 and words in response.text


def test_a_record_cap_beyond_the_limits_is_refused_up_front(client):
    response = client.post("/v1/vibration", json={**BODY, "dt_s": 1e-4, "max_record_s": 25.0})
    assert response.status_code == 422 and "250000 time steps exceeds 200000" in response.text
    response = client.post("/v1/vibration", json={**BODY, "max_record_s": 10.0, "include_response": True})
    assert response.status_code == 422 and "include_response" in response.text
