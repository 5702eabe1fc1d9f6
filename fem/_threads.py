"""Best-effort limiting of OpenBLAS threads for small dense problems (private).

The reduced systems handled here are small (hundreds of DOFs).  For such
sizes multi-threaded OpenBLAS gains nothing and, on a loaded machine, its
spinning worker threads made dense eigen-solutions and small matrix products
10–20× slower and erratic (measured: a 5,000-step modal run of a 360-DOF
frame took 0.07 s single-threaded and 1.4 s with threads on a 2-core machine
with one busy core).  :func:`blas_threads` temporarily sets the thread count
of every OpenBLAS library loaded in the process (found in ``/proc/self/maps``,
symbols ``*openblas_set_num_threads*``) and restores it afterwards.  If
nothing can be found (other BLAS, other OS) it does nothing.  Set the
environment variable ``FEM_BLAS_THREADS=0`` to disable the limiting.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import threading
from collections.abc import Callable, Iterator
from typing import TypeAlias

#: A pair (get_num_threads, set_num_threads) of one loaded OpenBLAS library.
_Control: TypeAlias = tuple[Callable[[], int], Callable[[int], None]]

_LOCK = threading.Lock()
_CACHE: list[_Control] | None = None
_NAMES = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)


def _controls() -> list[_Control]:
    global _CACHE
    if _CACHE is not None:
        return _CACHE
    found: list[_Control] = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and "/" in line}
    except OSError:
        paths = set()
    for p in sorted(paths):
        try:
            lib = ctypes.CDLL(p, mode=getattr(os, "RTLD_NOLOAD", 0) | ctypes.RTLD_GLOBAL)
        except OSError:
            continue
        for get_name, set_name in _NAMES:
            g, s = getattr(lib, get_name, None), getattr(lib, set_name, None)
            if g is not None and s is not None:
                g.restype = ctypes.c_int
                s.argtypes = [ctypes.c_int]
                found.append((g, s))
                break
    _CACHE = found
    return found


@contextlib.contextmanager
def blas_threads(n: int = 1) -> Iterator[None]:
    """Context manager: run the block with at most ``n`` OpenBLAS threads."""
    if os.environ.get("FEM_BLAS_THREADS", "1") == "0":
        yield
        return
    with _LOCK:
        ctl = _controls()
        old = [g() for g, _ in ctl]
        for (_, s), o in zip(ctl, old):
            s(min(n, o))
    try:
        yield
    finally:
        with _LOCK:
            for (_, s), o in zip(ctl, old):
                s(o)
