"""Fixtures of the service tests: the app through ASGI (``client``), a real ``cmrobot serve``
subprocess on a free loopback port (``served``), reference robots of the in-process API
(``reference``) and a headless Chromium driven by Playwright (``browser``).

Test modules cannot ``import conftest`` reliably under ``--import-mode=importlib``, so the
shared helpers reach them only as fixtures.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

import pytest

import cmrobot

#: The system browser (Debian package ``chromium``); never a downloaded one.
CHROMIUM = "/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else shutil.which("chromium")
#: Headless flags: no sandbox (root in CI), software WebGL (no GPU), no network of its own.
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


@functools.cache
def _reference_robot(config: str, params: tuple):
    return cmrobot.load(config, **dict(params))


@pytest.fixture(scope="session")
def reference():
    """``reference(config, **params) -> Robot`` of the in-process API (cached)."""

    def make(config: str, **params):
        robot = _reference_robot(config, tuple(sorted(params.items())))
        return robot

    return make


@pytest.fixture(scope="module")
def client():
    """A TestClient of the app with the default settings (lifespan run: job thread started)."""
    from fastapi.testclient import TestClient

    from cmrobot.service import create_app

    with TestClient(create_app(), raise_server_exceptions=False) as test_client:
        yield test_client


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclasses.dataclass(frozen=True)
class Served:
    """A running ``cmrobot serve``: its process, port and base URL."""

    proc: subprocess.Popen
    port: int
    url: str
    log_path: str

    def log(self) -> str:
        with open(self.log_path, encoding="utf-8", errors="replace") as handle:
            return handle.read()[-4000:]


def start_served(workers: int, timeout_s: float = 60.0) -> Served:
    """Start ``python -m cmrobot serve`` and wait (bounded) until it answers."""
    port = free_port()
    log = tempfile.NamedTemporaryFile(prefix="cmrobot-serve-", suffix=".log", delete=False)
    # cwd outside the source tree: ``-m`` puts the cwd first on sys.path, and the tests run
    # against the installed package
    proc = subprocess.Popen([sys.executable, "-m", "cmrobot", "serve", "--port", str(port), "--workers", str(workers)],
                            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, cwd=tempfile.gettempdir())
    log.close()
    served = Served(proc, port, f"http://127.0.0.1:{port}", log.name)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"cmrobot serve exited with {proc.returncode}:\n{served.log()}")
        try:
            with urllib.request.urlopen(f"{served.url}/v1/parameters", timeout=5) as response:
                if response.status == 200:
                    return served
        except OSError:
            time.sleep(0.2)
    stop_served(served)
    raise AssertionError(f"cmrobot serve did not answer within {timeout_s} s:\n{served.log()}")


def stop_served(served: Served) -> None:
    """Stop the server (SIGTERM: uvicorn shuts down gracefully), killed if it lingers."""
    if served.proc.poll() is None:
        served.proc.terminate()
        try:
            served.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            served.proc.kill()
            served.proc.wait(timeout=10)
    os.unlink(served.log_path)


@pytest.fixture(scope="session")
def served():
    """A real ``cmrobot serve --workers 2`` on a free loopback port, for the whole session."""
    server = start_served(workers=2)
    try:
        yield server
    finally:
        stop_served(server)


@pytest.fixture(scope="session")
def browser():
    """Playwright's Chromium: the system ``/usr/bin/chromium`` (skips when it is not installed)."""
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (CI installs the Debian package 'chromium')")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield chromium
        finally:
            chromium.close()
