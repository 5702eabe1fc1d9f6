"""The maps carry the payload to their workers: a loaded robot's maps are not the empty
robot's (their caches are keyed by the payload too)."""

from __future__ import annotations

import numpy as np

import cmrobot
from cmrobot.dynamics.maps import dynamics_map
from cmrobot.inertia import inertia_map
from cmrobot.rigid.payload import Payload


def test_an_inertia_map_of_a_loaded_robot_adds_m_r2_at_every_node():
    """A point mass m on A13 adds m (x^2 + y^2) of A13 to Jz at every node (by hand, from
    A13's position at each pose); 1e-9 relative: round-off of ~1e2 kg m^2 sums."""
    m = 10.0
    empty, loaded = cmrobot.load("D"), cmrobot.load("D", payload=Payload(m, offset_m=(0.0, 0.0, 0.0)))
    a, b = inertia_map(empty, 5), inertia_map(loaded, 5)
    grid = a.grid
    for i, j in zip(*np.nonzero(grid.inside)):
        p = cmrobot.forward_kinematics(empty, grid.theta_rad[i, j]).position_m
        np.testing.assert_allclose(b.Jz_kgm2[i, j] - a.Jz_kgm2[i, j], m * (p[0] ** 2 + p[1] ** 2), rtol=1e-9)


def test_a_dynamics_map_of_a_loaded_robot_is_lower_everywhere():
    """Run after the empty robot's map in the same process (its workers cached): the loaded
    robot's first in-plane frequencies must be its own, lower at every node."""
    empty, loaded = cmrobot.load("D"), cmrobot.load("D", payload=Payload(15.0))
    a, b = dynamics_map(empty, 3, progress=False), dynamics_map(loaded, 3, progress=False)
    inside = np.isfinite(a.in_plane_hz)
    assert inside.sum() >= 5
    assert np.all(b.in_plane_hz[inside] < 0.95 * a.in_plane_hz[inside])


def test_inertia_map_cli_has_a_payload_axis(tmp_path, capsys):
    import json

    from cmrobot.cli.main import main

    out = tmp_path / "maps"
    assert main(["inertia-map", "--config", "D", "--grid", "5", "--payload-kg", "0,10", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    summary = json.loads((out / "payload_summary.json").read_text())
    assert summary["payload_kg"] == [0.0, 10.0]
    assert (out / "payload_0kg" / "inertia_D.csv").is_file() and (out / "payload_10kg" / "inertia_D.csv").is_file()
    jz = {m: summary["by_payload_kg"][m]["D"]["Jz"]["mean"] for m in ("0", "10")}
    assert jz["10"] > jz["0"] + 10 * 1.0**2  # 10 kg at > 1 m from the yaw axis: > 10 kg m^2 more
    bad = tmp_path / "bad"
    assert main(["inertia-map", "--config", "D", "--grid", "5", "--payload-kg", "0,30", "--out", str(bad), "--quiet"]) == 2
    assert "rated_payload_kg = 20 kg" in capsys.readouterr().err and not bad.exists()  # nothing half-written
    assert main(["inertia-map", "--config", "D", "--grid", "5", "--payload-kg", "0,-1", "--out", str(bad), "--quiet"]) == 2
    assert "distinct finite masses >= 0 kg" in capsys.readouterr().err
    for argv in (["--payload-kg", "0", "--payload-box-m", "0.3,0.2,0.2"], ["--payload-box-m", "0.3,0.2,0.2"]):
        assert main(["inertia-map", "--config", "D", "--grid", "5", *argv, "--out", str(bad), "--quiet"]) == 2
        err = capsys.readouterr().err  # the message of `cmrobot move`: a box without a mass is refused, not ignored
        assert "--payload-box-m / --payload-offset-m need --payload-kg" in err and not bad.exists()


def test_dynamics_map_cli_takes_a_payload(tmp_path, capsys):
    import json

    from cmrobot.cli.main import main

    args = ["dynamics-map", "--config", "D", "--grid", "3", "--quiet", "--json"]
    assert main([*args, "--out", str(tmp_path / "empty")]) == 0
    empty = json.loads(capsys.readouterr().out)
    assert main([*args, "--payload-kg", "15", "--out", str(tmp_path / "loaded")]) == 0
    loaded = json.loads(capsys.readouterr().out)
    assert empty["payload"] is None and loaded["payload"]["mass_kg"] == 15.0
    hz = {name: doc["maps"]["D"]["stats"]["in_plane_hz"]["max"] for name, doc in (("empty", empty), ("loaded", loaded))}
    assert hz["loaded"] < 0.9 * hz["empty"]
