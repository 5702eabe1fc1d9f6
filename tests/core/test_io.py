"""Output files: atomic, refused before any work when they would clobber what the user
did not name, and multi-file outputs committed all at once."""

from __future__ import annotations

import os
import stat

import pytest

from cmrobot.errors import InputError
from cmrobot.io import OutputDir, check_output_dir, check_output_file, write_csv, write_json, write_text


def _entries(folder):
    return sorted(p.name for p in folder.iterdir())


def test_write_text_round_trip_keeps_nothing_else(tmp_path):
    path = write_text(tmp_path / "a.txt", "é\n")
    assert path.read_text(encoding="utf-8") == "é\n" and _entries(tmp_path) == ["a.txt"]
    mode = stat.S_IMODE(os.stat(path).st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # not mkstemp's 0600


def test_a_failed_write_leaves_the_old_file(tmp_path):
    path = write_text(tmp_path / "a.json", "old")
    with pytest.raises(InputError, match="NaN"):
        write_json(path, {"x": float("nan")})
    assert path.read_text() == "old" and _entries(tmp_path) == ["a.json"]


def test_csv_floats_read_back_bit_for_bit(tmp_path):
    value = 0.1 + 0.2
    path = write_csv(tmp_path / "t.csv", ["x_m"], [[value]])
    assert float(path.read_text().splitlines()[1]) == value


@pytest.mark.parametrize("case", ["directory", "empty", "symlink", "device", "missing-folder"])
def test_unsafe_targets_are_refused_before_anything_is_written(tmp_path, case):
    if case == "directory":
        target, match = tmp_path, "is a directory"
    elif case == "empty":
        target, match = "", "empty path"
    elif case == "symlink":
        real = write_text(tmp_path / "real.txt", "keep")
        target, match = tmp_path / "link.txt", "symbolic link"
        target.symlink_to(real)
    elif case == "device":
        target, match = "/dev/null", "not a regular file"
    else:
        target, match = tmp_path / "no" / "x.txt", "does not exist"
    with pytest.raises(InputError, match=match):
        check_output_file(target)
    with pytest.raises(InputError, match=match):
        write_text(target, "new")
    if case == "symlink":
        assert (tmp_path / "real.txt").read_text() == "keep" and (tmp_path / "link.txt").is_symlink()
    assert os.path.exists("/dev/null") and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_output_dir_commits_all_files_or_none(tmp_path):
    target = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with OutputDir(target) as out:
            write_text(out.path / "first.txt", "1")
            raise RuntimeError("the second file failed")
    assert _entries(tmp_path) == []  # no target folder, no temporary folder
    with OutputDir(target) as out:
        write_text(out.path / "first.txt", "1")
        write_text(out.path / "second.txt", "2")
    assert _entries(target) == ["first.txt", "second.txt"] and _entries(tmp_path) == ["out"]


def test_output_dir_into_an_existing_folder_keeps_other_files(tmp_path):
    write_text(tmp_path / "mine.txt", "user's")
    write_text(tmp_path / "first.txt", "old")
    with pytest.raises(RuntimeError):
        with OutputDir(tmp_path) as out:
            write_text(out.path / "first.txt", "new")
            raise RuntimeError
    assert (tmp_path / "first.txt").read_text() == "old"
    with OutputDir(tmp_path) as out:
        write_text(out.path / "first.txt", "new")
    assert (tmp_path / "first.txt").read_text() == "new" and (tmp_path / "mine.txt").read_text() == "user's"
    assert _entries(tmp_path) == ["first.txt", "mine.txt"]


def test_output_dir_that_is_a_file_is_refused(tmp_path):
    path = write_text(tmp_path / "f", "x")
    with pytest.raises(InputError, match="not a folder"):
        check_output_dir(path)
    with pytest.raises(InputError, match="empty path"):
        OutputDir("")


def test_a_failed_run_into_a_new_nested_folder_creates_no_folder(tmp_path):
    with pytest.raises(RuntimeError):
        with OutputDir(tmp_path / "a" / "b") as out:
            write_text(out.path / "x.txt", "1")
            raise RuntimeError
    assert _entries(tmp_path) == []
    with OutputDir(tmp_path / "a" / "b") as out:
        write_text(out.path / "x.txt", "1")
    assert _entries(tmp_path / "a" / "b") == ["x.txt"] and _entries(tmp_path) == ["a"]
