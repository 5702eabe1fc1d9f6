"""Dynamics maps with a payload axis: each map is the map of the loaded robot itself (bit
for bit, through cmrobot.load rather than the cache); a payload is mass only, so the static
compliance does not move and every natural frequency falls as the mass grows; every
payload's rating is checked before any map; the CLI writes one map per configuration and
payload in one folder with one summary."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cmrobot
from cmrobot.dynamics import payload_maps
from cmrobot.dynamics.maps import QUANTITIES, TRUNCATION, dynamics_map
from cmrobot.dynamics.payload_maps import dynamics_maps_by_payload, payload_axis
from cmrobot.errors import InputError
from cmrobot.rigid.payload import Payload

GRID = 3


@pytest.fixture(scope="module")
def sweep():
    return dynamics_maps_by_payload(cmrobot.load("D"), (0, 10.0, 20.0), GRID, progress=False)


def test_each_map_is_the_loaded_robots_own_map(sweep):
    assert sweep.payload_kg == (0.0, 10.0, 20.0) and sweep.payloads[0] is None
    for mass in (0.0, 20.0):
        robot = cmrobot.load("D", payload=Payload(mass) if mass else None)
        alone = dynamics_map(robot, GRID, progress=False)
        for name in (*QUANTITIES, *TRUNCATION, "mechanism"):
            np.testing.assert_array_equal(getattr(sweep.map_at(mass), name), getattr(alone, name), err_msg=f"{mass} kg {name}")
    with pytest.raises(InputError, match="not among this run's payloads"):
        sweep.map_at(5.0)


def test_a_payload_is_mass_only(sweep):
    """K does not see the payload: the compliance is the empty robot's to round-off of the
    same assembly (1e-12); M grows by a positive semi-definite term, so by the Courant-Fischer
    min-max principle no eigenvalue rises: both first frequencies fall, node by node, as the
    mass grows (strictly: the gripper moves in those modes)."""
    empty, middle, full = sweep.maps
    for name in ("compliance_y_m_per_n", "compliance_z_m_per_n"):
        for loaded in (middle, full):
            np.testing.assert_allclose(getattr(loaded, name), getattr(empty, name), rtol=1e-12, err_msg=name)
    for name in ("lateral_hz", "in_plane_hz"):
        values = [getattr(m, name) for m in sweep.maps]
        inside = np.isfinite(values[0])
        assert inside.sum() >= 5
        assert np.all(values[1][inside] < values[0][inside]) and np.all(values[2][inside] < values[1][inside]), name
    assert [s.mean for s in sweep.stats("in_plane_hz")] == sorted((s.mean for s in sweep.stats("in_plane_hz")), reverse=True)


def test_every_payload_is_checked_before_any_map(monkeypatch):
    ran = []
    monkeypatch.setattr(payload_maps, "dynamics_map", lambda *a, **k: ran.append(1))
    with pytest.raises(InputError, match="rated_payload_kg = 20 kg"):
        dynamics_maps_by_payload(cmrobot.load("D"), (0, 10, 25), GRID)
    with pytest.raises(InputError, match="repeat a mass"):
        dynamics_maps_by_payload(cmrobot.load("D"), (10, 10.0), GRID)
    with pytest.raises(InputError, match="empty robot"):
        dynamics_maps_by_payload(cmrobot.load("D", payload=Payload(5.0)), (0, 10), GRID)
    with pytest.raises(InputError, match="store_dir= is an option of one map"):
        dynamics_maps_by_payload(cmrobot.load("D"), (0, 10), GRID, store_dir="x")
    assert ran == []
    for bad in ((), (-1.0,), ("10",), 10.0, tuple(range(1, 18))):
        with pytest.raises(InputError):
            payload_axis(bad)
    assert payload_axis((None, Payload(3.0, box_m=(0.2, 0.2, 0.2))))[0] == (0.0, 3.0)


def test_the_cli_maps_a_payload_axis_in_one_run(tmp_path, capsys):
    from cmrobot.cli.main import main

    out = tmp_path / "maps"
    assert main(["dynamics-map", "--config", "D", "--grid", str(GRID), "--payload-kg", "0,20", "--quiet", "--json",
                 "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / "summary.json").read_text())
    assert summary["payload_kg"] == [0.0, 20.0]
    loaded = summary["by_payload_kg"]["20"]
    assert loaded["payload"]["mass_kg"] == 20.0 and summary["by_payload_kg"]["0"]["payload"] is None
    expected = dynamics_map(cmrobot.load("D", payload=Payload(20.0)), GRID, progress=False).stats("in_plane_hz")
    assert loaded["maps"]["D"]["stats"]["in_plane_hz"]["mean"] == expected.mean
    for name in ("dynamics_D_0kg.csv", "dynamics_D_20kg.csv", "dynamics_D_20kg.png", "comparison_0kg.png", "payload.png",
                 "comparison.md"):
        assert (out / name).is_file(), name
    assert "### Payload 20 kg" in (out / "comparison.md").read_text()
    bad = tmp_path / "bad"
    assert main(["dynamics-map", "--config", "A,D", "--grid", str(GRID), "--payload-kg", "0,25", "--quiet", "--out", str(bad)]) == 2
    assert "rated_payload_kg = 20 kg" in capsys.readouterr().err and not bad.exists()


def test_a_payload_above_the_rating_is_refused_before_any_section_is_solved(tmp_path, monkeypatch, capsys):
    """The ratings are checked before the command's first work (the sections solved ahead on
    its workers): an empty section cache stays empty."""
    from cmrobot.cli.main import main

    cache = tmp_path / "cache"
    monkeypatch.setenv("CMROBOT_CACHE_DIR", str(cache))
    out = tmp_path / "never"
    assert main(["dynamics-map", "--config", "D", "--grid", "3", "--payload-kg", "0,25", "--quiet", "--out", str(out)]) == 2
    assert "rated_payload_kg = 20 kg" in capsys.readouterr().err
    assert not out.exists() and not list(cache.rglob("*.json"))
