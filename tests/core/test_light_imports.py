"""The command line imports what a command needs: the parser and the dynamics map load
neither the calibration's optimizer nor statistics, signals or splines (scipy.stats alone
took ~1 s of every command's start); those load where they are used."""

from __future__ import annotations

import subprocess
import sys

#: Modules no map command needs; imported where the calibration, the fits and the IK use them.
HEAVY = ("scipy.stats", "scipy.signal", "scipy.optimize", "scipy.interpolate")


def test_the_parser_and_the_dynamics_map_leave_the_heavy_modules_out(tmp_path):
    """Run outside the checkout (``python -c`` puts the working folder first on sys.path)."""
    code = ("import sys; from cmrobot.cli.main import get_argument_parser; get_argument_parser(); "
            "import cmrobot.dynamics.maps, cmrobot.dynamics; cmrobot.dynamics.dynamics_map; "
            f"loaded = [m for m in {HEAVY!r} if m in sys.modules]; assert not loaded, loaded; "
            "from cmrobot.dynamics.signals import lowpass; import numpy as np; lowpass(np.sin(np.arange(4000) * 1e-3), dt_s=1e-3, cutoff_hz=20.0); "
            "assert 'scipy.signal' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120, cwd=tmp_path)
