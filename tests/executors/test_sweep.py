"""The sweep engine: blocks in order, progress, cancellation between blocks, resume from a
block store (only the missing blocks are computed, the same numbers), errors named by their
place in the whole sweep; and the inertia map on it (cancelled, then resumed, bit for bit
the map of one run)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import InputError, SweepCancelled, SweepError
from cmrobot.executors import Executor
from cmrobot.inertia.maps import inertia_map
from cmrobot.sweep import MANIFEST, BlockStore, run_sweep

CALLS: list[int] = []


def square_block(block: dict) -> dict:
    """A block's sweep: the squares of its points (module-level: picklable)."""
    CALLS.append(block["first"])
    return {"first": block["first"], "values": np.asarray(block["points"], float) ** 2}


def failing_at_four(block: dict) -> dict:
    if block["first"] == 4:
        raise ValueError("point 4 is bad")
    return square_block(block)


BLOCKS = [{"first": k, "points": [k, k + 0.5]} for k in range(7)]


@pytest.fixture(autouse=True)
def _no_calls():
    CALLS.clear()


def _values(results) -> list:
    return [(k, r["values"].tolist()) for k, r in results]


def test_the_blocks_come_in_order_with_their_results():
    plain = list(run_sweep(square_block, BLOCKS))
    assert [k for k, _ in plain] == list(range(7))
    assert _values(plain) == [(k, [k * k, (k + 0.5) ** 2]) for k in range(7)]
    reported = []
    batched = list(run_sweep(square_block, BLOCKS, on_progress=reported.append))
    assert _values(batched) == _values(plain)
    assert reported == [(k + 1) / 7 for k in range(7)]  # serial: one block per batch


def test_a_cancelled_sweep_resumes_from_its_store_computing_only_the_missing_blocks(tmp_path):
    store = BlockStore(tmp_path / "store", identity="squares v1")
    asked = []

    def cancel_after_three() -> bool:
        asked.append(len(CALLS))
        return len(CALLS) >= 3

    seen = []
    with pytest.raises(SweepCancelled, match="after 3 of 7 blocks") as info:
        for item in run_sweep(square_block, BLOCKS, cancelled=cancel_after_three, store=store):
            seen.append(item)
    assert (info.value.blocks_done, info.value.blocks_total) == (3, 7)
    assert [k for k, _ in seen] == [0, 1, 2] and CALLS == [0, 1, 2]
    assert sorted(p.name for p in store.directory.glob("block-*.pkl")) == [f"block-{k:06d}.pkl" for k in range(3)]
    CALLS.clear()
    resumed = list(run_sweep(square_block, BLOCKS, store=BlockStore(tmp_path / "store", identity="squares v1")))
    assert CALLS == [3, 4, 5, 6]  # the stored blocks are read, not computed again
    assert _values(resumed) == _values(run_sweep(square_block, BLOCKS))


def test_a_store_of_another_sweep_is_refused(tmp_path):
    list(run_sweep(square_block, BLOCKS, store=BlockStore(tmp_path, identity="squares v1")))
    assert json.loads((tmp_path / MANIFEST).read_text()) == {"identity": "squares v1", "blocks": 7}
    with pytest.raises(InputError, match="holds another sweep"):
        list(run_sweep(square_block, BLOCKS, store=BlockStore(tmp_path, identity="cubes v1")))
    with pytest.raises(InputError, match="holds another sweep"):
        list(run_sweep(square_block, BLOCKS[:5], store=BlockStore(tmp_path, identity="squares v1")))


def test_a_failing_block_is_named_by_its_place_in_the_sweep(tmp_path):
    for options in ({}, {"on_progress": lambda fraction: None}, {"store": BlockStore(tmp_path, identity="x")}):
        with pytest.raises(SweepError, match=r"squares: block 5 of 7 failed on every attempt \(3\).*ValueError: point 4 is bad") as info:
            list(run_sweep(failing_at_four, BLOCKS, desc="squares", **options))
        assert info.value.block_index == 4
    assert sorted(p.name for p in tmp_path.glob("block-*.pkl")) == [f"block-{k:06d}.pkl" for k in range(4)]


def test_an_executor_that_is_not_one_is_refused():
    with pytest.raises(InputError, match="must be a cmrobot.executors.Executor"):
        list(run_sweep(square_block, BLOCKS, executor="serial"))


def test_an_inertia_map_cancelled_then_resumed_is_the_map_of_one_run(tmp_path):
    """Bit for bit: the resumed blocks are the stored results of the same block function."""
    robot = cmrobot.load("D")
    whole = inertia_map(robot, 15, rows_per_block=2)
    fractions = []
    with pytest.raises(SweepCancelled):
        inertia_map(robot, 15, rows_per_block=2, store_dir=tmp_path, cancelled=lambda: len(fractions) >= 3,
                    on_progress=fractions.append)
    assert len(list(tmp_path.glob("block-*.pkl"))) == 3
    resumed = inertia_map(robot, 15, rows_per_block=2, store_dir=tmp_path, on_progress=fractions.append)
    np.testing.assert_array_equal(resumed.Jx_kgm2, whole.Jx_kgm2)
    np.testing.assert_array_equal(resumed.Jz_kgm2, whole.Jz_kgm2)
    assert resumed.max_residual_m == whole.max_residual_m
    assert fractions[-1] == 1.0
    with pytest.raises(InputError, match="holds another sweep"):  # another map in the same directory
        inertia_map(robot, 15, rows_per_block=3, store_dir=tmp_path)


def test_an_inertia_map_on_the_engine_keeps_the_executors_numbers(process_session):
    """The engine's batches on a process pool give the serial map (the blocks are the same)."""
    robot = cmrobot.load("B")
    serial = inertia_map(robot, 11, rows_per_block=2)
    reported = []
    pooled = inertia_map(robot, 11, rows_per_block=2, executor=process_session, on_progress=reported.append)
    np.testing.assert_array_equal(pooled.Jx_kgm2, serial.Jx_kgm2)
    np.testing.assert_array_equal(pooled.Jz_kgm2, serial.Jz_kgm2)
    assert reported[-1] == 1.0 and reported == sorted(reported)
    assert Executor("serial").parallelism == 1


def test_a_dynamics_map_cancelled_then_resumed_is_the_map_of_one_run(tmp_path):
    """Bit for bit, mechanism notes included: every pose is closed from the reference pose,
    so a block's numbers do not depend on the blocks before it."""
    from cmrobot.dynamics.maps import QUANTITIES, TRUNCATION, dynamics_map

    robot = cmrobot.load("A")
    whole = dynamics_map(robot, 3, rows_per_block=1)
    fractions = []
    with pytest.raises(SweepCancelled, match="after 1 of 3 blocks"):
        dynamics_map(robot, 3, rows_per_block=1, store_dir=tmp_path, cancelled=lambda: len(fractions) >= 1,
                     on_progress=fractions.append)
    resumed = dynamics_map(robot, 3, rows_per_block=1, store_dir=tmp_path, on_progress=fractions.append)
    for name in (*QUANTITIES, *TRUNCATION, "mechanism"):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(whole, name), err_msg=name)
    assert resumed.mechanism_notes == whole.mechanism_notes and resumed.max_residual_m == whole.max_residual_m
    assert fractions == [1 / 3, 1 / 3, 2 / 3, 1.0]
    with pytest.raises(InputError, match="holds another sweep"):  # other options, same directory
        dynamics_map(robot, 3, rows_per_block=1, n_modes=8, store_dir=tmp_path)
