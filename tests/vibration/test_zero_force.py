"""A zero force is refused: it excites nothing, and the paths that took it answered nonsense.

``cmrobot vibration --force-n 0`` exited 0 printing "Z period nan s"; ``cmrobot dynamics-map
--force-n 0`` ended in a ZeroDivisionError traceback (its changes divide by the baseline's
zero amplitudes); the service answered 200. Found by feeding zero, NaN, inf, negative and
huge values to every command of the audit.
"""

from __future__ import annotations

import pytest

from cmrobot.cli.main import main
from cmrobot.dynamics.vibration import Excitation
from cmrobot.errors import InputError


@pytest.mark.parametrize("kind", ["rectangular", "half-sine", "release"])
def test_a_zero_force_is_refused(kind):
    with pytest.raises(InputError, match=r"force_n = 0(\.0)? N excites nothing"):
        Excitation(kind, 0.0)
    with pytest.raises(InputError, match="zero at every sample"):
        Excitation("series", series_t_s=(0.0, 0.01), series_f_n=(0.0, 0.0))


@pytest.mark.parametrize("command", [["vibration"], ["dynamics-map", "--grid", "3", "--quiet"]])
def test_commands_refuse_a_zero_force_in_one_line(tmp_path, capsys, command):
    out = tmp_path / "out"
    status = main([*command, "--config", "D", "--force-n", "0", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    assert "Traceback" not in err and err.count("\n") == 1 and "excites nothing" in err
    assert not out.exists()
