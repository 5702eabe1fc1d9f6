"""Solving a robot's warping sections ahead on real worker processes: the beam model built
afterwards solves nothing and holds the bits of one built without it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("sectionproperties", reason="the warping-function solver needs sectionproperties")

from cmrobot import load  # noqa: E402
from cmrobot.bridge import build_beam_model  # noqa: E402
from cmrobot.bridge.sections import solve_sections_ahead, warping_sections  # noqa: E402
from cmrobot.executors import Executor  # noqa: E402
from cmrobot.fem import section_solver  # noqa: E402

MESH = 60  # a coarse mesh keeps the solutions quick; the mesh is part of what is solved ahead


def _properties(beam) -> list[tuple]:
    return [dataclasses.astuple(e.properties) for e in beam.frame.elements]


def test_the_sections_solved_ahead_are_the_ones_the_beam_model_solves(tmp_path, monkeypatch):
    robot = load("D")
    pose = robot.solve(np.radians([0.0, 10.0, 40.0, 0.0]), host=True)  # the README's pose
    compute = section_solver._compute
    asked = []

    def recording(*args):
        asked.append(args)
        return compute(*args)

    monkeypatch.setenv(section_solver.CACHE_ENV, str(tmp_path / "without"))
    monkeypatch.setattr(section_solver, "_compute", recording)
    section_solver._solve.cache_clear()
    with section_solver.section_mesh(MESH):
        without = build_beam_model(robot, pose)  # what the builder itself solves, one by one
    assert sorted(asked) == sorted((*s, MESH) for s in warping_sections(robot))

    monkeypatch.setenv(section_solver.CACHE_ENV, str(tmp_path / "ahead"))  # before the workers start: they inherit it
    asked.clear()
    with Executor("processes", workers=2).session() as session, section_solver.section_mesh(MESH):
        assert solve_sections_ahead([robot, robot], session=session, progress=False) == len(warping_sections(robot))
    assert not asked  # solved in the workers, not here
    assert len(list((tmp_path / "ahead" / "sections").glob("*.json"))) == len(warping_sections(robot))

    section_solver._solve.cache_clear()
    monkeypatch.setattr(section_solver, "_compute", lambda *args: pytest.fail(f"solved again: {args}"))
    with section_solver.section_mesh(MESH):
        ahead = build_beam_model(robot, pose)
        with Executor("serial").session() as session:
            assert solve_sections_ahead([robot], session=session) == 0  # all on disk now
    assert _properties(ahead) == _properties(without)
    section_solver._solve.cache_clear()
