"""Run Xacro: on a file with numbers, or once with symbolic parameters (a trace).

Xacro keeps its state in module globals (include stack, substitution arguments), so every
run here holds one process-wide lock. The trace swaps, for the time of that one run, the
``math`` functions of Xacro's expression namespace for their traced versions
(:data:`cmrobot.rigid.symbolic.FUNCTIONS`, identical on numbers) and makes
``xacro.load_yaml(SYMBOLIC_PARAMETERS)`` return one :class:`~cmrobot.rigid.symbolic.Symbol`
per parameter; everything is restored afterwards.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

from cmrobot.errors import ModelError
from cmrobot.rigid.symbolic import FUNCTIONS, Tape, TraceError

__all__ = ["SYMBOLIC_PARAMETERS", "compile_xacro_file", "trace_xacro_file"]

#: The value of the ``params`` argument that makes ``xacro.load_yaml`` return symbols.
SYMBOLIC_PARAMETERS = "cmrobot:symbolic-parameters"

_LOCK = threading.RLock()


def _run(path, subargs: Mapping[str, str] | None) -> str:
    from xacrodoc import XacroDoc

    path = Path(path)
    if not path.is_file():
        raise ModelError(f"Xacro file {str(path)!r} does not exist")
    try:
        return XacroDoc.from_file(str(path), subargs=dict(subargs or {})).to_urdf_string()
    except TraceError:
        raise
    except Exception as exc:  # xacro raises many unrelated types
        cause = exc
        while cause is not None and not isinstance(cause, TraceError):
            cause = getattr(cause, "exc", None)  # xacro wraps the errors of expressions, once per level
        if cause is not None:
            raise TraceError(f"cannot trace Xacro file {str(path)!r}: {exc}") from exc
        raise ModelError(f"cannot compile Xacro file {str(path)!r}: {type(exc).__name__}: {exc}") from exc


def compile_xacro_file(path, subargs: Mapping[str, str] | None = None) -> str:
    """Compile any Xacro file to a URDF string (no ROS needed).

    Raises:
        ModelError: the file is missing or malformed; the xacro message is included.
    """
    with _LOCK:
        return _run(path, subargs)


@contextmanager
def _symbolic_namespace(tape: Tape):
    import xacro

    symbols = tape.symbols()
    root = xacro._global_symbols  # the expression namespace every xacro run starts from
    patched = [(ns, name, function) for ns in (root, root["math"]) for name, function in FUNCTIONS.items()]
    original_load_yaml = root["xacro"]["load_yaml"]

    def load_yaml(filename):
        if filename == SYMBOLIC_PARAMETERS:
            return xacro.YamlListWrapper.wrap(dict(symbols))
        return original_load_yaml(filename)

    patched += [(root["xacro"], "load_yaml", load_yaml), (root, "load_yaml", load_yaml)]
    saved = [(ns, name, dict.__getitem__(ns, name)) for ns, name, _ in patched]
    try:
        for ns, name, value in patched:
            dict.__setitem__(ns, name, value)
        yield
    finally:
        for ns, name, value in saved:
            dict.__setitem__(ns, name, value)


def trace_xacro_file(path, subargs: Mapping[str, str], parameters: Sequence[str]) -> tuple[str, Tape]:
    """Run a Xacro file once with symbolic parameters.

    The file must read its parameters with ``xacro.load_yaml('$(arg params)')``; ``params``
    is set to :data:`SYMBOLIC_PARAMETERS` here.

    Args:
        path: The Xacro file.
        subargs: The other substitution arguments (e.g. ``config``).
        parameters: Names of the parameters the file may read.

    Returns:
        The URDF text, in which every number computed from the parameters is a token
        (:data:`cmrobot.rigid.symbolic.TOKEN`), and the tape that replays them.

    Raises:
        TraceError: the model needed a concrete number (names the expression).
        ModelError: the file does not compile.
    """
    tape = Tape(parameters)
    with _LOCK, _symbolic_namespace(tape):
        text = _run(path, dict(subargs, params=SYMBOLIC_PARAMETERS))
    return text, tape
