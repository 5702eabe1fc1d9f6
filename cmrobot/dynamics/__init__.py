"""Modes, residual vibration, their maps over the workspace, measured responses and the
calibration of the beam model."""

from cmrobot.dynamics.calibration import (
    Calibration,
    calibrate,
    identifiability_at,
)
from cmrobot.dynamics.identifiability import (
    Identifiability,
    analyse_sensitivity,
)
from cmrobot.dynamics.maps import (
    DEFAULT_N_MODES,
    DynamicsComparison,
    DynamicsMap,
    compare_dynamics_maps,
    dynamics_comparison_markdown,
    dynamics_map,
)
from cmrobot.dynamics.measure import (
    MarkerTrack,
    MeasuredResponse,
    load_marker_csv,
    measure_track,
)
from cmrobot.dynamics.payload_maps import (
    PayloadDynamicsMaps,
    dynamics_maps_by_payload,
)
from cmrobot.dynamics.reference import (
    Reference,
    load_reference_csv,
    write_reference_csv,
)
from cmrobot.dynamics.targets import (
    MetricTarget,
    SeriesTarget,
    parse_metric_target,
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
    "Calibration",
    "DEFAULT_N_MODES",
    "DynamicsComparison",
    "DynamicsMap",
    "Excitation",
    "Identifiability",
    "MarkerTrack",
    "MeasuredResponse",
    "MetricTarget",
    "ModesResult",
    "PayloadDynamicsMaps",
    "Reference",
    "SeriesTarget",
    "VibrationResult",
    "analyse_sensitivity",
    "beam_model_at",
    "calibrate",
    "identifiability_at",
    "load_marker_csv",
    "compare_dynamics_maps",
    "dynamics_comparison_markdown",
    "dynamics_map",
    "dynamics_maps_by_payload",
    "load_reference_csv",
    "measure_track",
    "natural_frequencies",
    "parse_metric_target",
    "simulate_vibration",
    "write_reference_csv",
]
