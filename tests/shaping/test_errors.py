"""Bad input to the shapers: the project's ShapingError (an InputError), naming the value
and what is allowed."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from cmrobot.errors import CMRobotError, InputError, ShapingError
from cmrobot.shaping import ei, impulse_sequence, residual_vibration, sensitivity_curve, three_hump_ei, two_hump_ei, zv, zvd, zvdd

ALL = [zv, zvd, zvdd, ei, two_hump_ei, three_hump_ei]


def test_shaping_error_is_an_input_error():
    assert issubclass(ShapingError, InputError) and issubclass(ShapingError, CMRobotError)
    assert issubclass(ShapingError, ValueError)


@pytest.mark.parametrize("design", ALL)
@pytest.mark.parametrize("frequency_hz", [0.0, -3.0, float("nan"), float("inf"), "fast"])
def test_bad_design_frequency(design, frequency_hz):
    with pytest.raises(ShapingError, match=r"frequency_hz.*(> 0|positive)") as info:
        design(frequency_hz)
    assert repr(frequency_hz) in str(info.value) or str(frequency_hz) in str(info.value)


@pytest.mark.parametrize("design", ALL)
@pytest.mark.parametrize("zeta", [-0.01, 1.0, 1.5, float("nan")])
def test_bad_damping_ratio(design, zeta):
    with pytest.raises(ShapingError, match=r"damping_ratio = .* outside \[0, 1\)"):
        design(2.0, damping_ratio=zeta)


@pytest.mark.parametrize("design", [ei, two_hump_ei, three_hump_ei])
@pytest.mark.parametrize("v", [0.0, 1.0, -0.1, 1.2, float("nan")])
def test_bad_tolerable_vibration(design, v):
    with pytest.raises(ShapingError, match=r"tolerable_vibration = .* outside \(0, 1\)"):
        design(2.0, tolerable_vibration=v)


@pytest.mark.parametrize(("times_s", "amplitudes", "match"), [
    ([0.0, 0.1], [1.0], "2 times_s but 1 amplitudes"),
    ([-0.1, 0.1], [0.5, 0.5], r"negative impulse time\(s\) \[-0.1\]"),
    ([0.0, 0.2, 0.1], [0.2, 0.3, 0.5], "not increasing"),
    ([0.0, 0.1], [0.5, 0.6], r"sum to 1\.1.*not 1"),
    ([0.0, np.nan], [0.5, 0.5], "finite"),
    ([], [], "at least one impulse"),
    ([[0.0, 0.1]], [[0.5, 0.5]], "1-D"),
])
def test_bad_custom_sequence(times_s, amplitudes, match):
    with pytest.raises(ShapingError, match=match):
        impulse_sequence(times_s, amplitudes)


def test_bad_residual_and_sensitivity_input():
    with pytest.raises(ShapingError, match=r"frequency_hz must be finite and >= 0, got \[-1.0\]"):
        residual_vibration(zv(2.0), [1.0, -1.0])
    with pytest.raises(ShapingError, match=r"tolerance = 1.5 is outside \(0, 1\)"):
        sensitivity_curve(zv(2.0), tolerance=1.5)
    with pytest.raises(ShapingError, match="pass reference_frequency_hz"):
        sensitivity_curve(impulse_sequence([0, 0.1], [0.5, 0.5]))
    with pytest.raises(ShapingError, match="strictly increasing"):
        sensitivity_curve(zv(2.0), ratios=[1.0, 0.5])
    with pytest.raises(ShapingError, match="read .designs"):
        _ = zv(2.0).convolve(zv(5.0)).design_frequency_hz
    with pytest.raises(ShapingError, match="expected a Shaper"):
        zv(2.0).convolve([0.5, 0.5])


def test_shaper_arrays_are_read_only():
    shaper = zv(2.0)
    with pytest.raises(ValueError):
        shaper.amplitudes[0] = 1.0


#: The robot-aware modules of the package (shaped moves, the mode map, the cycle comparison):
#: they use cmrobot.motion and cmrobot.dynamics and are imported on first use.
ROBOT_AWARE = {"moves.py", "schedule.py", "comparison.py"}


def test_shaping_imports_only_numpy_scipy_and_the_errors():
    """The shapers are pure mathematics: nothing of the robot layers (but for the robot-aware modules)."""
    import cmrobot.shaping

    allowed = {"numpy", "scipy", "math", "functools", "dataclasses", "__future__", "importlib"}  # importlib: the lazy names
    for path in Path(cmrobot.shaping.__file__).parent.glob("*.py"):
        if path.name in ROBOT_AWARE:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) else []
            for name in names:
                assert name.split(".")[0] in allowed or name == "cmrobot.errors" or name.startswith("cmrobot.shaping"), \
                    f"{path.name} imports {name}"


def test_importing_shaping_loads_no_robot_layer(tmp_path):
    """``import cmrobot.shaping`` stays light: the robot-aware names are imported on first use.
    Run outside the checkout: ``python -c`` puts the working folder first on sys.path, and the
    checkout's cmrobot/ is not the installed package (fem/ and viz/ are mapped into it)."""
    import subprocess
    import sys

    code = ("import sys, cmrobot.shaping as s; assert 'pinocchio' not in sys.modules and 'cmrobot.motion' not in sys.modules; "
            "s.shape_move; assert 'cmrobot.motion' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120, cwd=tmp_path)

