"""Inertia maps on every executor: the same numbers (1e-12) in this process, on a process
pool and on a Dask LocalCluster; a block whose loops do not close is named and nothing is
written; a worker process killed mid-map changes nothing."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

import cmrobot
from cmrobot.cli.common import executor_from_args
from cmrobot.cli.main import main
from cmrobot.errors import InputError, SweepError
from cmrobot.executors import Executor
from cmrobot.inertia.composite import composite_inertia
from cmrobot.inertia.maps import inertia_map

#: Same blocks, same code, same IEEE operations on every executor: the maps agree to the
#: last bit; 1e-12 kg m^2 (1e-14 of J ~ 10-100 kg m^2) is the bound the project promises.
SAME_ATOL_KGM2 = 1e-12

def _broken_rod() -> dict:
    """A levelling rod of A longer than its parallelogram side by 0.9 of the crank: the
    four-bar A3-A7/A10-A9 closes while |A3 A9| + crank >= rod, i.e. only for the lower big-arm
    angles of the workspace (|A3 A9| shrinks as theta2 rises)."""
    p = cmrobot.resolve_params()
    return {"lev_rod1_length_m": p["big_arm_length_m"] + 0.9 * p["leveling_crank_m"]}


BROKEN_ROD = _broken_rod()


def _first_row_that_does_not_close(robot, n: int) -> int:
    """Independently: the first row of the n x n host grid with a pose the solver cannot close
    from a cold start."""
    grid = robot.workspace.grid(n)
    for i, theta2 in enumerate(grid.axis2_rad):
        for theta3 in grid.axis3_rad:
            try:
                robot.solve([0.0, theta2, theta3, 0.0], host=True)
            except cmrobot.ClosureError:
                return i
    raise AssertionError("every pose closes: the test's rod is not broken")


def assert_same_map(actual, expected):
    np.testing.assert_array_equal(np.isnan(actual.Jx_kgm2), np.isnan(expected.Jx_kgm2))
    np.testing.assert_allclose(actual.Jx_kgm2, expected.Jx_kgm2, rtol=0, atol=SAME_ATOL_KGM2)
    np.testing.assert_allclose(actual.Jz_kgm2, expected.Jz_kgm2, rtol=0, atol=SAME_ATOL_KGM2)
    assert actual.max_residual_m == expected.max_residual_m


@pytest.mark.parametrize("config, grid, kind, rows", [("D", 21, "host", 2), ("B", 15, "motor", 3)])
def test_the_map_is_the_same_on_every_executor(robot, process_session, local_cluster_session, config, grid, kind, rows):
    r = robot(config)
    serial = inertia_map(r, grid, kind=kind, theta1_rad=0.3, rows_per_block=rows)
    assert np.isfinite(serial.Jx_kgm2[serial.grid.inside]).all()
    for i, j in np.argwhere(serial.grid.inside)[[0, 37, -1]]:  # and right: the single-pose inertia, closure tol 1e-10 m
        single = composite_inertia(r, theta_rad=serial.grid.theta_rad[i, j])
        np.testing.assert_allclose(serial.Jz_kgm2[i, j], single.Jz_kgm2, rtol=1e-10)
    for session in (process_session, local_cluster_session):
        assert_same_map(inertia_map(r, grid, kind=kind, theta1_rad=0.3, rows_per_block=rows, executor=session), serial)


def test_the_blocks_change_the_numbers_only_at_the_closure_tolerance(robot):
    r = robot("C")
    one_block = inertia_map(r, 17, rows_per_block=17)
    row_blocks = inertia_map(r, 17, rows_per_block=1)
    # each block starts cold and continues along its rows: another path to poses closed
    # to 1e-10 m, so J agrees to ~1e-10 relative
    np.testing.assert_allclose(row_blocks.Jx_kgm2, one_block.Jx_kgm2, rtol=1e-10)
    np.testing.assert_allclose(row_blocks.Jz_kgm2, one_block.Jz_kgm2, rtol=1e-10)


@pytest.mark.parametrize("kind", ["serial", "processes", "dask"])
def test_a_block_whose_loops_do_not_close_is_named(robot, process_session, local_cluster_session, kind):
    session = {"processes": process_session, "dask": local_cluster_session}.get(kind)
    r = robot("A", **BROKEN_ROD)
    first_bad = _first_row_that_does_not_close(cmrobot.load("A", **BROKEN_ROD), 21) // 3
    assert 0 < first_bad < 6  # some blocks close, some do not
    with pytest.raises(SweepError) as info:
        inertia_map(r, 21, rows_per_block=3, executor=session)
    error = info.value
    # serial meets the first failing block first, a pool whichever of the failing ones fails first
    assert error.block_index == first_bad if kind == "serial" else first_bad <= error.block_index <= 6
    first = 3 * error.block_index
    theta2_deg = np.degrees(r.workspace.grid(21).axis2_rad)
    assert error.block_label.startswith(f"configuration A, grid rows {first}-{first + 2} of 21 (counted from 0): 63 poses, "
                                        f"theta2 {theta2_deg[first]:.4f} to {theta2_deg[first + 2]:.4f} deg")
    assert error.attempts == 3 and "ClosureError: closed-loop kinematics did not converge" in str(error)


def test_the_cli_writes_nothing_when_a_block_fails(tmp_path, capsys):
    out = tmp_path / "maps"
    code = main(["inertia-map", "--config", "A", "--grid", "21", "--set", f"lev_rod1_length_m={BROKEN_ROD['lev_rod1_length_m']!r}",
                 "--out", str(out), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    # one block (the default holds 4096 nodes), named with its poses, and the pose that failed
    assert "block 1 of 1 failed on every attempt (3): configuration A, grid rows 0-20 of 21" in err
    assert err.count("\n") == 1
    # the pose it names lies on the first row that does not close (found independently)
    import re

    robot = cmrobot.load("A", **BROKEN_ROD)
    row = _first_row_that_does_not_close(robot, 21)
    named = [float(v) for v in re.search(r"deg: \[([^\]]+)\]", err).group(1).split(",")]
    np.testing.assert_allclose(named[1], np.degrees(robot.workspace.grid(21).axis2_rad[row]), atol=1e-3)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_the_cli_options_name_the_executor():
    from cmrobot.cli.main import get_argument_parser

    def executor(*options):
        return executor_from_args(get_argument_parser().parse_args(["inertia-map", *options]))

    assert executor() == Executor("serial")
    assert executor("--executor", "processes", "--workers", "3") == Executor("processes", workers=3)
    assert executor("--scheduler", "tcp://10.0.0.5:8786") == Executor("dask", scheduler="tcp://10.0.0.5:8786")
    assert executor("--executor", "dask", "--workers", "2") == Executor("dask", workers=2)


def test_workers_refuse_a_robot_they_would_rebuild_differently(process_session):
    changed = cmrobot.load("A")
    changed.params["motor2_mass_kg"] += 1.0  # the parameters no longer describe this robot's model
    with pytest.raises(SweepError, match="install the same cmrobot version on every worker"):
        inertia_map(changed, 5, executor=process_session)


def test_robots_not_from_load_map_in_serial_only(tmp_path, capsys):
    import importlib.metadata

    share = importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    path = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    ur5 = cmrobot.load_urdf(path)
    with pytest.raises(InputError, match="map it with executor 'serial'"):
        inertia_map(ur5, 3, executor=Executor("processes"))
    assert main(["inertia-map", "--urdf", str(path), "--joints", "shoulder_lift_joint,elbow_joint", "--grid", "3",
                 "--out", str(tmp_path / "ur5"), "--executor", "processes"]) == 2
    assert "--urdf maps run in this process" in capsys.readouterr().err and not (tmp_path / "ur5").exists()


def test_bad_rows_per_block(robot):
    with pytest.raises(InputError, match="rows_per_block = 0"):
        inertia_map(robot("A"), 5, rows_per_block=0)


def _parent_pid(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as handle:
        return int(handle.read().rsplit(")", 1)[1].split()[1])


def test_a_process_pool_worker_killed_mid_map_changes_nothing(robot, process_session, blocks_module, tmp_path):
    r = robot("D")
    serial = inertia_map(r, 21, rows_per_block=3)
    killed = []

    def kill_the_first_runner():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            marks = blocks_module.markers(tmp_path)
            if marks:
                pid = marks[0][0]
                assert _parent_pid(pid) == os.getpid()  # one of this test's pool workers, nothing else
                os.kill(pid, signal.SIGKILL)
                killed.append((pid, marks[0][1]))
                return
            time.sleep(0.005)

    killer = threading.Thread(target=kill_the_first_runner)
    killer.start()
    try:
        pooled = inertia_map(r, 21, rows_per_block=3, executor=blocks_module.Slowed(process_session, tmp_path, 0.2))
    finally:
        killer.join(timeout=40)
    assert killed, "no block started"
    pid, label = killed[0]
    reruns = [p for p, text in blocks_module.markers(tmp_path) if text == label and p != pid]
    assert reruns, f"the killed block ({label}) was not run again"
    assert_same_map(pooled, serial)
