"""Modes, residual vibration, their maps over the workspace, measured responses and the
calibration of the beam model.

The names below are imported on first use (``import cmrobot.dynamics`` loads none of the
submodules: the calibration's scipy.optimize / scipy.stats stay out of a command that maps
the dynamics).
"""

from __future__ import annotations

import importlib

#: Public name -> module that defines it.
_LAZY = {
    "DEFAULT_DAMPING": "cmrobot.dynamics.vibration",
    "Calibration": "cmrobot.dynamics.calibration",
    "DEFAULT_N_MODES": "cmrobot.dynamics.maps",
    "DynamicsComparison": "cmrobot.dynamics.maps",
    "DynamicsMap": "cmrobot.dynamics.maps",
    "Excitation": "cmrobot.dynamics.vibration",
    "Identifiability": "cmrobot.dynamics.identifiability",
    "MarkerTrack": "cmrobot.dynamics.measure",
    "MeasuredResponse": "cmrobot.dynamics.measure",
    "MetricTarget": "cmrobot.dynamics.targets",
    "ModesResult": "cmrobot.dynamics.vibration",
    "PayloadDynamicsMaps": "cmrobot.dynamics.payload_maps",
    "Reference": "cmrobot.dynamics.reference",
    "SeriesTarget": "cmrobot.dynamics.targets",
    "VibrationResult": "cmrobot.dynamics.vibration",
    "analyse_sensitivity": "cmrobot.dynamics.identifiability",
    "beam_model_at": "cmrobot.dynamics.vibration",
    "calibrate": "cmrobot.dynamics.calibration",
    "identifiability_at": "cmrobot.dynamics.calibration",
    "load_marker_csv": "cmrobot.dynamics.measure",
    "compare_dynamics_maps": "cmrobot.dynamics.maps",
    "dynamics_comparison_markdown": "cmrobot.dynamics.maps",
    "dynamics_map": "cmrobot.dynamics.maps",
    "dynamics_maps_by_payload": "cmrobot.dynamics.payload_maps",
    "load_reference_csv": "cmrobot.dynamics.reference",
    "measure_track": "cmrobot.dynamics.measure",
    "natural_frequencies": "cmrobot.dynamics.vibration",
    "parse_metric_target": "cmrobot.dynamics.targets",
    "simulate_vibration": "cmrobot.dynamics.vibration",
    "write_reference_csv": "cmrobot.dynamics.reference",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cmrobot.dynamics' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
