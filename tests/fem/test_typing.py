"""The FEM layer type-checks with ``mypy --strict`` (configuration: ``[tool.mypy]`` of
pyproject.toml), under the name it is installed as, ``cmrobot.fem``.

mypy cannot follow setuptools' ``package-dir`` mapping (the folder ``fem/`` installs as
``cmrobot.fem``) nor the import hook of an editable install, so the installed FEM folder
is linked as ``cmrobot/fem`` under an empty stand-in ``cmrobot`` package: the FEM layer
imports nothing else of the project, so this checks exactly the installed files (and an
import of the rest of cmrobot from the FEM layer would fail the check).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def installed_fem_folder() -> Path:
    spec = importlib.util.find_spec("cmrobot.fem")
    assert spec is not None and spec.submodule_search_locations, "cmrobot.fem is not installed"
    return Path(next(iter(spec.submodule_search_locations)))


def test_fem_layer_is_mypy_strict_clean(tmp_path):
    root = tmp_path / "root"
    (root / "cmrobot").mkdir(parents=True)
    (root / "cmrobot" / "__init__.py").write_text("")
    (root / "cmrobot" / "fem").symlink_to(installed_fem_folder(), target_is_directory=True)
    env = dict(os.environ, MYPYPATH=str(root))
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", str(PYPROJECT), "--cache-dir", str(tmp_path / "cache"),
         "--no-error-summary", "-p", "cmrobot.fem"],
        cwd=root, env=env, capture_output=True, text=True, timeout=600,
    )
    report = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 0 and report == "", report
