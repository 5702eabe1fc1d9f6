"""The boxes of a pallet pattern tile the pallet as they stand there: the gripper holds a box
with its sides ``box_m`` along the gripper's axes, so a box placed at yaw psi stands turned by
psi, and the grid's pitch is that footprint (the pattern used ``box_m`` as the world pitch
while the payload turned with the gripper: the shipped pallet's yaw -90 deg boxes overlapped
by 44 mm along x and gaped 44 mm along y)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import yaml

import cmrobot
from cmrobot.errors import InputError
from cmrobot.motion.pattern import SHIPPED_PATTERNS, load_pattern, pattern_from_dict, solve_pattern
from cmrobot.rigid.payload import Payload


def _world_extents_m(robot, host_rad, box_m) -> np.ndarray:
    """The held box's extents along world x, y, z [m] at a pose: its sides turned by the gripper
    frame's world rotation as Pinocchio places it (a second route beside the pattern's yaw)."""
    pose = robot.solve(host_rad, host=True)
    robot.end_effector(pose)  # places the frames of ``pose`` in robot.data
    rotation = robot.data.oMf[robot.model.getFrameId("gripper")].rotation
    return np.abs(rotation) @ np.asarray(box_m)


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_shipped_pallets_boxes_touch_and_do_not_overlap(config):
    """Every pair of boxes of the shipped pallet, each with the extents Pinocchio's gripper
    frame gives it at its solved place pose: no two overlap (by more than the place poses'
    1e-9 m), and neighbours along each grid axis touch (the centres one extent apart, to the
    extents' error from the solved yaw, within 1e-9 rad: 0.05 m x 1e-9 rad = 5e-11 m)."""
    pattern = load_pattern("pallet_4x3x4")
    robot = cmrobot.load(config, payload=Payload(20.0, box_m=tuple(pattern.box_m.tolist())))
    _, _, places = solve_pattern(robot, pattern)
    centres = pattern.box_centres_m()
    extents = np.array([_world_extents_m(robot, p.place_host_rad, pattern.box_m) for p in places])
    np.testing.assert_allclose(extents, np.broadcast_to(extents[0], extents.shape), atol=1e-10)  # one footprint
    for a, b in itertools.combinations(range(len(places)), 2):
        gap = np.abs(centres[a] - centres[b]) - 0.5 * (extents[a] + extents[b])  # < 0 along all three axes: overlap
        assert gap.max() >= -1e-9, (places[a].index, places[b].index, gap)
    by_index = {p.index: k for k, p in enumerate(places)}
    for (r, c, l), k in by_index.items():
        for axis, step in ((0, (r, c + 1, l)), (1, (r + 1, c, l)), (2, (r, c, l + 1))):
            if step in by_index:
                assert abs(centres[by_index[step]][axis] - centres[k][axis] - extents[k][axis]) <= 1e-10


def test_a_box_turned_a_quarter_is_spaced_by_its_turned_sides():
    data = yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text())
    pattern = pattern_from_dict({**data, "box_m": [0.4, 0.3, 0.25], "yaw_deg": 90.0, "rows": 2, "columns": 2, "layers": 1})
    np.testing.assert_allclose(pattern.footprint_m, [0.3, 0.4, 0.25], atol=1e-15)
    centres = pattern.box_centres_m()
    np.testing.assert_allclose(centres[1] - centres[0], [0.3, 0.0, 0.0], atol=1e-15)  # the next column
    np.testing.assert_allclose(centres[2] - centres[0], [0.0, 0.4, 0.0], atol=1e-15)  # the next row
    turned_half = pattern_from_dict({**data, "yaw_deg": [0.0, 180.0, -180.0, 0.0], "rows": 2, "columns": 2, "layers": 1})
    np.testing.assert_allclose(turned_half.footprint_m, data["box_m"], atol=1e-15)  # the same footprint: accepted


def test_boxes_of_two_footprints_are_refused_naming_the_box():
    data = yaml.safe_load(SHIPPED_PATTERNS["pallet_4x3x4"].read_text())
    with pytest.raises(InputError, match=r"box \(row 0, column 1, layer 0\) placed at yaw 0 deg stands 0.05 x 0.006 m .* "
                                         r"the first box at -90 deg 0.006 x 0.05 m: a regular grid needs one footprint"):
        pattern_from_dict({**data, "yaw_deg": [-90.0, 0.0], "rows": 1, "columns": 2, "layers": 1})
