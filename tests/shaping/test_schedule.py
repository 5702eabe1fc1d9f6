"""The mode map over pose x payload: computed from the dynamics maps, cached on disk, interpolated."""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot.errors import ShapingError
from cmrobot.shaping import design_shaper, residual_vibration
from cmrobot.shaping.schedule import CACHE_ENV, ModeMap, cache_dir, mode_map, scheduled_shaper

BOX_M = (0.006, 0.05, 0.008)


@pytest.fixture(scope="module")
def cached_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(folder))
        first = mode_map("A", payloads_kg=[0.0, 20.0], box_m=BOX_M, grid=3)
    return first, folder


def test_map_holds_the_dynamics_maps(cached_map):
    from cmrobot.dynamics.maps import dynamics_map
    from cmrobot.rigid.cache import robot_for
    from cmrobot.rigid.payload import Payload

    mmap, _ = cached_map
    loaded = robot_for("A", {}, payload=Payload(20.0, box_m=BOX_M, name="mapped payload"))
    direct = dynamics_map(loaded, 3, progress=False)
    np.testing.assert_array_equal(mmap.in_plane_hz[1], direct.in_plane_hz)
    np.testing.assert_array_equal(mmap.lateral_hz[1], direct.lateral_hz)
    # the box lowers every frequency (the motion issue: 11-38 %)
    assert np.all(mmap.in_plane_hz[1] < mmap.in_plane_hz[0])


def test_map_is_read_back_from_the_cache(cached_map, monkeypatch):
    import cmrobot.dynamics.maps as maps

    mmap, folder = cached_map
    monkeypatch.setenv(CACHE_ENV, str(folder))
    files = list((folder / "mode_maps").glob("A-*.npz"))
    assert len(files) == 1
    monkeypatch.setattr(maps, "dynamics_map", lambda *a, **k: pytest.fail("the cached map was recomputed"))
    again = mode_map("A", payloads_kg=[20.0, 0.0], box_m=BOX_M, grid=3)  # same set, any order
    assert again.key == mmap.key
    np.testing.assert_array_equal(again.in_plane_hz, mmap.in_plane_hz)
    np.testing.assert_array_equal(again.axis2_rad, mmap.axis2_rad)
    # another payload set is another key (here: it would need the maps)
    with pytest.raises(pytest.fail.Exception):
        mode_map("A", payloads_kg=[0.0, 10.0], box_m=BOX_M, grid=3)
    # and so is another section mesh (the frequencies come from the sections' warping analysis)
    from cmrobot.fem.section_solver import section_mesh

    with pytest.raises(pytest.fail.Exception), section_mesh(100):
        mode_map("A", payloads_kg=[20.0, 0.0], box_m=BOX_M, grid=3)
    assert mmap.settings["section_elements_per_area"] == 400
    assert not list((folder / "mode_maps").glob(".*"))  # no temporary file left behind


def test_lookup_interpolates_inverse_square_frequency(cached_map):
    mmap, _ = cached_map
    nodes = np.zeros((3, 4))
    nodes[:, 1], nodes[:, 2] = mmap.axis2_rad, mmap.axis3_rad
    for k, mass in enumerate(mmap.payloads_kg):
        np.testing.assert_allclose(mmap.lookup(nodes, mass, "in_plane"), np.diag(mmap.in_plane_hz[k]), rtol=1e-14)
    # halfway in the mass: 1/f^2 is the mean (exact for a mass on a spring)
    half = mmap.lookup(nodes[1], 10.0, "lateral")[0]
    expected = (0.5 * (mmap.lateral_hz[0, 1, 1] ** -2 + mmap.lateral_hz[1, 1, 1] ** -2)) ** -0.5
    assert half == pytest.approx(expected, rel=1e-14)
    # halfway between two nodes: bilinear in 1/f^2
    mid = np.array([0.0, 0.5 * (mmap.axis2_rad[0] + mmap.axis2_rad[1]), mmap.axis3_rad[0], 0.0])
    expected = (0.5 * (mmap.in_plane_hz[0, 0, 0] ** -2 + mmap.in_plane_hz[0, 1, 0] ** -2)) ** -0.5
    assert mmap.lookup(mid, 0.0, "in_plane")[0] == pytest.approx(expected, rel=1e-14)


def test_scheduled_shaper_at_a_node_cancels_the_mapped_mode(cached_map):
    mmap, _ = cached_map
    host = np.array([0.0, mmap.axis2_rad[2], mmap.axis3_rad[1], 0.0])
    f = mmap.in_plane_hz[1, 2, 1]
    zeta = float(mmap.damping_ratio(f))
    shaper = scheduled_shaper(mmap, host, 20.0, kind="zvd")
    assert shaper.designs[0].frequency_hz == pytest.approx(f, rel=1e-14)
    assert residual_vibration(shaper, f, zeta) < 1e-12
    both = scheduled_shaper(mmap, host, 20.0, kind="zv", modes=("in_plane", "lateral"))
    expected = design_shaper("zv", [f, mmap.lateral_hz[1, 2, 1]], [zeta, float(mmap.damping_ratio(mmap.lateral_hz[1, 2, 1]))])
    np.testing.assert_allclose(both.times_s, expected.times_s, rtol=1e-12)


def test_npz_round_trip(cached_map, tmp_path):
    mmap, _ = cached_map
    mmap.to_npz(tmp_path / "m.npz")
    back = ModeMap.from_npz(tmp_path / "m.npz")
    assert (back.config, back.key, back.damping) == (mmap.config, mmap.key, mmap.damping)
    np.testing.assert_array_equal(back.lateral_hz, mmap.lateral_hz)
    assert back.settings == mmap.settings


def test_bad_lookups(cached_map, monkeypatch, tmp_path):
    mmap, _ = cached_map
    host = np.array([0.0, mmap.axis2_rad[0], mmap.axis3_rad[0], 0.0])
    with pytest.raises(ShapingError, match="payload 30.0 kg is outside"):
        mmap.lookup(host, 30.0, "in_plane")
    with pytest.raises(ShapingError, match="theta2 = .* is outside"):
        mmap.lookup(host - [0, 0.1, 0, 0], 0.0, "in_plane")
    with pytest.raises(ShapingError, match="mode 'twist'"):
        mmap.lookup(host, 0.0, "twist")
    with pytest.raises(ShapingError, match="grid"):
        mode_map("A", grid=1)
    with pytest.raises(ShapingError, match="payloads_kg"):
        mode_map("A", payloads_kg=[-1.0])
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c" / "mode_maps"


def test_the_cache_key_holds_what_changes_the_frequencies(cached_map, monkeypatch):
    """A stiffness the URDF does not carry is in the key (the parameter set's resolved digest):
    the overrides' digest alone would serve the shipped set's frequencies for another one."""
    import cmrobot.dynamics.maps as maps

    mmap, folder = cached_map
    monkeypatch.setenv(CACHE_ENV, str(folder))
    monkeypatch.setattr(maps, "dynamics_map", lambda *a, **k: pytest.fail("recomputed"))
    from cmrobot.rigid.cache import robot_for

    stiffness = float(robot_for("A", {}).params["reducer_stiffness_nm_per_rad"])
    # the same set spelled out: the same key (read back); a stiffer reducer: another key
    assert mode_map("A", params={"reducer_stiffness_nm_per_rad": stiffness}, payloads_kg=[0.0, 20.0], box_m=BOX_M,
                    grid=3).key == mmap.key
    with pytest.raises(pytest.fail.Exception):
        mode_map("A", params={"reducer_stiffness_nm_per_rad": 2 * stiffness}, payloads_kg=[0.0, 20.0], box_m=BOX_M, grid=3)


def test_a_damaged_cache_file_is_computed_again(cached_map, tmp_path, monkeypatch):
    mmap, folder = cached_map
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    (tmp_path / "mode_maps").mkdir()
    [original] = (folder / "mode_maps").glob("A-*.npz")
    damaged = tmp_path / "mode_maps" / original.name
    damaged.write_bytes(original.read_bytes()[: original.stat().st_size // 2])  # a torn zip (BadZipFile)
    again = mode_map("A", payloads_kg=[0.0, 20.0], box_m=BOX_M, grid=3)
    np.testing.assert_array_equal(again.in_plane_hz, mmap.in_plane_hz)
    assert damaged.read_bytes() == original.read_bytes()  # replaced by a whole one


def test_cache_off_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(CACHE_ENV, "off")
    assert cache_dir() is None
    mode_map("A", payloads_kg=[0.0], box_m=BOX_M, grid=2)
    assert list(tmp_path.iterdir()) == []  # no ./off/mode_maps
