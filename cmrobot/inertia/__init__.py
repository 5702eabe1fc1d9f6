"""Composite inertia (the paper's eq. 5/6), its maps over the workspace, the Table-5
comparison, maps of any URDF over two joints, and the fit to the paper's figures."""

from cmrobot.inertia.composite import InertiaResult, composite_inertia
from cmrobot.inertia.generic_map import JointGridMap, joint_grid_map
from cmrobot.inertia.maps import (
    InertiaComparison,
    InertiaMap,
    MapStats,
    compare_maps,
    comparison_markdown,
    inertia_map,
)

__all__ = [
    "InertiaComparison",
    "InertiaMap",
    "InertiaResult",
    "JointGridMap",
    "MapStats",
    "compare_maps",
    "comparison_markdown",
    "composite_inertia",
    "inertia_map",
    "joint_grid_map",
]
