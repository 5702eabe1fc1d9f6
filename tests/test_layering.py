"""The layering the tree shows is the layering the imports have (import-linter)."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _installed_tree(target: Path) -> Path:
    """A copy of the package as installed (cmrobot with fem/, viz/ mapped inside it),
    wherever this environment has it (an editable install maps folders from the repo)."""
    root = target / "cmrobot"
    base = Path(importlib.util.find_spec("cmrobot").submodule_search_locations[0])
    shutil.copytree(base, root, ignore=shutil.ignore_patterns("__pycache__"))
    for sub in ("fem", "viz", "urdf"):
        where = Path(importlib.util.find_spec(f"cmrobot.{sub}").submodule_search_locations[0])
        if not (root / sub).exists():
            shutil.copytree(where, root / sub, ignore=shutil.ignore_patterns("__pycache__"))
    return target


def test_imports_respect_the_layers(tmp_path):
    tree = _installed_tree(tmp_path / "site")
    lint = Path(sys.executable).with_name("lint-imports")
    out = subprocess.run([str(lint), "--no-cache", str(REPO / "pyproject.toml")], cwd=tree, capture_output=True, text=True,
                         timeout=120, env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stdout + out.stderr
    assert "1 kept, 0 broken" in out.stdout, out.stdout


def test_every_part_of_the_package_has_a_layer():
    """A subpackage or module missing from the contract would be checked against nothing."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    contract = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]
    named = {part.strip() for layer in contract["layers"] for part in layer.split("|")}
    parts = {p.stem if p.suffix == ".py" else p.name for p in (REPO / "cmrobot").iterdir()
             if (p.suffix == ".py" or (p / "__init__.py").exists()) and p.stem not in ("__init__", "__main__")}
    parts |= {"fem", "viz"}  # mapped into cmrobot by package-dir
    assert parts - named == set(), f"not in any layer of pyproject.toml's contract: {sorted(parts - named)}"
