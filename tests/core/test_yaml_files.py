"""The project's YAML files (parameters, pallet patterns, design spaces) are read by one
reader: a missing, non-UTF-8 or malformed file is the caller's own error, in one line."""

from __future__ import annotations

import pytest

from cmrobot.cli.main import main
from cmrobot.design.space import load_space
from cmrobot.errors import InputError, ParameterError
from cmrobot.motion.pattern import load_pattern
from cmrobot.rigid.params import load_params_file

LOADERS = [(load_pattern, InputError, "the pallet pattern"), (load_space, InputError, "the design space"),
           (load_params_file, ParameterError, "parameter file")]


@pytest.mark.parametrize(("load", "error", "what"), LOADERS)
def test_a_file_that_is_not_utf8_text_is_named(tmp_path, load, error, what):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"rows: 2\n\xff\xfe\x00garbage\n")  # a pattern or space file of this used to be a traceback
    with pytest.raises(error, match=f"{what} '.*binary.yaml' is not UTF-8 text"):
        load(path)


@pytest.mark.parametrize(("load", "error", "what"), LOADERS)
def test_a_missing_or_malformed_file_is_named(tmp_path, load, error, what):
    with pytest.raises(error, match=f"cannot read {what} '.*absent.yaml'"):
        load(tmp_path / "absent.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("a: [1, 2\n", encoding="utf-8")
    with pytest.raises(error, match=f"{what} '.*broken.yaml' is not valid YAML \\(expected ',' or ']'"):
        load(broken)


def test_the_cli_says_it_in_one_line(tmp_path, capsys):
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00")
    assert main(["cycle", "--config", "D", "--pattern", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "is not UTF-8 text" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
