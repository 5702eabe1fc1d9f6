"""Modes, residual vibration, their maps over the workspace and the fit of the beam model
to a measured response."""

from cmrobot.dynamics.fit import (
    Reference,
    VibrationFit,
    fit_vibration,
    load_reference_csv,
)
from cmrobot.dynamics.maps import (
    DEFAULT_N_MODES,
    DynamicsMap,
    compare_dynamics_maps,
    dynamics_comparison_markdown,
    dynamics_map,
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
    "DEFAULT_N_MODES",
    "DynamicsMap",
    "Excitation",
    "ModesResult",
    "Reference",
    "VibrationFit",
    "VibrationResult",
    "beam_model_at",
    "compare_dynamics_maps",
    "dynamics_comparison_markdown",
    "dynamics_map",
    "fit_vibration",
    "load_reference_csv",
    "natural_frequencies",
    "simulate_vibration",
]
