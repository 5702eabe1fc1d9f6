"""Drawings of the CM robot: 2-D mechanism schematics (matplotlib), 3-D Meshcat views,
and atomic figure / page output.

Importing :mod:`viz` is cheap and has no side effects: the submodules (and matplotlib,
meshcat, pinocchio's visualizer) are imported on first use of a name, and no Meshcat server
is started until :func:`show_pose`, :func:`static_html`, :func:`export_static_html` or
:func:`start_visualizer` is called. Every server listens on 127.0.0.1 only.
"""

from __future__ import annotations

import importlib

__all__ = [
    "beam_mode_html",
    "close_visualizer",
    "export_beam_mode_html",
    "export_static_html",
    "metrics_table_markdown",
    "plot_comparison",
    "plot_cycle_profiles",
    "plot_cycle_rates",
    "plot_design_front",
    "plot_dynamics_by_payload",
    "plot_dynamics_comparison",
    "plot_dynamics_map",
    "plot_dynamics_overview",
    "plot_inertia_map",
    "plot_inertia_overview",
    "plot_measured",
    "plot_place_residuals",
    "plot_reference_fit",
    "plot_responses",
    "plot_schematic",
    "plot_schematics",
    "plot_sensitivity",
    "png_bytes",
    "save_figure",
    "show_beam_mode",
    "show_beam_response",
    "show_pose",
    "start_visualizer",
    "static_html",
]

#: Public name -> submodule that defines it.
_LOCATION = {
    "beam_mode_html": "beam_view",
    "close_visualizer": "meshcat_view",
    "export_beam_mode_html": "beam_view",
    "export_static_html": "meshcat_view",
    "metrics_table_markdown": "vibration_plots",
    "plot_comparison": "inertia_plots",
    "plot_cycle_profiles": "cycle_plots",
    "plot_cycle_rates": "cycle_plots",
    "plot_design_front": "design_plots",
    "plot_dynamics_by_payload": "dynamics_plots",
    "plot_dynamics_comparison": "dynamics_plots",
    "plot_dynamics_map": "dynamics_plots",
    "plot_dynamics_overview": "dynamics_plots",
    "plot_fixed_residual_map": "shaping_cycle_plots",
    "plot_inertia_map": "inertia_plots",
    "plot_inertia_overview": "inertia_plots",
    "plot_measured": "measure_plots",
    "plot_place_residuals": "cycle_plots",
    "plot_reference_fit": "vibration_plots",
    "plot_responses": "vibration_plots",
    "plot_schematic": "schematic",
    "plot_schematics": "schematic",
    "plot_sensitivity": "shaping_plots",
    "plot_shaper_sensitivity_hz": "shaping_cycle_plots",
    "plot_shaping_rates": "shaping_cycle_plots",
    "png_bytes": "files",
    "save_figure": "files",
    "show_beam_mode": "beam_view",
    "show_beam_response": "beam_view",
    "show_pose": "meshcat_view",
    "start_visualizer": "meshcat_view",
    "static_html": "meshcat_view",
}


def __getattr__(name: str):
    module = _LOCATION.get(name)
    if module is None:
        raise AttributeError(f"module 'viz' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
