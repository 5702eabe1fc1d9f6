"""POST /v1/scene/move: a move as one Meshcat animation whose keys are the poses the page
draws (the transforms of /v1/scene at each pose); GET /v1/patterns: the shipped patterns, as
POST /v1/cycle takes them; bad input named."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from cmrobot.motion.pattern import SHIPPED_PATTERNS

POSES = [[0.0, 0.2, 0.7, 0.0], [0.1, 0.25, 0.75, 0.05], [0.2, 0.3, 0.8, 0.1]]
TIMES = [0.0, 0.4, 0.9]


def _quaternion_matrix(xyzw) -> np.ndarray:
    x, y, z, w = xyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_the_animation_keys_are_the_drawn_poses(client):
    """Each body's clip has a key per pose at frame t * fps, and the key is the transform
    /v1/scene sends for that pose (the last one per body, as the viewer applies them in
    order): position to 1e-12 m, rotation to 1e-12 (a quaternion's round-off), unit scale."""
    answer = client.post("/v1/scene/move", json={"config": "D", "t_s": TIMES, "theta_rad": POSES, "fps": 50})
    assert answer.status_code == 200, answer.text
    doc = answer.json()
    assert doc["duration_s"] == pytest.approx(0.9, abs=1e-15)
    (command,) = doc["commands"]
    assert command["type"] == "set_animation" and command["options"] == {"play": True, "repetitions": 1}
    clips = {entry["path"]: {t["name"]: t for t in entry["clip"]["tracks"]} for entry in command["animations"]}
    for k, theta in enumerate(POSES):
        scene = client.post("/v1/scene", json={"config": "D", "theta_rad": theta, "objects": False}).json()["commands"]
        drawn = {c["path"]: np.asarray(c["matrix"], float).reshape(4, 4).T for c in scene}
        assert set(drawn) == set(clips)
        for path, matrix in drawn.items():
            tracks = clips[path]
            keys = {name: tracks[name]["keys"][k] for name in (".position", ".quaternion", ".scale")}
            assert all(key["time"] == pytest.approx(TIMES[k] * 50, abs=1e-9) for key in keys.values())
            np.testing.assert_allclose(keys[".position"]["value"], matrix[:3, 3], atol=1e-12)
            np.testing.assert_allclose(_quaternion_matrix(keys[".quaternion"]["value"]), matrix[:3, :3], atol=1e-12)
            np.testing.assert_allclose(keys[".scale"]["value"], 1.0, atol=1e-12)
    moved = [p for p, t in clips.items() if np.ptp([key["value"] for key in t[".position"]["keys"]], axis=0).max() > 1e-3]
    assert len(moved) > len(clips) / 2  # the arm moves: most bodies' keys differ


@pytest.mark.parametrize(("body", "words"), [
    ({"t_s": [0.0, 0.5], "theta_rad": POSES}, ["t_s has 2 times", "theta_rad 3 poses"]),
    ({"t_s": [0.0, 0.5, 0.5], "theta_rad": POSES}, ["increase strictly"]),
    ({"t_s": TIMES, "theta_rad": [POSES[0], POSES[1], [9.0, 0.3, 0.8, 0.1]]}, ["theta_rad[2]", "outside the workspace"]),
    ({"t_s": TIMES, "theta_rad": POSES, "fps": 0.0}, ["fps"]),
])
def test_bad_move_scenes_are_refused_by_name(client, body, words):
    answer = client.post("/v1/scene/move", json={"config": "D", **body})
    assert answer.status_code == 422
    message = answer.json()["error"]["message"]
    for word in words:
        assert word in message, (word, message)


def test_the_shipped_patterns_are_listed_as_the_cycle_job_takes_them(client):
    listed = client.get("/v1/patterns").json()
    assert [p["key"] for p in listed] == list(SHIPPED_PATTERNS)
    for entry in listed:
        assert entry["pattern"] == yaml.safe_load(SHIPPED_PATTERNS[entry["key"]].read_text())
    from cmrobot.service.models import CycleRequest

    CycleRequest.model_validate({"config": "D", "pattern": listed[0]["pattern"]})  # accepted as it is
