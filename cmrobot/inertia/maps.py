"""Inertia maps over the workspace, their statistics and the Table-5 comparison."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError
from cmrobot.inertia.composite import fixed_inertia, inertia_about_point, parse_point
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Robot
from cmrobot.rigid.workspace import WorkspaceGrid

__all__ = ["InertiaMap", "MapStats", "compare_maps", "inertia_map", "map_stats"]

#: Grid nodes processed together (vectorised closure check), bounding the work memory.
CHUNK_NODES = 4096

UNITS = {"angles": "deg (arrays in rad where named _rad)", "Jx": "kg m^2", "Jz": "kg m^2", "about_point": "m"}


@dataclass(frozen=True)
class MapStats:
    """Statistics of one quantity over the nodes inside the workspace (NaN nodes left out).

    Attributes:
        quantity: Its name (``"Jx"``, ``"Jz"`` in kg m^2 for an inertia map; a dynamics map's
            names carry their unit).
        mean, max, min, range: Over the inside nodes [the quantity's unit].
        argmax_host_deg, argmin_host_deg: (theta2, host thetaA3) of the extremes [deg].
        argmax_theta_deg, argmin_theta_deg: The same poses in this configuration's motor
            angles (theta2, theta3) [deg].
    """

    quantity: str
    mean: float
    max: float
    min: float
    range: float
    argmax_host_deg: tuple[float, float]
    argmin_host_deg: tuple[float, float]
    argmax_theta_deg: tuple[float, float]
    argmin_theta_deg: tuple[float, float]

    def to_dict(self) -> dict:
        """JSON-ready dict (the quantity's unit, deg)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class InertiaMap:
    """Jx and Jz of one configuration over a grid of the workspace.

    Attributes:
        config: Configuration name.
        params: Parameters of the model (SI, deg).
        grid: The grid (kind "host": every node inside; "motor": the paper's box in
            this configuration's motor angles, nodes outside A's workspace masked).
        Jx_kgm2, Jz_kgm2: Moments of inertia about the world x and z axes through
            ``about_point_m`` [kg m^2], shape grid.shape, NaN outside.
        about_point_m: Point the axes pass through [m].
        include_fixed: Whether bodies fixed to the universe (pedestal, motor 1) count.
        max_residual_m: Largest closure gap met during the sweep [m].
        units: Units of the fields.
    """

    config: str
    params: dict
    grid: WorkspaceGrid
    Jx_kgm2: np.ndarray
    Jz_kgm2: np.ndarray
    about_point_m: np.ndarray
    include_fixed: bool
    max_residual_m: float
    units: dict = field(default_factory=lambda: dict(UNITS))

    def stats(self, quantity: str) -> MapStats:
        """:class:`MapStats` of ``"Jx"`` or ``"Jz"`` over the inside nodes."""
        values = {"Jx": self.Jx_kgm2, "Jz": self.Jz_kgm2}.get(quantity)
        if values is None:
            raise InputError(f"quantity {quantity!r} must be 'Jx' or 'Jz'")
        return map_stats(self.grid, values, quantity)

    def csv_rows(self):
        """(theta2_deg, theta3_host_deg, theta3_deg, Jx_kgm2, Jz_kgm2) of the inside nodes."""
        host, theta = np.degrees(self.grid.host_theta_rad), np.degrees(self.grid.theta_rad)
        for i, j in zip(*np.nonzero(self.grid.inside)):
            yield host[i, j, 1], host[i, j, 2], theta[i, j, 2], self.Jx_kgm2[i, j], self.Jz_kgm2[i, j]


def map_stats(grid: WorkspaceGrid, values: np.ndarray, quantity: str) -> MapStats:
    """:class:`MapStats` of ``values`` (grid.shape) over the grid's inside nodes that are not NaN.

    Raises:
        InputError: no inside node has a value.
    """
    masked = np.where(grid.inside, values, np.nan)
    if not np.isfinite(masked).any():
        raise InputError(f"{quantity}: no node of the map has a value (all outside the workspace or NaN)")
    imax = np.unravel_index(np.nanargmax(masked), masked.shape)
    imin = np.unravel_index(np.nanargmin(masked), masked.shape)
    host, theta = np.degrees(grid.host_theta_rad), np.degrees(grid.theta_rad)
    vmax, vmin = float(masked[imax]), float(masked[imin])
    return MapStats(
        quantity, float(np.nanmean(masked)), vmax, vmin, vmax - vmin,
        (float(host[imax][1]), float(host[imax][2])), (float(host[imin][1]), float(host[imin][2])),
        (float(theta[imax][1]), float(theta[imax][2])), (float(theta[imin][1]), float(theta[imin][2])),
    )


def inertia_map(
    robot: Robot,
    grid: WorkspaceGrid | int = 101,
    kind: str = "host",
    theta1_rad: float = 0.0,
    theta4_rad: float = 0.0,
    about_point_m=(0.0, 0.0, 0.0),
    include_fixed: bool = True,
    progress: bool = False,
) -> InertiaMap:
    """Sweep the workspace with continuation and compute Jx, Jz at every inside node.

    A block of grid rows (:data:`CHUNK_NODES` nodes, boustrophedon order) is closed by
    :func:`~cmrobot.rigid.closure.close_sequence` (predicted from the closure solver's
    tangent, verified in one vectorised pass, Newton with continuation where needed), then
    ``crba`` gives each node's composite inertia. Memory is bounded by the grid and
    output arrays plus one block of work.

    Args:
        robot: A CM robot configuration.
        grid: A :class:`WorkspaceGrid` or the number of points per axis.
        kind: Grid kind when ``grid`` is a number (``"host"`` or ``"motor"``).
        theta1_rad, theta4_rad: Fixed host base yaw and gripper angles [rad].
        about_point_m: Point the x and z axes pass through [m].
        include_fixed: Count the bodies fixed to the universe.
        progress: Show a tqdm progress bar.
    """
    point = parse_point(about_point_m)
    if not isinstance(grid, WorkspaceGrid):
        grid = robot.workspace.grid(grid, kind=kind, theta1_rad=theta1_rad, theta4_rad=theta4_rad)
    model, solver = robot.model, robot.solver
    data = solver.data
    n2, n3 = grid.shape
    jx = np.full(grid.shape, np.nan)
    jz = np.full(grid.shape, np.nan)
    fixed = fixed_inertia(robot) if include_fixed else None
    worst = 0.0
    crba, world = pin.crba, pin.Convention.WORLD
    thetas, inside = grid.theta_rad, grid.inside
    rows_per_chunk = max(1, CHUNK_NODES // max(1, n3))
    chunks = range(0, n2, rows_per_chunk)
    if progress:
        from tqdm import tqdm

        chunks = tqdm(chunks, desc=f"inertia map {robot.config}", unit="chunk", leave=False)
    solver.reset()
    for first_row in chunks:  # a block of grid rows at a time (bounded memory), boustrophedon order
        row_cols = [(i, np.flatnonzero(inside[i])[:: 1 if i % 2 == 0 else -1]) for i in range(first_row, min(n2, first_row + rows_per_chunk))]
        cols = np.concatenate([c for _, c in row_cols])
        if cols.size == 0:
            continue
        rows = np.concatenate([np.full(c.size, i) for i, c in row_cols])
        qs, gap = close_sequence(solver, thetas[rows, cols])
        worst = max(worst, gap)
        composite = data.oYcrb  # after crba(WORLD): [0] is the composite inertia at the world origin
        spatial = []
        append = spatial.append
        for q in qs:
            crba(model, data, q, world)
            append(composite[0].matrix())
        tensor = _tensor_about(np.array(spatial), point)
        if fixed is not None:
            tensor = tensor + inertia_about_point(fixed.mass, fixed.lever, fixed.inertia, point)
        jx[rows, cols] = tensor[:, 0, 0]
        jz[rows, cols] = tensor[:, 2, 2]
    return InertiaMap(robot.config, dict(robot.params), grid, jx, jz, point, include_fixed, worst)


def _tensor_about(spatial: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Rotational inertia about ``point`` [kg m^2] from spatial inertias (k, 6, 6) at the origin
    (Pinocchio's layout: [[m I, -m [c]x], [m [c]x, I_origin]])."""
    mass = spatial[:, 0, 0]
    com = np.stack([spatial[:, 5, 1], spatial[:, 3, 2], spatial[:, 4, 0]], axis=1) / mass[:, None]
    about_origin = spatial[:, 3:, 3:]
    about_com = about_origin - inertia_about_point(mass, com, np.zeros((1, 3, 3)), np.zeros(3))
    return inertia_about_point(mass, com, about_com, point)


PERCENT_KEYS = ("mean", "max", "min")


def compare_maps(maps: dict[str, InertiaMap], baseline: str = "A") -> dict:
    """The paper's Table 5: mean/max/min of Jx, Jz per configuration and % change vs ``baseline``.

    Returns:
        ``{"baseline", "configs": {C: {"Jx": stats, "Jz": stats, "change_percent":
        {"Jx": {"mean", "max", "min"}, "Jz": {...}}}}}``; change = 100 (v - v_base) / v_base.
    """
    if baseline not in maps:
        raise InputError(f"baseline {baseline!r} is not among the maps {sorted(maps)}")
    base = {q: maps[baseline].stats(q) for q in ("Jx", "Jz")}
    out = {"baseline": baseline, "configs": {}}
    for config, m in maps.items():
        stats = {q: m.stats(q) for q in ("Jx", "Jz")}
        change = {
            q: {k: 100.0 * (getattr(stats[q], k) - getattr(base[q], k)) / getattr(base[q], k) for k in PERCENT_KEYS}
            for q in ("Jx", "Jz")
        }
        out["configs"][config] = {"Jx": stats["Jx"].to_dict(), "Jz": stats["Jz"].to_dict(), "change_percent": change}
    return out


def comparison_markdown(comparison: dict, grid_note: str = "") -> str:
    """Markdown table in the layout of the paper's Table 5."""
    base = comparison["baseline"]
    lines = [
        f"Moment of inertia over the same end-effector workspace (host-angle grid{grid_note}); "
        f"kg m^2; change relative to configuration {base}.",
        "",
        "| config | Jx mean | Jx max | Jx min | Jz mean | Jz max | Jz min |",
        "|---|---|---|---|---|---|---|",
    ]
    for config, row in comparison["configs"].items():
        cells = []
        for q in ("Jx", "Jz"):
            for k in PERCENT_KEYS:
                value = row[q][k]
                pct = row["change_percent"][q][k]
                cells.append(f"{value:.2f}" if config == base else f"{value:.2f} ({pct:+.2f} %)")
        lines.append(f"| {config} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
