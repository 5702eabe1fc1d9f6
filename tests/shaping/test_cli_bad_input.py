"""Bad input to ``cmrobot shaping`` and :func:`cmrobot.shaping.comparison.compare_config`:
one line naming the value and what is allowed, exit status 2, no traceback, no folder --
refused before any mode map or leg is computed."""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot.cli.main import main
from cmrobot.errors import InputError, ShapingError
from cmrobot.motion.pattern import load_pattern
from cmrobot.shaping.comparison import compare_config
from cmrobot.shaping.design import design_shaper, scurve_shaper


@pytest.mark.parametrize(("option", "value", "named"), [
    ("--rate-hz", "0", "rate_hz = 0.0"),            # was a ZeroDivisionError traceback
    ("--rate-hz", "-5", "rate_hz = -5.0"),
    ("--rate-hz", "inf", "rate_hz = inf"),
    ("--payload-kg", "0,0", "'0,0' names a mass twice"),  # was deduplicated silently
    ("--payload-kg", "20,0,20", "names a mass twice"),
    ("--payload-kg", "-1", "'-1'"),
    ("--payload-kg", "nan", "'nan'"),
    ("--shape-modes", "in_plane,in_plane", "'in_plane,in_plane'"),  # was ZV convolved with itself
    ("--shape-modes", "bogus", "'bogus' must name one or both of in_plane, lateral"),
    ("--shape-modes", "", "''"),
    ("--tolerance-m", "0", "tolerance_m = 0.0"),
    ("--modes", "0", "n_modes = 0"),
    ("--grid", "1000000", "grid = 1000000"),
])
def test_cli_refuses(tmp_path, capsys, option, value, named):
    out = tmp_path / "report"
    status = main(["shaping", "--pattern", "pallet_4x3x4", "--config", "A", option, value, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert named in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("options", "match"), [
    ({"rate_hz": 0.0}, r"rate_hz = 0.0 must be a finite number in \[.*\] Hz"),
    ({"n_modes": 2.5}, r"n_modes = 2.5 must be an integer"),
    ({"payloads_kg": (0.0, 0.0)}, r"payloads_kg = \[0.0, 0.0\] names a payload twice"),
    ({"payloads_kg": ()}, r"payloads_kg = \[\] must be one or more"),
    ({"payloads_kg": (0.0, float("inf"))}, r"payloads_kg = \[0.0, inf\] must be one or more finite masses"),
    ({"modes": ("in_plane", "in_plane")}, r"modes \['in_plane', 'in_plane'\] must name one or both"),
    ({"modes": ()}, r"modes \[\] must name one or both"),
])
def test_compare_config_refuses_up_front(options, match):
    pattern = load_pattern("pallet_4x3x4")
    with pytest.raises(InputError, match=match):  # ShapingError is an InputError
        compare_config("A", pattern, grid=2, **options)


@pytest.mark.parametrize(("call", "match"), [
    # a broadcasting ValueError traceback before
    (lambda: design_shaper("zv", [5.0], []), r"damping_ratios has 0 values for 1 frequencies"),
    (lambda: design_shaper("zv", [5.0, 6.0], [0.02, 0.02, 0.02]), r"damping_ratios has 3 values for 2 frequencies"),
    # 4**40 impulses convolved before (a hang): bounded up front
    (lambda: design_shaper("zvdd", list(np.linspace(1.0, 50.0, 40)), 0.02), r"1 to 3 numbers \[Hz\].*\(40,\)"),
    # a 3.6 TiB allocation before (MemoryError): one period of 1e-9 Hz over a 2 ms step
    (lambda: scurve_shaper(1e-9, dt_s=0.002), r"frequency_hz = 1e-09 Hz at dt_s = 0.002 s needs 5e\+11 impulses"),
])
def test_shaper_designs_are_bounded_and_checked(call, match):
    with pytest.raises(ShapingError, match=match):
        call()


def test_the_bounds_leave_the_designs_in_use():
    """Three modes (the service's most) and the S-curve of a 0.5 Hz mode at 500 Hz still design."""
    assert len(design_shaper("ei3", [3.0, 7.0, 11.0], 0.02).amplitudes) > 0
    assert len(scurve_shaper(0.5, dt_s=0.002).amplitudes) == 1000
