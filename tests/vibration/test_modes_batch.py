"""cmrobot.dynamics.modes_batch in-process: each pose is the single pose's answer to the last
bit, in any block, the sweep is cancellable between blocks and reports its progress, and the
batch is bounded up front."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.dynamics import natural_frequencies
from cmrobot.dynamics.modes_batch import BLOCK_POSES, MAX_POSES, modes_batch
from cmrobot.errors import InputError, SweepCancelled


@pytest.fixture(scope="module")
def robot():
    return cmrobot.load("D")


def poses(robot, n: int, seed: int) -> np.ndarray:
    ws = robot.workspace
    return ws.host_lower_rad + (ws.host_upper_rad - ws.host_lower_rad) * np.random.default_rng(seed).random((n, 4))


def test_each_pose_equals_the_single_pose_call_across_blocks(robot):
    theta = poses(robot, BLOCK_POSES + 2, seed=1)  # two blocks, the second part-filled
    theta[3, 2] = robot.workspace.host_upper_rad[2] + 0.3  # theta3 beyond its bound
    fractions = []
    batch = modes_batch(robot, theta, host=True, n_modes=5, on_progress=fractions.append)
    assert [i for i, _ in batch.errors] == [3] and "outside the workspace" in batch.errors[0][1]
    assert np.all(np.isnan(batch.frequencies_hz[3])) and np.isnan(batch.first_lateral_hz[3])
    assert fractions == pytest.approx([BLOCK_POSES / len(theta), 1.0])
    for k in (0, BLOCK_POSES - 1, BLOCK_POSES, BLOCK_POSES + 1):
        modes = natural_frequencies(robot, robot.solve(theta[k], host=True), n_modes=5)
        np.testing.assert_array_equal(batch.frequencies_hz[k], modes.frequencies_hz)  # the same calls: bit for bit
        assert batch.first_in_plane_hz[k] == modes.first_in_plane_hz() and batch.first_lateral_hz[k] == modes.first_lateral_hz()
    assert batch.n_elements == modes.n_elements and (batch.n_modes, batch.locked, batch.config) == (5, False, "D")
    np.testing.assert_array_equal(batch.host_theta_rad, theta)
    assert 0.0 <= batch.closure_residual_m < 1e-9


def test_cancelled_between_blocks(robot):
    theta = poses(robot, 3 * BLOCK_POSES, seed=2)
    with pytest.raises(SweepCancelled, match=r"after 0 of 3 blocks"):
        modes_batch(robot, theta, host=True, n_modes=1, cancelled=lambda: True)
    asked = []

    def after_one_block() -> bool:
        asked.append(True)
        return len(asked) > 1

    with pytest.raises(SweepCancelled, match=r"after 1 of 3 blocks"):
        modes_batch(robot, theta, host=True, n_modes=1, cancelled=after_one_block)


@pytest.mark.parametrize("theta, n_modes, match", [
    (np.zeros((MAX_POSES + 1, 4)), 3, f"1..{MAX_POSES} poses"),
    (np.zeros((2, 3)), 3, "poses of 4 angles"),
    ([[0.0, np.nan, 0.5, 0.0]], 3, "finite"),
    ([[0.0, 0.2, 0.5, 0.0]], 0, "n_modes = 0"),
    ([[0.0, 0.2, 0.5, 0.0]], 51, "n_modes = 51"),
])
def test_refused_up_front(robot, theta, n_modes, match):
    with pytest.raises(InputError, match=match):
        modes_batch(robot, theta, n_modes=n_modes)
