"""File output that is never half-written and never clobbers what the user did not name.

* :func:`check_output_file` refuses, *before any work is done*, a target that is an
  existing directory, a device or other non-regular file, a symbolic link, an empty name,
  or one whose folder is missing or not writable.
* :func:`atomic_path` / :func:`write_text` / :func:`write_bytes` / :func:`write_json` /
  :func:`write_csv` write to a temporary file beside the target, fsync it and rename it
  over the target: the file appears complete or not at all.
* :class:`OutputDir` is a multi-file output (``--out DIR``): every file is written into a
  temporary folder beside ``DIR`` and moved into place only when all of them succeeded;
  a failed run leaves ``DIR`` as it was (and creates no empty folder).
* :func:`load_yaml` reads the project's YAML files (parameters, patterns, design spaces)
  with YAML 1.2's numbers: ``3e-05`` is a float, as every other reader of numbers takes it
  (PyYAML's YAML 1.1 resolver alone reads it as the string ``"3e-05"``).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Sequence
from contextlib import contextmanager
from pathlib import Path

import yaml

from cmrobot.errors import InputError

__all__ = [
    "OutputDir",
    "load_yaml",
    "read_yaml_file",
    "yaml_problem",
    "atomic_path",
    "check_output_dir",
    "check_output_file",
    "write_bytes",
    "write_csv",
    "write_json",
    "write_text",
]


def _as_path(path, what: str) -> Path:
    if path is None or str(path).strip() == "":
        raise InputError(f"{what}: an empty path was given; name a file or folder")
    return Path(path)


def check_output_file(path, *, what: str = "output file") -> Path:
    """Return ``path`` if a regular file may be written there, else raise InputError.

    Allowed: a new name in an existing writable folder, or an existing regular file
    (it is replaced). Refused: a directory, a device, FIFO or socket, a symbolic link
    (its target would be replaced), a missing or unwritable folder.
    """
    path = _as_path(path, what)
    if path.is_symlink():
        raise InputError(f"{what} {str(path)!r} is a symbolic link (to {os.readlink(path)!r}); "
                         "give the real file's path")
    if path.exists():
        mode = path.stat().st_mode
        if stat.S_ISDIR(mode):
            raise InputError(f"{what} {str(path)!r} is a directory; give a file name inside it")
        if not stat.S_ISREG(mode):
            raise InputError(f"{what} {str(path)!r} is not a regular file (a device, FIFO or socket); "
                             "give a file name")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"folder {str(folder)!r} of {what} {str(path)!r} does not exist; create it first")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"folder {str(folder)!r} of {what} {str(path)!r} is not writable; choose another location")
    return path


def check_output_dir(path, *, what: str = "output folder") -> Path:
    """Return ``path`` if it is, or can become, a writable folder; else raise InputError.

    Nothing is created: :class:`OutputDir` creates it when its files are committed.
    """
    path = _as_path(path, what)
    if path.is_symlink() and not path.is_dir():
        raise InputError(f"{what} {str(path)!r} is a symbolic link to {os.readlink(path)!r}, not a folder")
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {str(path)!r} exists and is not a folder; give a folder name")
    where = _existing_ancestor(path)
    if not where.is_dir():
        raise InputError(f"{what} {str(path)!r} cannot be created: {str(where)!r} is a file, not a folder")
    if not os.access(where, os.W_OK | os.X_OK):
        raise InputError(f"{what} {str(path)!r} cannot be written ({str(where)!r} is not writable)")
    return path


def _existing_ancestor(path: Path) -> Path:
    """``path`` itself if it exists, else its nearest existing ancestor."""
    path = Path(os.path.abspath(path))
    while not path.exists():
        path = path.parent
    return path


@contextmanager
def atomic_path(path, *, what: str = "output file"):
    """Yield a temporary path beside ``path`` (same suffix); rename it over ``path`` on success.

    The target is checked first (:func:`check_output_file`). On any exception the
    temporary file is removed and ``path`` is untouched.
    """
    path = check_output_file(path, what=what)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write {str(path)!r}: {exc.strerror}; choose a writable location") from exc
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as handle:  # on disk before the rename
            os.fsync(handle.fileno())
        os.chmod(tmp, (os.stat(path).st_mode & 0o7777) if path.exists() else _default_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _default_mode() -> int:
    """Permissions of a new file under the current umask (mkstemp creates 0600)."""
    return 0o666 & ~_umask()


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path, data) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically (NaN/inf refused: not JSON)."""
    try:
        text = json.dumps(data, indent=2, allow_nan=False)
    except ValueError as exc:
        raise InputError(f"cannot write {str(path)!r}: a value is NaN or infinite ({exc})") from exc
    return write_text(path, text + "\n")


def write_csv(path, header: Sequence[str], rows: Iterable[Sequence]) -> Path:
    """Write a CSV file atomically: ``header`` then ``rows`` (floats written with ``repr``,
    so that they read back bit for bit)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(float(v)) if isinstance(v, float) else v for v in row])
    return write_text(path, buffer.getvalue())


class OutputDir:
    """A multi-file output committed all at once (use as a context manager).

    Files are written under :attr:`path` -- a temporary folder beside the target -- and,
    when the ``with`` block ends without an exception, moved into the target folder
    (created if needed). On an exception the temporary folder is removed and the target
    is left exactly as it was.

    Example::

        with OutputDir(args.out) as out:
            write_csv(out.path / "a.csv", ...)
            save_figure(fig, out.path / "a.png")
        # out.final / "a.csv" now exists
    """

    def __init__(self, target, *, what: str = "output folder") -> None:
        self.final = check_output_dir(target, what=what)
        self.what = what
        self.path: Path | None = None
        #: What was committed, relative to :attr:`final` (set when the block ends without an exception).
        self.files: list[Path] = []

    def __enter__(self) -> OutputDir:
        # staged in the nearest existing folder: a failed run creates no folder at all
        where = _existing_ancestor(self.final if self.final.exists() else self.final.parent)
        try:
            self.path = Path(tempfile.mkdtemp(prefix=f".{self.final.name}.partial-", dir=where))
        except OSError as exc:
            raise InputError(f"{self.what} {str(self.final)!r} cannot be written: no folder can be created in "
                             f"{str(where)!r} ({exc.strerror}); choose a writable location") from exc
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        assert self.path is not None
        try:
            if exc_type is None:
                self._commit()
        finally:
            if self.path.exists():
                shutil.rmtree(self.path, ignore_errors=True)

    def summary(self) -> str:
        """One line naming what was committed: ``"wrote DIR/: a.csv, b.png, figures/ (12 files)"``."""
        top: dict[str, int] = {}
        for relative in self.files:
            head = relative.parts[0] + ("/" if len(relative.parts) > 1 else "")
            top[head] = top.get(head, 0) + 1
        names = [f"{name} ({count} files)" if name.endswith("/") else name for name, count in top.items()]
        return f"wrote {self.final}/: {', '.join(names) if names else 'nothing'}"

    def _commit(self) -> None:
        assert self.path is not None
        self.files = sorted(item.relative_to(self.path) for item in self.path.rglob("*") if not item.is_dir())
        if not self.final.exists():  # a new folder: one atomic rename
            os.chmod(self.path, 0o777 & ~_umask())  # mkdtemp made it 0700
            self.final.parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.path, self.final)
            return
        for item in sorted(self.path.rglob("*")):
            relative = item.relative_to(self.path)
            target = self.final / relative
            if item.is_dir():
                target.mkdir(exist_ok=True)
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
                if target.is_symlink() or (target.exists() and not target.is_file()):
                    raise InputError(f"{str(target)!r} exists and is not a regular file; it was not replaced")
                os.replace(item, target)


class _Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads YAML 1.2's exponent floats (``1e-5``, ``3E+02``, ``1.0e5``)."""


_Yaml12Loader.add_implicit_resolver(  # the exponent forms YAML 1.1 lacks: 3e-05, 2E3, 1.0e5 (no dot or no sign)
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def load_yaml(stream):
    """The data of a YAML document (a str or an open text file), numbers read as YAML 1.2
    reads them; raises ``yaml.YAMLError`` as :func:`yaml.safe_load` does."""
    return yaml.load(stream, Loader=_Yaml12Loader)  # noqa: S506 - a SafeLoader subclass


def yaml_problem(exc) -> str:
    """A YAML parse error (``yaml.YAMLError``) in one line: what was expected and where (line, column)."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else problem


def read_yaml_file(path, *, what: str, error: type[Exception] = InputError, hint: str = "fix the file's syntax"):
    """The data of the YAML file ``path`` (:func:`load_yaml`).

    Args:
        path: The file.
        what: What the file is, as the messages name it (e.g. ``"the pallet pattern"``).
        error: The caller's project error, raised for a file that cannot be read, is not
            UTF-8 text or is not YAML (the message names ``what``, the file and the problem).
        hint: How to fix a file that is not UTF-8 YAML, ending those messages.
    """
    source = str(path)
    try:
        with open(path, encoding="utf-8") as handle:
            return load_yaml(handle)
    except OSError as exc:
        raise error(f"cannot read {what} {source!r}: {exc.strerror or exc}; give an existing YAML file") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{what} {source!r} is not UTF-8 text ({exc.reason}); {hint}") from exc
    except yaml.YAMLError as exc:
        raise error(f"{what} {source!r} is not valid YAML ({yaml_problem(exc)}); {hint}") from exc
