"""Inertia maps, statistics, the Table-5 comparison, and the CLI outputs."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import cmrobot
from cmrobot.cli.main import main
from cmrobot.inertia.composite import composite_inertia
from cmrobot.inertia.maps import compare_maps, inertia_map


def test_map_values_equal_single_pose_inertia(any_robot):
    imap = inertia_map(any_robot, 7, theta1_rad=0.2)
    assert imap.max_residual_m <= 1e-10
    for i, j in [(0, 0), (3, 5), (6, 6), (2, 1)]:
        single = composite_inertia(any_robot, theta_rad=imap.grid.theta_rad[i, j])
        np.testing.assert_allclose(imap.Jx_kgm2[i, j], single.Jx_kgm2, rtol=1e-10)  # closure tol 1e-10 m
        np.testing.assert_allclose(imap.Jz_kgm2[i, j], single.Jz_kgm2, rtol=1e-10)
    moving = inertia_map(any_robot, 7, theta1_rad=0.2, include_fixed=False)
    assert np.all(moving.Jx_kgm2 < imap.Jx_kgm2)


def test_motor_grid_masks_points_outside_the_host_workspace():
    robot = cmrobot.load("B")
    imap = inertia_map(robot, 9, kind="motor")
    assert np.isnan(imap.Jx_kgm2[~imap.grid.inside]).all()
    assert np.isfinite(imap.Jx_kgm2[imap.grid.inside]).all()
    i, j = np.argwhere(imap.grid.inside)[3]
    single = composite_inertia(robot, theta_rad=imap.grid.theta_rad[i, j])
    np.testing.assert_allclose(imap.Jz_kgm2[i, j], single.Jz_kgm2, rtol=1e-12)


def test_stats_and_comparison(robots):
    maps = {c: inertia_map(r, 9) for c, r in robots.items()}
    comparison = compare_maps(maps)
    for config, m in maps.items():
        s = m.stats("Jz")
        np.testing.assert_allclose(s.mean, np.nanmean(m.Jz_kgm2), rtol=1e-14)
        np.testing.assert_allclose(s.range, np.nanmax(m.Jz_kgm2) - np.nanmin(m.Jz_kgm2), rtol=1e-14)
        base = maps["A"].stats("Jx").max
        np.testing.assert_allclose(comparison.change(config, "Jx", "max"), 100 * (m.stats("Jx").max - base) / base, rtol=1e-12)
    assert comparison.change("A", "Jz", "mean") == 0.0
    with pytest.raises(cmrobot.InputError, match="baseline"):
        compare_maps(maps, baseline="Z")


def read_csv(path):
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_cli_inertia_map_outputs_recompute_from_the_csvs(tmp_path):
    assert main(["inertia-map", "--config", "all", "--grid", "6", "--out", str(tmp_path), "--quiet"]) == 0
    for name in ["summary.json", "comparison.md", "overview.png", "comparison.png"] + [f"inertia_{c}.{e}" for c in "ABCD" for e in ("csv", "png")]:
        assert (tmp_path / name).stat().st_size > 0, name
    summary = json.loads((tmp_path / "summary.json").read_text())
    tables = {c: read_csv(tmp_path / f"inertia_{c}.csv") for c in "ABCD"}
    assert list(tables["A"]) == ["theta2_deg", "theta3_host_deg", "theta3_deg", "Jx_kgm2", "Jz_kgm2"]
    np.testing.assert_allclose(tables["B"]["theta3_deg"], tables["B"]["theta2_deg"] + tables["B"]["theta3_host_deg"], rtol=1e-12)
    for q in ("Jx", "Jz"):
        base = {k: getattr(np, k)(tables["A"][f"{q}_kgm2"]) for k in ("mean", "max", "min")}
        for c in "ABCD":
            values = tables[c][f"{q}_kgm2"]
            for k in ("mean", "max", "min"):
                stat = getattr(np, k)(values)
                np.testing.assert_allclose(summary["configs"][c][q][k], stat, rtol=1e-13)
                np.testing.assert_allclose(summary["configs"][c]["change_percent"][q][k], 100 * (stat - base[k]) / base[k], rtol=1e-12, atol=1e-12)
    assert "| D |" in (tmp_path / "comparison.md").read_text()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_cli_inertia_json(capsys):
    assert main(["inertia", "--config", "C", "--theta", "10,20,30,5", "--host", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    robot = cmrobot.load("C")
    expected = composite_inertia(robot, theta_rad=np.radians([10, 20, 30, 5]), host=True)
    np.testing.assert_allclose(doc["Jx_kgm2"], expected.Jx_kgm2, rtol=1e-12)
    np.testing.assert_allclose(doc["inertia_tensor_kgm2"], expected.inertia_tensor_kgm2, rtol=1e-12)
    assert doc["include_fixed"] is True and len(doc["com_m"]) == 3 and doc["mass_kg"] > 0


def test_cli_bad_inputs(tmp_path, capsys):
    assert main(["inertia-map", "--grid", "1", "--out", str(tmp_path)]) == 2
    assert ">= 2" in capsys.readouterr().err
    assert main(["inertia", "--about-point", "0,nan,0"]) == 2
    assert "finite" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["inertia-map", "--grid", "3", "--out", str(blocker / "sub"), "--quiet"]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_generic_urdf_map_over_two_joints(tmp_path):
    import importlib.metadata

    share = importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    ur5 = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    assert main(["inertia-map", "--urdf", str(ur5), "--joints", "shoulder_lift_joint,elbow_joint", "--grid", "5",
                 "--out", str(tmp_path), "--quiet"]) == 0
    table = read_csv(tmp_path / "inertia_ur5_robot.csv")
    assert table["Jx_kgm2"].size == 25 and np.all(table["Jx_kgm2"] > 0)
    assert main(["inertia-map", "--urdf", str(ur5), "--joints", "shoulder_lift_joint,nope", "--out", str(tmp_path)]) == 2


def test_generic_map_refuses_what_it_would_silently_get_wrong(tmp_path, capsys):
    import importlib.metadata

    share = importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    ur5 = share / "example-robot-data" / "robots" / "ur_description" / "urdf" / "ur5_robot.urdf"
    cases = [
        (["--urdf", str(ur5), "--joints", "elbow_joint,elbow_joint"], "two different joints"),
        (["--joints", "elbow_joint,wrist_1_joint"], "needs --urdf"),
        (["--urdf", str(ur5), "--joints", "shoulder_lift_joint,elbow_joint", "--grid", "100000"], "exceeds"),
    ]
    for extra, match in cases:
        assert main(["inertia-map", "--out", str(tmp_path / "out"), "--quiet", *extra]) == 2
        assert match in capsys.readouterr().err
        assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("point", ["1e300,0,0", "0,-2e4,0"])
def test_a_distant_axis_point_is_refused_not_turned_into_inf(point, capsys):
    assert main(["inertia", "--about-point", point]) == 2
    assert "from the origin" in capsys.readouterr().err


def _host_poses(table) -> set:
    return set(zip(np.round(table["theta2_deg"], 9), np.round(table["theta3_host_deg"], 9)))


def test_cli_comparison_says_what_its_nodes_are(tmp_path):
    """comparison.md's first line said "over the same end-effector workspace (host-angle grid, 5 x 5,
    motor angles)" for --kind motor too, where A's and B's maps hold different poses (read here
    from their CSVs), so its changes compare statistics over different nodes. Found by reading a
    motor-grid map's comparison beside its CSVs."""
    for kind in ("motor", "host"):
        out = tmp_path / kind
        assert main(["inertia-map", "--config", "A,B", "--grid", "5", "--kind", kind, "--out", str(out), "--quiet"]) == 0
        head = (out / "comparison.md").read_text().splitlines()[0]
        same = _host_poses(read_csv(out / "inertia_A.csv")) == _host_poses(read_csv(out / "inertia_B.csv"))
        assert same == (kind == "host")
        if same:
            assert "the same end-effector workspace (host-angle grid, 5 x 5: the same poses in every configuration)" in head
        else:
            assert "host-angle" not in head and "same end-effector" not in head
            assert "motor-angle grid, 5 x 5" in head and "different poses" in head
