"""``cmrobot design``: the output folder, and the knee's parameter file reproducing its objectives."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from cmrobot.design.evaluate import Evaluation, evaluate_design
from cmrobot.design.pareto import dominates
from cmrobot.motion.pattern import load_pattern
from cmrobot.rigid.params import load_params_file

HERE = Path(__file__).parent
SPACE, PATTERN = HERE / "cheap_space.yaml", HERE / "two_box_pattern.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from cmrobot.cli import main

    out = tmp_path_factory.mktemp("design") / "out"
    capture = pytest.MonkeyPatch()
    import io
    import sys

    err = io.StringIO()
    capture.setattr(sys, "stderr", err)
    try:
        status = main(["design", "--space", str(SPACE), "--pattern", str(PATTERN), "--evaluations", "8", "--population", "4",
                       "--seed", "2", "--out", str(out)])
    finally:
        capture.undo()
    return status, out, err.getvalue()


def test_the_folder_holds_the_pareto_set_the_front_and_the_knee(run):
    status, out, err = run
    assert status == 0
    assert err.count("\n") == 1 and "8 evaluations" in err  # one line: no progress bar off a terminal
    for name in ("pareto.csv", "pareto.json", "evaluations.jsonl", "front.png", "knee_params.yaml", "knee/report.md",
                 "knee/report.html", "knee/report.json", "knee/moves.csv"):
        assert (out / name).is_file(), name
    assert (out / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "pareto.json").read_text())
    rows = list(csv.DictReader((out / "pareto.csv").open()))
    assert [int(r["index"]) for r in rows] == [p["index"] for p in doc["pareto"]]
    assert sum(int(r["knee"]) for r in rows) == 1 and doc["knee"]["index"] in [p["index"] for p in doc["pareto"]]
    assert set(doc["references"]) == {"A", "B", "C", "D"}
    assert doc["objectives"]["grid_min_first_frequency_hz"] == {
        "unit": "Hz", "sense": "max", "measures": "lowest first natural frequency of the loaded arm over the n x n workspace grid"}
    report = json.loads((out / "knee" / "report.json").read_text())
    assert list(report["configs"]) == [doc["knee"]["config"]] and report["configs"][doc["knee"]["config"]]["n_boxes"] == 2


def test_every_reported_point_is_non_dominated_among_the_logged_evaluations(run):
    _, out, _ = run
    logged = [Evaluation.from_dict(json.loads(line)) for line in (out / "evaluations.jsonl").read_text().splitlines()]
    assert len(logged) == 8
    names = json.loads((out / "pareto.json").read_text())["space"]["objectives"]
    feasible = [e for e in logged if e.feasible]
    for point in json.loads((out / "pareto.json").read_text())["pareto"]:
        f = Evaluation.from_dict(point).minimised(names)
        assert not any(dominates(e.minimised(names), f) for e in feasible)


def test_the_knee_file_reproduces_the_knee_exactly(run):
    _, out, _ = run
    doc = json.loads((out / "pareto.json").read_text())
    knee = doc["knee"]
    params = load_params_file(out / "knee_params.yaml")  # what --params reads
    assert params == knee["params"]  # every value read back bit for bit
    from cmrobot.rigid.cache import ROBOTS

    ROBOTS.clear()  # rebuilt from the file: nothing of the search's robots, beam models or poses reused
    again = evaluate_design(knee["config"], params, load_pattern(PATTERN), objectives=tuple(doc["space"]["objectives"]),
                            constraints=tuple(doc["space"]["constraints"]), evaluation=doc["space"]["evaluation"])
    assert again.objectives == knee["objectives"]  # exactly: the same numbers, not close ones
    assert again.violations == knee["violations"]


def test_every_pareto_row_of_the_csv_reproduces_its_objectives(run):
    _, out, _ = run
    doc = json.loads((out / "pareto.json").read_text())
    names, free = doc["space"]["objectives"], [p["name"] for p in doc["space"]["free"]]
    for row in csv.DictReader((out / "pareto.csv").open()):
        params = {n: float(row[n]) for n in free}
        again = evaluate_design(row["config"], params, load_pattern(PATTERN), objectives=tuple(names),
                                constraints=tuple(doc["space"]["constraints"]), evaluation=doc["space"]["evaluation"])
        np.testing.assert_array_equal([again.objectives[n] for n in names], [float(row[n]) for n in names])


def test_the_knee_file_works_with_params_of_cmrobot_cycle(run, tmp_path):
    """``cmrobot cycle --params knee_params.yaml`` (its defaults: the complete chain) gives the
    knee report's numbers: the file is the design the search held in memory."""
    from cmrobot.cli import main

    _, out, _ = run
    config = json.loads((out / "pareto.json").read_text())["knee"]["config"]
    assert main(["cycle", "--config", config, "--params", str(out / "knee_params.yaml"), "--pattern", str(PATTERN),
                 "--out", str(tmp_path / "cycle"), "--quiet"]) == 0
    mine = json.loads((tmp_path / "cycle" / "report.json").read_text())["configs"][config]
    knee = json.loads((out / "knee" / "report.json").read_text())["configs"][config]
    assert mine["cycles_per_hour"] == knee["cycles_per_hour"] and mine["motors"] == knee["motors"]
