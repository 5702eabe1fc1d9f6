"""Importing viz is cheap: no meshcat, no server, no pyplot; the public names resolve lazily."""

from __future__ import annotations

import json
import subprocess
import sys

from cmrobot import viz


def test_all_is_sorted_and_resolves():
    assert viz.__all__ == sorted(viz.__all__)
    for name in viz.__all__:
        assert callable(getattr(viz, name)), name
    assert set(viz.__all__) <= set(dir(viz))


def test_unknown_attribute_raises_attribute_error():
    try:
        _ = viz.no_such_function
    except AttributeError as exc:
        assert "no_such_function" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("viz.no_such_function did not raise")


def test_import_has_no_side_effects(tmp_path):
    code = (
        "import sys, json\n"
        "from cmrobot import viz\n"
        "mods = [m for m in ('meshcat', 'zmq', 'matplotlib', 'matplotlib.pyplot', 'pinocchio', 'cmrobot.viz.meshcat_view', 'cmrobot.viz.schematic') if m in sys.modules]\n"
        "import cmrobot.viz.meshcat_view\n"
        "print(json.dumps({'loaded': mods, 'servers': len(cmrobot.viz.meshcat_view._SERVERS)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60, check=True)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report == {"loaded": [], "servers": 0}
    assert "visualizer" not in out.stdout.lower()  # no "You can open the visualizer" banner: no server
