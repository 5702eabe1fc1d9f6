"""The examples run and give the library's numbers."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

import cmrobot
from cmrobot.inertia.composite import composite_inertia


def load_example(name: str):
    path = Path(__file__).resolve().parents[1] / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_quick_tour():
    numbers = load_example("quick_tour").tour("D", (0.0, 10.0, 40.0, 0.0))
    np.testing.assert_allclose(numbers["motor_angles_deg"], [0.0, 10.0, 50.0, 0.0], atol=1e-12)
    robot = cmrobot.load("D")
    expected = composite_inertia(robot, theta_rad=np.radians([0, 10, 40, 0]), host=True)
    np.testing.assert_allclose(numbers["Jx_kgm2"], expected.Jx_kgm2, rtol=1e-10)
    assert numbers["A13_m"][1] > 0.5 and 1.0 < numbers["first_frequency_hz"] < 200.0 and numbers["max_z_mm"] > 0.0
