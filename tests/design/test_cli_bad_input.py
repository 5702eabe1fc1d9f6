"""A damaged state folder of ``cmrobot design`` (an edited log, a foreign or truncated
checkpoint, a broken manifest): one line naming the file and how to go on, exit status 2,
no traceback, no --out folder."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cmrobot.cli.main import main
from cmrobot.design import load_space
from cmrobot.design.search import run_search
from cmrobot.motion.pattern import load_pattern

HERE = Path(__file__).parent
OPTIONS = {"evaluations": 4, "population": 4, "seed": 0}  # one generation of the cheap space: seconds


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A state folder of a finished search."""
    state = tmp_path_factory.mktemp("finished") / "state"
    run_search(load_space(HERE / "cheap_space.yaml"), load_pattern(HERE / "two_box_pattern.yaml"), state_dir=state, **OPTIONS)
    return state


def _insert_garbage_line(path: Path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join([lines[0], "garbage{\n", *lines[1:]]))


def _foreign_checkpoint(path: Path) -> None:
    path.write_bytes(b"not a pickle")


def _broken_manifest(path: Path) -> None:
    path.write_text("{trunc")


def _log_shorter_than_checkpoint(path: Path) -> None:
    path.write_text(path.read_text().splitlines(keepends=True)[0])


@pytest.mark.parametrize(("name", "damage", "words"), [
    ("evaluations.jsonl", _insert_garbage_line, "line 2: JSONDecodeError"),        # was a JSONDecodeError traceback
    ("checkpoint.pkl", _foreign_checkpoint, "UnpicklingError"),                    # was an UnpicklingError traceback
    ("search.json", _broken_manifest, "Expecting property name"),                  # was a JSONDecodeError traceback
    ("evaluations.jsonl", _log_shorter_than_checkpoint, "counts 4 evaluations told, but the log holds 1"),  # was IndexError
])
def test_a_damaged_state_file_is_refused_in_one_line(finished, tmp_path, capsys, name, damage, words):
    state, out = tmp_path / "state", tmp_path / "out"
    shutil.copytree(finished, state)
    damage(state / name)
    status = main(["design", "--space", str(HERE / "cheap_space.yaml"), "--pattern", str(HERE / "two_box_pattern.yaml"),
                   "--evaluations", "4", "--population", "4", "--out", str(out), "--state", str(state), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    damaged = "checkpoint.pkl" if damage is _log_shorter_than_checkpoint else name
    assert f"the state file {str(state / damaged)!r} is damaged" in err and words in err
    assert "give a new --state folder" in err
    assert not out.exists()


@pytest.mark.parametrize("which", ["--space", "--pattern"])
def test_a_file_that_is_not_yaml_is_one_line(tmp_path, capsys, which):
    """The parser's message ran over four lines (the CLI prints one)."""
    broken = tmp_path / "broken.yaml"
    broken.write_text("config: D\nfree: {a: [1\n")
    files = {"--space": str(HERE / "cheap_space.yaml"), "--pattern": str(HERE / "two_box_pattern.yaml"), which: str(broken)}
    status = main(["design", "--space", files["--space"], "--pattern", files["--pattern"], "--evaluations", "4",
                   "--population", "4", "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert f"{str(broken)!r} is not valid YAML (expected ',' or ']', but got '<stream end>' at line 3, column 1)" in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.state").exists()
