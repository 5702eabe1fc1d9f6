"""The disk cache of warping-function sections: same bits as a fresh solution, keyed by
everything the solution depends on, atomic, and a corrupt or stale entry solved again."""

from __future__ import annotations

import dataclasses
import json

import pytest

pytest.importorskip("sectionproperties", reason="the warping-function solver needs sectionproperties")

from cmrobot.fem import section_solver  # noqa: E402

BOX = (0.03, 0.05, 0.002)  # a small box: a coarse mesh keeps the solutions quick
MESH = 60


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache directory, the process cache cleared, and a count of real solutions."""
    monkeypatch.setenv(section_solver.CACHE_ENV, str(tmp_path))
    section_solver._solve.cache_clear()
    calls = []
    compute = section_solver._compute

    def counting(*args):
        calls.append(args)
        return compute(*args)

    monkeypatch.setattr(section_solver, "_compute", counting)
    yield tmp_path / "sections", calls
    section_solver._solve.cache_clear()


def _fresh(**kw):
    """A section solved again as a new process would: the process cache cleared first."""
    section_solver._solve.cache_clear()
    return section_solver.warping_rectangle(*BOX, elements_per_area=MESH, **kw)


def test_second_process_reads_the_same_bits_without_solving(cache):
    folder, calls = cache
    first = _fresh()
    assert len(calls) == 1 and len(list(folder.glob("*.json"))) == 1
    second = _fresh()
    assert len(calls) == 1  # read from disk, not solved
    assert dataclasses.astuple(second) == dataclasses.astuple(first)  # bit for bit (float.hex round trip)
    assert not list(folder.glob(".tmp-*"))  # the atomic write left no temporary file


def test_key_holds_geometry_mesh_material_and_library_version(cache, monkeypatch):
    folder, calls = cache
    _fresh()
    _fresh(poissons_ratio=0.3)
    section_solver._solve.cache_clear()
    section_solver.warping_rectangle(*BOX, elements_per_area=MESH + 1)
    assert len(calls) == 3 and len(list(folder.glob("*.json"))) == 3
    monkeypatch.setattr(section_solver, "SOLVER_VERSION", section_solver.SOLVER_VERSION + 1)
    _fresh()
    assert len(calls) == 4  # another algorithm version: not the old entry
    monkeypatch.setattr(section_solver.metadata, "version", lambda name: "0.0-other")
    _fresh()
    assert len(calls) == 5  # another sectionproperties: not the old entry


@pytest.mark.parametrize("damage", ["truncated", "garbage", "stale key", "negative value"])
def test_damaged_entry_is_solved_again_and_replaced(cache, damage):
    folder, calls = cache
    good = _fresh()
    (path,) = folder.glob("*.json")
    text = path.read_text()
    entry = json.loads(text)
    if damage == "truncated":
        path.write_text(text[: len(text) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x00\xff not json")
    elif damage == "stale key":
        entry["key"]["elements_per_area"] = MESH + 7
        path.write_text(json.dumps(entry))
    else:
        entry["section"]["j_m4"] = (-1.0).hex()
        path.write_text(json.dumps(entry))
    again = _fresh()
    assert len(calls) == 2  # solved again
    assert dataclasses.astuple(again) == dataclasses.astuple(good)
    assert section_solver._read_entry(path, section_solver._cache_key(*BOX, 0.0, MESH)) == good  # replaced by a whole entry


def test_off_disables_and_an_unwritable_directory_only_costs_speed(tmp_path, monkeypatch):
    section_solver._solve.cache_clear()
    monkeypatch.setenv(section_solver.CACHE_ENV, "off")
    assert section_solver.section_cache_dir() is None
    off = section_solver.warping_rectangle(*BOX, elements_per_area=MESH)
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(section_solver.CACHE_ENV, str(blocker))  # sections/ cannot be made under a file
    section_solver._solve.cache_clear()
    assert dataclasses.astuple(section_solver.warping_rectangle(*BOX, elements_per_area=MESH)) == dataclasses.astuple(off)
    section_solver._solve.cache_clear()


def test_default_directory_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv(section_solver.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(section_solver.sys, "platform", "linux")
    assert section_solver.section_cache_dir() == tmp_path / "cmrobot" / "sections"


def test_solving_ahead_stores_each_missing_section_once_and_the_later_call_reads_it(cache):
    """``solve_ahead`` solves through the given map (here a recording one), once per distinct
    section and only those the disk lacks; ``warping_rectangle`` then solves nothing and returns
    the bits of a solution made without it (another, empty cache directory)."""
    folder, calls = cache
    other = (0.04, 0.03, 0.0)  # a solid rectangle beside the box
    mapped = []

    def recording_map(function, items):
        mapped.append(list(items))
        return [function(item) for item in items]

    sections = [(*BOX, 0.3), (*other, 0.3), (*BOX, 0.3)]  # a repeat is solved once
    assert section_solver.solve_ahead(sections, map_function=recording_map, elements_per_area=MESH) == 2
    assert len(mapped) == 1 and len(mapped[0]) == 2 and len(calls) == 2
    assert len(list(folder.glob("*.json"))) == 2
    section_solver._solve.cache_clear()
    ahead = [section_solver.warping_rectangle(*s[:3], poissons_ratio=s[3], elements_per_area=MESH) for s in sections[:2]]
    assert len(calls) == 2  # read from disk
    assert section_solver.solve_ahead(sections, map_function=recording_map, elements_per_area=MESH) == 0  # all there
    assert len(mapped) == 1  # nothing sent
    with section_solver.section_mesh(MESH):  # the mesh of the context when none is given
        assert section_solver.solve_ahead(sections) == 0
    for s, solved in zip(sections[:2], ahead):
        section_solver._solve.cache_clear()
        fresh = section_solver._compute(*s[:3], s[3], MESH)
        assert dataclasses.astuple(solved) == dataclasses.astuple(fresh)


def test_solving_ahead_refuses_a_bad_section_before_any_solution_and_does_nothing_without_the_disk(cache, monkeypatch):
    folder, calls = cache
    with pytest.raises(section_solver.FEMInputError, match="wall_m = 0.03 m"):
        section_solver.solve_ahead([(*BOX, 0.3), (0.05, 0.05, 0.03, 0.3)], elements_per_area=MESH)
    assert not calls and not list(folder.glob("*.json"))
    monkeypatch.setenv(section_solver.CACHE_ENV, "off")
    assert section_solver.solve_ahead([(*BOX, 0.3)], elements_per_area=MESH) == 0
    assert not calls
