"""The search: resumable after an interruption with the same result, every evaluation logged,
the Pareto set non-dominated among all of them, the same numbers on every executor."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cmrobot.design import load_space
from cmrobot.design.pareto import dominates, knee_index, pareto_set
from cmrobot.design.search import run_search
from cmrobot.errors import InputError
from cmrobot.motion.pattern import load_pattern

HERE = Path(__file__).parent
#: A space whose evaluation is the beam model and four modal analyses (no cycle): seconds each.
SPACE = load_space(HERE / "cheap_space.yaml")
PATTERN = load_pattern(HERE / "two_box_pattern.yaml")
OPTIONS = {"evaluations": 10, "population": 4, "seed": 7}  # generations of 4, 4 and 2 (the last cut to fit)


class _Interrupt(Exception):
    pass


def _key(evaluations):
    return [(e.index, e.config, e.params, e.objectives, e.violations, e.error) for e in evaluations]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    return run_search(SPACE, PATTERN, state_dir=tmp_path_factory.mktemp("whole") / "state", **OPTIONS)


def test_a_resumed_search_ends_as_an_uninterrupted_one(uninterrupted, tmp_path):
    state = tmp_path / "state"

    def stop(generation, done):
        if generation == 1:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        run_search(SPACE, PATTERN, state_dir=state, on_generation=stop, **OPTIONS)
    assert len((state / "evaluations.jsonl").read_text().splitlines()) == 4  # the first generation, logged
    seen = []
    resumed = run_search(SPACE, PATTERN, state_dir=state, on_generation=lambda g, d: seen.append((g, d)), **OPTIONS)
    assert seen == [(2, 8), (3, 10)]  # only the missing generations ran
    assert _key(resumed.evaluations) == _key(uninterrupted.evaluations)
    assert [e.index for e in pareto_set(resumed.evaluations, SPACE.objectives)] == \
        [e.index for e in pareto_set(uninterrupted.evaluations, SPACE.objectives)]
    # a finished search resumed again computes nothing and returns the same
    again = run_search(SPACE, PATTERN, state_dir=state, on_generation=lambda g, d: seen.append((g, d)), **OPTIONS)
    assert _key(again.evaluations) == _key(uninterrupted.evaluations) and seen == [(2, 8), (3, 10)]


def test_a_generation_logged_but_not_checkpointed_is_not_computed_again(uninterrupted, tmp_path):
    """Killed between the log's write and the checkpoint: the resumed search takes that
    generation from the log (nothing computed is lost), and a torn last line is dropped."""
    state = tmp_path / "state"

    def stop(generation, done):
        if generation == 1:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        run_search(SPACE, PATTERN, state_dir=state, on_generation=stop, **OPTIONS)
    # the second generation's evaluations (taken from the uninterrupted run) reach the log; the
    # checkpoint still says one generation; then half a line, as a kill mid-write leaves
    with open(state / "evaluations.jsonl", "a") as handle:
        for e in uninterrupted.evaluations[4:8]:
            handle.write(json.dumps(e.to_dict()) + "\n")
        handle.write('{"index": 8, "conf')
    import cmrobot.design.search as search

    calls = []
    real = search.evaluate_point

    def counting(point):
        calls.append(point.index)
        return real(point)

    search.evaluate_point = counting
    try:
        resumed = run_search(SPACE, PATTERN, state_dir=state, **OPTIONS)
    finally:
        search.evaluate_point = real
    assert calls == [8, 9]
    assert _key(resumed.evaluations) == _key(uninterrupted.evaluations)
    lines = (state / "evaluations.jsonl").read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == list(range(10))


def test_the_pareto_set_is_non_dominated_among_every_logged_evaluation(uninterrupted):
    logged = [e for e in uninterrupted.evaluations if e.feasible]
    front = pareto_set(uninterrupted.evaluations, SPACE.objectives)
    assert front
    F = {e.index: e.minimised(SPACE.objectives) for e in logged}
    for member in front:
        assert not any(dominates(F[e.index], F[member.index]) for e in logged)
    # and every logged design left out is dominated by (or equal to) a member
    members = {e.index for e in front}
    for e in logged:
        if e.index not in members:
            assert any(dominates(F[m], F[e.index]) or np.array_equal(F[m], F[e.index]) for m in members)
    assert 0 <= knee_index(front, SPACE.objectives) < len(front)


def test_the_pareto_set_of_a_known_front():
    """Hand-made objectives: (1, 3), (2, 2), (3, 1) trade off; (2, 3) and (3, 3) are dominated;
    a duplicate keeps its first; an infeasible point never enters."""
    from cmrobot.design.evaluate import Evaluation

    names = ("moving_mass_kg", "extreme_peak_torque_share")
    points = [(1, 3), (2, 3), (2, 2), (3, 1), (3, 3), (2, 2)]
    evals = [Evaluation(k, "D", {}, dict(zip(names, map(float, p))), {"valid": 0.0}) for k, p in enumerate(points)]
    evals.append(Evaluation(6, "D", {}, dict(zip(names, (0.0, 0.0))), {"valid": 0.0, "reach": 0.5}))
    front = pareto_set(evals, names)
    assert [e.index for e in front] == [0, 2, 3]
    assert front[knee_index(front, names)].index == 2  # (2, 2): the nearest to the ideal (1, 1) once scaled


def test_nsga3_runs_and_processes_give_the_serial_numbers(uninterrupted, tmp_path, auto_worker_first):
    from cmrobot.executors import Executor

    parallel = run_search(SPACE, PATTERN, state_dir=tmp_path / "p", executor=Executor("processes", workers=2), **OPTIONS)
    assert _key(parallel.evaluations) == _key(uninterrupted.evaluations)
    # auto (the command's default), its worker surely evaluating designs (auto_worker_first)
    auto = run_search(SPACE, PATTERN, state_dir=tmp_path / "a", executor=Executor("auto", workers=2), **OPTIONS)  # the command's default
    assert _key(auto.evaluations) == _key(uninterrupted.evaluations)
    three = run_search(SPACE, PATTERN, state_dir=tmp_path / "n3", algorithm="nsga3", evaluations=8, population=4, seed=7)
    assert len(three.evaluations) == 8 and three.settings["algorithm"] == "nsga3"


def test_dask_gives_the_serial_numbers(uninterrupted, tmp_path):
    """A 2-worker Dask LocalCluster evaluates the first generation as the serial run did (the
    first generation depends on the seed only, not on the number of evaluations)."""
    from cmrobot.executors import Executor

    dask = run_search(SPACE, PATTERN, state_dir=tmp_path / "d", executor=Executor("dask", workers=2),
                      **{**OPTIONS, "evaluations": 4})
    assert _key(dask.evaluations) == _key(uninterrupted.evaluations[:4])


def test_a_state_folder_of_another_search_is_refused(uninterrupted):
    with pytest.raises(InputError, match="holds another search.*seed"):
        run_search(SPACE, PATTERN, state_dir=uninterrupted.settings["state_dir"], **{**OPTIONS, "seed": 8})


@pytest.mark.parametrize(("options", "words"), [
    ({"evaluations": 0}, "evaluations = 0 must be an integer in [1, 100000]"),
    ({"population": 50}, "population = 50 exceeds evaluations = 10"),
    ({"algorithm": "moead"}, "algorithm 'moead' must be one of nsga2, nsga3"),
])
def test_bad_search_options_are_refused_before_any_evaluation(tmp_path, options, words):
    with pytest.raises(InputError) as info:
        run_search(SPACE, PATTERN, state_dir=tmp_path / "s", **{**OPTIONS, **options})
    assert words in str(info.value) and not (tmp_path / "s").exists()


def test_a_state_folder_of_another_cmrobot_version_is_refused(uninterrupted, tmp_path):
    """The log holds what another version computed: resuming would mix two models' numbers."""
    import shutil

    state = tmp_path / "state"
    shutil.copytree(uninterrupted.settings["state_dir"], state)
    manifest = json.loads((state / "search.json").read_text())
    assert manifest["cmrobot_version"]
    (state / "search.json").write_text(json.dumps({**manifest, "cmrobot_version": "0.0.1"}))
    with pytest.raises(InputError, match="written by cmrobot 0.0.1, this is cmrobot .*not resumed"):
        run_search(SPACE, PATTERN, state_dir=state, **OPTIONS)
    del manifest["cmrobot_version"]  # a folder of a version that did not record it
    (state / "search.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="written by cmrobot an unrecorded version"):
        run_search(SPACE, PATTERN, state_dir=state, **OPTIONS)
