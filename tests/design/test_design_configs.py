"""The configuration as a discrete design variable, end to end: space YAML -> search -> Pareto
set -> report, with the paper's A-D on the front's axes."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from cmrobot.design import load_space
from cmrobot.design.evaluate import Evaluation, evaluate_design
from cmrobot.design.pareto import dominates
from cmrobot.motion.pattern import load_pattern

HERE = Path(__file__).parent
SPACE, PATTERN = HERE / "cheap_configs_space.yaml", HERE / "two_box_pattern.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from cmrobot.cli import main

    out = tmp_path_factory.mktemp("design") / "out"
    status = main(["design", "--space", str(SPACE), "--pattern", str(PATTERN), "--evaluations", "12", "--population", "6",
                   "--seed", "3", "--out", str(out), "--quiet"])
    return status, out


def _logged(out):
    return [Evaluation.from_dict(json.loads(line)) for line in (out / "evaluations.jsonl").read_text().splitlines()]


def test_the_search_varies_the_configuration_and_logs_which_one(run):
    status, out = run
    assert status == 0
    logged = _logged(out)
    assert len(logged) == 12 and {e.config for e in logged} == {"A", "D"}  # both explored, nothing else
    doc = json.loads((out / "pareto.json").read_text())
    assert doc["space"]["configs"] == ["A", "D"]
    counts = doc["by_config"]
    assert {c: counts[c]["evaluations"] for c in counts} == {c: sum(e.config == c for e in logged) for c in ("A", "D")}
    assert sum(v["pareto"] for v in counts.values()) == len(doc["pareto"])
    assert set(doc["references"]) == {"A", "B", "C", "D"} and not any(r["error"] for r in doc["references"].values())


def test_the_front_is_non_dominated_across_configurations_and_rows_reproduce(run):
    _, out = run
    doc = json.loads((out / "pareto.json").read_text())
    names = doc["space"]["objectives"]
    feasible = [e for e in _logged(out) if e.feasible]
    rows = list(csv.DictReader((out / "pareto.csv").open()))
    assert [r["config"] for r in rows] == [p["config"] for p in doc["pareto"]]
    for row in rows:  # a design of A is compared with the designs of D on the same objectives
        params = {p["name"]: float(row[p["name"]]) for p in doc["space"]["free"]}
        again = evaluate_design(row["config"], params, load_pattern(PATTERN), objectives=tuple(names),
                                constraints=tuple(doc["space"]["constraints"]), evaluation=doc["space"]["evaluation"])
        np.testing.assert_array_equal([again.objectives[n] for n in names], [float(row[n]) for n in names])
        assert not any(dominates(e.minimised(names), again.minimised(names)) for e in feasible)


def test_the_knee_report_is_of_the_knee_s_configuration(run):
    _, out = run
    knee = json.loads((out / "pareto.json").read_text())["knee"]
    report = json.loads((out / "knee" / "report.json").read_text())
    assert list(report["configs"]) == [knee["config"]]
    assert f"--config {knee['config']}" in (out / "knee_params.yaml").read_text()


def test_the_configuration_variable_is_a_whole_index(tmp_path):
    """pymoo's children are repaired to an index 0..n-1: the vector pymoo holds is the design
    that was evaluated (two vectors decoding to one design would be two 'different' designs)."""
    import pickle

    from cmrobot.design.search import run_search

    space = load_space(SPACE)
    run_search(space, load_pattern(PATTERN), evaluations=8, population=4, seed=5, state_dir=tmp_path / "s", progress=False)
    algorithm = pickle.loads((tmp_path / "s" / "checkpoint.pkl").read_bytes())["algorithm"]
    X = algorithm.pop.get("X")
    assert set(X[:, -1].tolist()) <= {0.0, 1.0}
    logged = {(e.config, tuple(e.params[n] for n in ("big_arm_h_m", "forearm_wall_m"))) for e in _logged_from(tmp_path / "s")}
    for x in X:
        assert (space.configs[int(x[-1])], tuple(x[:-1].tolist())) in logged


def _logged_from(state):
    return [Evaluation.from_dict(json.loads(line)) for line in (state / "evaluations.jsonl").read_text().splitlines()]


def test_the_shipped_configuration_space_has_six_variables():
    space = load_space("abcd_sections_reducers")
    assert space.configs == ("A", "B", "C", "D") and space.n_var == 6 and space.variable_names[-1] == "config"
    np.testing.assert_array_equal(space.upper[-1], 4.0)
