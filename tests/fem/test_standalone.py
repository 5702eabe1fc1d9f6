"""The FEM layer and its tests need numpy and scipy only: the layering proved at run time.

``pytest tests/fem`` runs in a subprocess whose imports are restricted by a meta-path
finder installed before pytest starts: besides the standard library only numpy, scipy,
``cmrobot`` itself (whose top level imports nothing eagerly) and the test tools (pytest,
hypothesis and their own dependencies) can be imported. Pinocchio, Meshcat, matplotlib,
PyYAML and every other dependency of the rest of cmrobot are refused with
``ModuleNotFoundError``. The only tests allowed to skip there are the two that compare
with optional peer libraries (sectionproperties, OpenSeesPy), which are refused too.
"""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: Installs the import restriction, checks it, then runs pytest (argv after "--").
BOOTSTRAP = r'''
import importlib.abc, os, sys

# python -c puts the current folder first on sys.path: drop it, so that the installed
# cmrobot is imported, as pytest does, and not the source folder cmrobot/ (which has no fem/)
sys.path[:] = [p for p in sys.path if p not in ("", os.getcwd())]

ALLOWED = set(sys.stdlib_module_names) | {
    "numpy", "scipy", "cmrobot", "tests", "conftest",
    # the test tools and what they import
    "pytest", "_pytest", "pluggy", "iniconfig", "packaging", "py", "pygments", "hypothesis",
    "_hypothesis_globals", "sortedcontainers", "attr", "attrs", "exceptiongroup", "tomli", "typing_extensions",
}
PREFIXES = ("_sysconfigdata", "_cython", "cython_runtime", "_cyutility", "__editable__", "_distutils_hack", "cmeel")

class NumpyScipyOnly(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.partition(".")[0]
        if top in ALLOWED or top.startswith(PREFIXES):
            return None
        raise ModuleNotFoundError(f"import of {name!r} refused: the FEM layer must run with numpy and scipy only",
                                  name=name)

sys.meta_path.insert(0, NumpyScipyOnly())
for name in ("pinocchio", "meshcat", "matplotlib", "yaml", "sectionproperties", "openseespy"):
    try:
        __import__(name)
    except ModuleNotFoundError:
        continue
    sys.exit(f"the import restriction let {name} through")
import pytest
sys.exit(pytest.main(sys.argv[sys.argv.index("--") + 1:]))
'''

#: Test files that need an optional library (a peer code, or sectionproperties for the
#: warping sections and their disk cache); they skip when it is missing.
PEER_TESTS = {"tests/fem/test_section_solver.py", "tests/fem/test_section_cache.py", "tests/fem/test_opensees_peer.py"}


def test_fem_tests_pass_with_numpy_and_scipy_only(tmp_path):
    report = tmp_path / "report.xml"
    env = dict(os.environ, PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")  # plugins would import more
    proc = subprocess.run(
        [sys.executable, "-c", BOOTSTRAP, "--", "-q", "-p", "no:cacheprovider", f"--junitxml={report}",
         "--ignore=tests/fem/test_standalone.py", "--ignore=tests/fem/test_typing.py", "tests/fem"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    suite = ET.parse(report).getroot().find("testsuite")
    assert suite is not None
    assert (int(suite.get("failures")), int(suite.get("errors"))) == (0, 0)
    cases = suite.findall("testcase")
    skipped = [case for case in cases if case.find("skipped") is not None]
    # a module skipped at collection is reported with an empty class name and the module as name
    skipped_files = {(case.get("classname") or case.get("name", "")).replace(".", "/") + ".py" for case in skipped}
    assert skipped_files == PEER_TESTS, sorted(skipped_files)  # the optional libraries refused, nothing else skipped
    ran = len(cases) - len(skipped)
    assert ran >= 200, f"only {ran} FEM tests ran without the optional libraries"
