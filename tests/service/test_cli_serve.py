"""``cmrobot serve`` in-process (uvicorn.run replaced): loopback by default, a warning for
any other address, the settings handed to the workers, bad options refused."""

from __future__ import annotations

import json
import os

import pytest

from cmrobot.cli import main
from cmrobot.cli.serve import is_loopback
from cmrobot.service.settings import ENV_SETTINGS


@pytest.fixture
def uvicorn_calls(monkeypatch):
    import uvicorn

    calls = []

    def fake_run(app, **kwargs):
        settings = json.loads(os.environ[ENV_SETTINGS])
        calls.append({"app": app, **kwargs, "settings": settings, "db_folder_exists": os.path.isdir(os.path.dirname(settings["jobs_db"]))})

    monkeypatch.setattr(uvicorn, "run", fake_run)
    monkeypatch.delenv(ENV_SETTINGS, raising=False)
    return calls


def test_defaults_bind_loopback_without_warning(uvicorn_calls, capsys):
    assert main(["serve"]) == 0
    (call,) = uvicorn_calls
    assert (call["host"], call["port"], call["workers"]) == ("127.0.0.1", 8000, 1)
    assert call["app"] == "cmrobot.service.app:create_app" and call["factory"] is True
    assert call["settings"]["time_limit_s"] == 30.0 and call["settings"]["warm_up"] and call["db_folder_exists"]
    assert not os.path.exists(os.path.dirname(call["settings"]["jobs_db"]))  # the private folder is removed at exit
    assert "warning" not in capsys.readouterr().err
    assert ENV_SETTINGS not in os.environ  # nothing left for the next in-process call


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "robot.example.org"])
def test_other_addresses_print_a_warning(uvicorn_calls, capsys, host):
    assert main(["serve", "--host", host, "--port", "8123", "--workers", "3", "--time-limit-s", "5", "--max-jobs", "2"]) == 0
    err = capsys.readouterr().err
    assert f"warning: --host {host} is not a loopback address" in err
    (call,) = uvicorn_calls
    assert (call["host"], call["port"], call["workers"]) == (host, 8123, 3)
    assert call["settings"]["time_limit_s"] == 5.0 and call["settings"]["max_active_jobs"] == 2


@pytest.mark.parametrize(("host", "loopback"), [("127.0.0.1", True), ("127.3.2.1", True), ("::1", True), ("[::1]", True),
                                                ("localhost", True), ("0.0.0.0", False), ("10.0.0.1", False), ("::", False)])
def test_is_loopback(host, loopback):
    assert is_loopback(host) is loopback


@pytest.mark.parametrize(("argv", "message"), [
    (["--port", "70000"], "--port 70000 must be in 1..65535"),
    (["--workers", "0"], "--workers 0 must be in 1..64"),
    (["--time-limit-s", "-1"], "time_limit_s = -1.0 must be a number"),
])
def test_bad_options_are_one_line_errors(uvicorn_calls, capsys, argv, message):
    assert main(["serve", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and not uvicorn_calls


def test_the_service_packages_are_base_dependencies():
    """``cmrobot serve`` works after ``pip install .`` alone: the packages it imports are
    requirements without an extra's marker; the old ``service`` extra still resolves."""
    import re
    from importlib.metadata import metadata, requires

    base = {re.split(r"[\s<>=!~;\[]", req, maxsplit=1)[0].lower() for req in requires("cmrobot") if "extra ==" not in req}
    assert {"fastapi", "uvicorn", "pydantic", "httptools", "uvloop", "swagger-ui-bundle-v2"} <= base
    assert "service" in metadata("cmrobot").get_all("Provides-Extra")


def test_a_missing_service_package_is_named_without_an_extra(uvicorn_calls, capsys, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_uvicorn(name, *args, **kwargs):
        if name == "uvicorn":
            raise ModuleNotFoundError("No module named 'uvicorn'", name="uvicorn")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_uvicorn)
    assert main(["serve"]) == 2
    err = capsys.readouterr().err
    assert "cannot import uvicorn" in err and "pip install ." in err and "[service]" not in err and not uvicorn_calls
