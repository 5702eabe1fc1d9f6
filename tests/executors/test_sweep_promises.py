"""The sweep engine's promises, on real workers: serial, a process pool and a Dask
LocalCluster (two worker processes) give the same maps bit for bit, with and without the
engine's batches (progress, store); a map resumed from its store computes only the blocks
missing there (counted); and the results are streamed: a batch is yielded before the next
one is computed (with progress, cancellation or a store), so a caller holds one batch of
results, not the whole sweep's.

Bit for bit (``assert_array_equal``): every block runs the same code on the same plain data
whatever the worker, and a dynamics-map pose is closed from the reference pose, not from its
neighbour, so nothing depends on where or after what a block ran."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
from cmrobot.dynamics import maps as dynamics_maps
from cmrobot.dynamics.maps import QUANTITIES, TRUNCATION, dynamics_map
from cmrobot.errors import SweepCancelled
from cmrobot.inertia.maps import inertia_map
from cmrobot.sweep import BlockStore, run_sweep

DYNAMICS_ARRAYS = (*QUANTITIES, *TRUNCATION, "mechanism")
CALLS: list[int] = []


def _square(block: int) -> int:
    CALLS.append(block)
    return block * block


def test_results_are_streamed_a_batch_at_a_time():
    """With progress reported (or a cancellation or a store) the blocks run in batches of
    the executor's parallelism (serially: one block): when the first result arrives only its
    batch has been computed, and a caller folding results as they come holds one batch."""
    CALLS.clear()
    reported = run_sweep(_square, range(20), on_progress=lambda fraction: None)
    assert next(reported) == (0, 0) and CALLS == [0]
    assert list(reported) == [(k, k * k) for k in range(1, 20)]


def test_maps_are_the_same_on_every_executor(process_session, local_cluster_session, tmp_path):
    """Inertia (a motor grid with masked nodes) and dynamics maps: serial, processes and
    Dask, plain and through the engine's batches with a store, equal to the last bit."""
    inertia_robot, dynamics_robot = cmrobot.load("B"), cmrobot.load("D")
    inertia_serial = inertia_map(inertia_robot, 13, kind="motor", rows_per_block=2)
    dynamics_serial = dynamics_map(dynamics_robot, 4, rows_per_block=1)
    assert not inertia_serial.grid.inside.all()  # the mask travels too
    for name, session in (("processes", process_session), ("dask", local_cluster_session)):
        for batched in (False, True):
            extra = {"store_dir": tmp_path / f"{name}-{batched}-inertia", "on_progress": lambda f: None} if batched else {}
            other = inertia_map(inertia_robot, 13, kind="motor", rows_per_block=2, executor=session, **extra)
            np.testing.assert_array_equal(other.Jx_kgm2, inertia_serial.Jx_kgm2)
            np.testing.assert_array_equal(other.Jz_kgm2, inertia_serial.Jz_kgm2)
            assert other.max_residual_m == inertia_serial.max_residual_m
            extra = {"store_dir": tmp_path / f"{name}-{batched}-dynamics", "on_progress": lambda f: None} if batched else {}
            other = dynamics_map(dynamics_robot, 4, rows_per_block=1, executor=session, **extra)
            for quantity in DYNAMICS_ARRAYS:
                np.testing.assert_array_equal(getattr(other, quantity), getattr(dynamics_serial, quantity),
                                              err_msg=f"{name} {quantity}")
            assert other.max_residual_m == dynamics_serial.max_residual_m
            assert other.settings["executor"] == name


def test_a_resumed_dynamics_map_computes_only_the_missing_blocks(tmp_path, monkeypatch):
    """Cancelled after 2 of 4 blocks, then resumed: 2 + 2 blocks computed in all (counted at
    the block function), and the map is the one of a single run, bit for bit."""
    robot = cmrobot.load("C")
    whole = dynamics_map(robot, 4, rows_per_block=1)
    computed = []
    block_function = dynamics_maps._map_block

    def counted(block):
        computed.append(float(block["theta_rad"][0][1]))
        return block_function(block)

    monkeypatch.setattr(dynamics_maps, "_map_block", counted)
    with pytest.raises(SweepCancelled, match="after 2 of 4 blocks"):
        dynamics_map(robot, 4, rows_per_block=1, store_dir=tmp_path, cancelled=lambda: len(computed) >= 2)
    first_run = list(computed)
    resumed = dynamics_map(robot, 4, rows_per_block=1, store_dir=tmp_path)
    assert len(first_run) == 2 and len(computed) == 4
    theta2 = robot.workspace.grid(4).theta_rad[:, 0, 1]
    assert computed[2:] == theta2[2:].tolist()  # the blocks not stored, and only they
    for quantity in DYNAMICS_ARRAYS:
        np.testing.assert_array_equal(getattr(resumed, quantity), getattr(whole, quantity), err_msg=quantity)
    again = dynamics_map(robot, 4, rows_per_block=1, store_dir=tmp_path)  # everything stored: nothing computed
    assert len(computed) == 4
    np.testing.assert_array_equal(again.lateral_hz, whole.lateral_hz)


def test_a_store_holds_every_block_of_a_finished_map(tmp_path):
    robot = cmrobot.load("A")
    inertia_map(robot, 9, rows_per_block=2, store_dir=tmp_path)
    stored = BlockStore(tmp_path, "unused").directory.glob("block-*.pkl")
    assert len(list(stored)) == 5  # 9 rows in blocks of 2
