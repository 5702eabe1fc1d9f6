"""Modes, residual vibration and the fit of the beam model to a measured response."""

from cmrobot.dynamics.fit import (
    Reference,
    VibrationFit,
    fit_vibration,
    load_reference_csv,
)
from cmrobot.dynamics.vibration import (
    DEFAULT_DAMPING,
    Excitation,
    ModesResult,
    VibrationResult,
    beam_model_at,
    natural_frequencies,
    simulate_vibration,
)

__all__ = [
    "DEFAULT_DAMPING",
    "Excitation",
    "ModesResult",
    "Reference",
    "VibrationFit",
    "VibrationResult",
    "beam_model_at",
    "fit_vibration",
    "load_reference_csv",
    "natural_frequencies",
    "simulate_vibration",
]
