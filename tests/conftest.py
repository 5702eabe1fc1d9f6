"""Shared fixtures: robots are compiled once per session (xacro is the slow part), and the
TCP sockets a process listens on (``listening_sockets``, read from /proc: servers must bind
127.0.0.1 only).

cmrobot is imported inside the fixtures, so that ``pytest tests/fem`` needs no more than
numpy and scipy (the FEM layer's own dependencies).
"""

from __future__ import annotations

import functools
import os
import re
import socket
from pathlib import Path

import pytest

#: The configurations, host first (cmrobot.CONFIGURATIONS; literal here, see above).
CONFIGURATIONS = ("A", "B", "C", "D")


@functools.cache
def _robot(config: str):
    import cmrobot

    return cmrobot.load(config)


@pytest.fixture(params=CONFIGURATIONS)
def any_robot(request):
    """Each configuration A-D in turn."""
    return _robot(request.param)


@pytest.fixture
def robots():
    """Dict config -> robot for A-D."""
    return {c: _robot(c) for c in CONFIGURATIONS}


@pytest.fixture
def auto_worker_first(monkeypatch):
    """An ``auto`` session's own process takes no block until a worker has finished one: a
    test that compares ``auto`` with ``serial`` then surely compares a worker's numbers (left
    alone, this process may run every block before its worker is up)."""
    from cmrobot.executors import _AutoSession

    run_here = _AutoSession._run_here

    def after_a_worker(self, function, blocks, desc, shared, bar):
        import time

        deadline = time.monotonic() + 300.0  # a worker up and through one block; never a hang
        with shared.cv:
            while shared.done < 1 and shared.error is None:
                if time.monotonic() > deadline:
                    pytest.fail("no auto worker finished a block within 300 s")
                shared.cv.wait(0.1)
        return run_here(self, function, blocks, desc, shared, bar)

    monkeypatch.setattr(_AutoSession, "_run_here", after_a_worker)


@pytest.fixture(autouse=True, scope="session")
def _private_cache_dir(tmp_path_factory):
    """The tests' own disk cache (section solutions, fem.section_solver): never the user's."""
    os.environ["CMROBOT_CACHE_DIR"] = str(tmp_path_factory.mktemp("cmrobot-cache"))


# -- listening sockets from /proc -----------------------------------------------------------
TCP_LISTEN = "0A"  # state column of /proc/net/tcp{,6}


def _hex_ip(text: str) -> str:
    """Address of /proc/net/tcp{,6} (little-endian 32-bit words) as text."""
    raw = bytes.fromhex(text)
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    return socket.inet_ntop(socket.AF_INET if len(words) == 4 else socket.AF_INET6, words)


def _listening_sockets(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every TCP socket of process ``pid`` in the LISTEN state (from /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        m = re.fullmatch(r"socket:\[(\d+)\]", target)
        if m:
            inodes.add(m.group(1))
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as handle:
            next(handle)
            for row in handle:
                fields = row.split()
                local, state, inode = fields[1], fields[3], fields[9]
                if state == TCP_LISTEN and inode in inodes:
                    address, port = local.split(":")
                    out.add((_hex_ip(address), int(port, 16)))
    return out


@pytest.fixture(scope="session")
def listening_sockets():
    """``listening_sockets(pid) -> {(address, port)}`` of the TCP sockets ``pid`` listens on."""
    return _listening_sockets
