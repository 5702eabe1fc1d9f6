"""Inertia maps over the workspace, their statistics and the Table-5 comparison."""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError
from cmrobot.executors import Executor, Session
from cmrobot.inertia.composite import fixed_inertia, inertia_about_point, parse_point
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.rigid.cache import robot_for, urdf_sha256
from cmrobot.rigid.closure import close_sequence
from cmrobot.rigid.robot import Robot
from cmrobot.rigid.workspace import WorkspaceGrid
from cmrobot.sweep import BlockStore, run_sweep

__all__ = ["BLOCK_NODES", "InertiaComparison", "InertiaMap", "MapBlock", "MapStats", "compare_maps", "inertia_map", "map_stats", "solve_map_block"]

#: Grid nodes per block at most (whole rows; at least one row): the unit of work of an
#: executor, solved in one vectorised closure check, bounding the work memory.
BLOCK_NODES = 4096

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


def inertia_map(
    robot: Robot,
    grid: WorkspaceGrid | int = 101,
    *,
    kind: str = "host",
    theta1_rad: float = 0.0,
    theta4_rad: float = 0.0,
    about_point_m=(0.0, 0.0, 0.0),
    include_fixed: bool = True,
    progress: bool | None = False,
    executor: Executor | Session | None = None,
    rows_per_block: int | None = None,
    on_progress: Callable[[float], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
    store_dir: str | os.PathLike | None = None,
) -> InertiaMap:
    """Sweep the workspace with continuation and compute Jx, Jz at every inside node.

    The grid is cut into blocks of whole rows (:class:`MapBlock`), solved by
    :func:`solve_map_block` on ``executor``. Each block starts cold (a Newton solve of its
    first node) and continues along its rows in boustrophedon order: its nodes are
    predicted from the closure solver's tangent and their closure verified in one
    vectorised pass (nodes that are not closed are solved by Newton with continuation),
    then ``crba`` gives each node's composite inertia. The decomposition depends on the
    grid only, so the numbers are the same whatever the executor. Memory: the grid and
    output arrays, the blocks' results (16 B per node) and one block of work.

    Args:
        robot: A CM robot configuration (from :func:`cmrobot.load`; a robot from
            ``load_urdf`` maps with the serial executor only).
        grid: A :class:`WorkspaceGrid` or the number of points per axis.
        kind: Grid kind when ``grid`` is a number (``"host"`` or ``"motor"``).
        theta1_rad, theta4_rad: Fixed host base yaw and gripper angles [rad].
        about_point_m: Point the x and z axes pass through [m].
        include_fixed: Count the bodies fixed to the universe.
        progress: Show a progress bar of the blocks (None: only on a terminal).
        executor: Where the blocks run (:class:`~cmrobot.executors.Executor` or an open
            :class:`~cmrobot.executors.Session`); default serial, in this process.
        rows_per_block: Grid rows per block; default: as many as fit in
            :data:`BLOCK_NODES` nodes.
        on_progress: Called with the fraction of blocks done (0-1] as they finish.
        cancelled: Asked between blocks (batches of the executor's parallelism); True
            stops the map with SweepCancelled.
        store_dir: A directory the blocks' results are written to as they finish, and
            read back from instead of computed: a map that stopped (cancelled, killed)
            resumes there with the same arguments. A directory holding another map is refused.

    The blocks run on the sweep engine (:func:`cmrobot.sweep.run_sweep`).

    Raises:
        SweepError: a block failed on every attempt (e.g. its loops do not close).
        SweepCancelled: ``cancelled()`` was true between two blocks.
        InputError: ``store_dir`` holds another map.
    """
    point = parse_point(about_point_m)
    if not isinstance(grid, WorkspaceGrid):
        grid = robot.workspace.grid(grid, kind=kind, theta1_rad=theta1_rad, theta4_rad=theta4_rad)
    executor = Executor() if executor is None else executor
    n2, n3 = grid.shape
    if rows_per_block is None:
        rows_per_block = max(1, BLOCK_NODES // n3)
    if not (isinstance(rows_per_block, (int, np.integer)) and rows_per_block >= 1):
        raise InputError(f"rows_per_block = {rows_per_block!r} must be an integer >= 1 (grid rows per block)")
    if executor.kind != "serial" and robot.config not in CONFIGURATIONS:
        raise InputError(f"robot {robot.config!r} is not a configuration A-D loaded by cmrobot.load: workers cannot rebuild "
                         f"it; map it with executor 'serial'")
    blocks = _blocks(robot, grid, int(rows_per_block), point, include_fixed)
    # serial: the caller's robot itself; elsewhere each worker rebuilds (and checks) it
    function = functools.partial(_solve_block, robot) if executor.kind == "serial" else solve_map_block
    store = None if store_dir is None else BlockStore(store_dir, _identity(blocks, grid, rows_per_block))
    results = run_sweep(function, blocks, executor=executor, desc=f"inertia map {robot.config}", progress=progress,
                        on_progress=on_progress, cancelled=cancelled, store=store)
    jx = np.full(grid.shape, np.nan)
    jz = np.full(grid.shape, np.nan)
    worst = 0.0
    for index, (block_jx, block_jz, block_worst) in results:  # folded in as they come
        block = blocks[index]
        rows = slice(block.first_row, block.first_row + block.inside.shape[0])
        jx[rows], jz[rows] = block_jx, block_jz
        worst = max(worst, block_worst)
    return InertiaMap(robot.config, dict(robot.params), grid, jx, jz, point, include_fixed, worst)


@dataclass(frozen=True)
class MapBlock:
    """Whole grid rows of an inertia map, as plain data (what a worker receives).

    Attributes:
        config, params, tol_m: The robot (rebuilt by a worker with
            :func:`~cmrobot.rigid.cache.robot_for`); closure tolerance [m].
        urdf_sha256: Digest of the caller's URDF, checked against the rebuilt robot.
        first_row: Index of the block's first grid row.
        theta_rad: Motor angles of the block's rows [rad], shape (rows, n3, 4).
        inside: Nodes in the workspace, shape (rows, n3).
        about_point_m: Point the x and z axes pass through [m].
        include_fixed: Count the bodies fixed to the universe.
        label: The block and its poses, in words (quoted when it fails).
        payload: The robot's payload (:class:`~cmrobot.rigid.payload.Payload`) or None.
    """

    config: str
    params: dict
    tol_m: float
    urdf_sha256: str
    first_row: int
    theta_rad: np.ndarray
    inside: np.ndarray
    about_point_m: np.ndarray
    include_fixed: bool
    label: str
    payload: object = None


def _blocks(robot: Robot, grid: WorkspaceGrid, rows_per_block: int, point: np.ndarray, include_fixed: bool) -> list[MapBlock]:
    """The blocks of rows that hold inside nodes (views of the grid's arrays)."""
    n2 = grid.shape[0]
    digest = urdf_sha256(robot)
    params = dict(robot.params)
    degrees = np.degrees
    blocks = []
    for first in range(0, n2, rows_per_block):
        rows = slice(first, min(n2, first + rows_per_block))
        inside = grid.inside[rows]
        count = int(np.count_nonzero(inside))
        if count == 0:
            continue
        host = degrees(grid.host_theta_rad[rows][inside])
        theta3 = degrees(grid.theta_rad[rows][inside][:, 2])
        span = f"row {first}" if rows.stop - first == 1 else f"rows {first}-{rows.stop - 1}"
        label = (f"configuration {robot.config}, grid {span} of {n2} (counted from 0): {count} poses, "
                 f"theta2 {host[:, 1].min():.4f} to {host[:, 1].max():.4f} deg, host theta3 {host[:, 2].min():.4f} to "
                 f"{host[:, 2].max():.4f} deg (motor theta3 {theta3.min():.4f} to {theta3.max():.4f} deg)")
        blocks.append(MapBlock(robot.config, params, robot.solver.tol_m, digest, first, grid.theta_rad[rows], inside,
                               point, include_fixed, label, getattr(robot, "payload", None)))
    return blocks


def _identity(blocks: list[MapBlock], grid: WorkspaceGrid, rows_per_block: int) -> str:
    """What a map is, for its block store: the model (URDF digest, tolerance), the grid's
    angles and mask, the blocks and the options."""
    digest = hashlib.sha256()
    first = blocks[0] if blocks else None
    head = {"sweep": "inertia map", "grid_kind": grid.kind, "shape": list(grid.shape), "rows_per_block": int(rows_per_block)}
    if first is not None:
        head |= {"config": first.config, "urdf_sha256": first.urdf_sha256, "tol_m": first.tol_m,
                 "about_point_m": np.asarray(first.about_point_m, float).tolist(), "include_fixed": bool(first.include_fixed)}
    digest.update(json.dumps(head, sort_keys=True).encode("utf-8"))
    for array in (grid.theta_rad, grid.inside):
        digest.update(np.ascontiguousarray(array).tobytes())
    digest.update(",".join(str(b.first_row) for b in blocks).encode("utf-8"))
    return digest.hexdigest()


def solve_map_block(block: MapBlock) -> tuple[np.ndarray, np.ndarray, float]:
    """Jx, Jz [kg m^2] of a block's rows (NaN outside) and its largest closure gap [m],
    on the robot this worker rebuilds from the block (cached, checked by its URDF digest)."""
    robot = robot_for(block.config, block.params, tol_m=block.tol_m, expect_sha256=block.urdf_sha256, payload=block.payload)
    return _solve_block(robot, block)


def _solve_block(robot: Robot, block: MapBlock) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`solve_map_block` on a given robot (the serial path: the caller's own)."""
    model, solver = robot.model, robot.solver
    row_cols = [(r, np.flatnonzero(block.inside[r])[:: 1 if (block.first_row + r) % 2 == 0 else -1])
                for r in range(block.inside.shape[0])]  # boustrophedon order of the whole grid
    cols = np.concatenate([c for _, c in row_cols])
    rows = np.concatenate([np.full(c.size, r) for r, c in row_cols])
    # from the solver's cold start: the block's numbers depend on the block only
    qs, worst = close_sequence(solver, block.theta_rad[rows, cols])
    data = solver.data
    crba, world = pin.crba, pin.Convention.WORLD
    composite = data.oYcrb  # after crba(WORLD): [0] is the composite inertia at the world origin
    spatial = []
    append = spatial.append
    for q in qs:
        crba(model, data, q, world)
        append(composite[0].matrix())
    tensor = _tensor_about(np.array(spatial), block.about_point_m)
    if block.include_fixed:
        fixed = fixed_inertia(robot)
        tensor = tensor + inertia_about_point(fixed.mass, fixed.lever, fixed.inertia, block.about_point_m)
    jx = np.full(block.inside.shape, np.nan)
    jz = np.full(block.inside.shape, np.nan)
    jx[rows, cols] = tensor[:, 0, 0]
    jz[rows, cols] = tensor[:, 2, 2]
    return jx, jz, worst


def _tensor_about(spatial: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Rotational inertia about ``point`` [kg m^2] from spatial inertias (k, 6, 6) at the origin
    (Pinocchio's layout: [[m I, -m [c]x], [m [c]x, I_origin]])."""
    mass = spatial[:, 0, 0]
    com = np.stack([spatial[:, 5, 1], spatial[:, 3, 2], spatial[:, 4, 0]], axis=1) / mass[:, None]
    about_origin = spatial[:, 3:, 3:]
    about_com = about_origin - inertia_about_point(mass, com, np.zeros((1, 3, 3)), np.zeros(3))
    return inertia_about_point(mass, com, about_com, point)


PERCENT_KEYS = ("mean", "max", "min")


@dataclass(frozen=True)
class InertiaComparison:
    """The paper's Table 5: mean, max and min of Jx and Jz per configuration and the % change
    against the baseline (:func:`compare_maps`), with the settings of the maps compared.

    Attributes:
        baseline: The configuration the changes are relative to.
        stats: ``{config: {"Jx": MapStats, "Jz": MapStats}}`` [kg m^2], in the maps' order.
        change_percent: ``{config: {"Jx": {"mean", "max", "min"}, "Jz": {...}}}``:
            100 (v - v_base) / v_base [%].
        grid_kind: The maps' grid kind (``"host"``: the same end-effector poses in every
            configuration; ``"motor"``: each configuration's motor-angle box).
        grid_shape: Nodes of the maps' grid (n2, n3).
        about_point_m: Point the axes pass through [m].
        include_fixed: Whether the bodies fixed to the universe count.
        params: ``{config: parameters}`` of each map's model (SI, deg).
    """

    baseline: str
    stats: dict
    change_percent: dict
    grid_kind: str
    grid_shape: tuple[int, int]
    about_point_m: tuple[float, float, float]
    include_fixed: bool
    params: dict = field(repr=False)

    @property
    def configs(self) -> tuple[str, ...]:
        """The configurations compared, in the maps' order."""
        return tuple(self.stats)

    def value(self, config: str, quantity: str, statistic: str) -> float:
        """``statistic`` (``"mean"``, ``"max"``, ``"min"``) of ``quantity`` (``"Jx"``, ``"Jz"``) of ``config`` [kg m^2]."""
        return float(getattr(self._stats(config, quantity), self._statistic(statistic)))

    def change(self, config: str, quantity: str, statistic: str) -> float:
        """% change of ``statistic`` of ``quantity`` of ``config`` against the baseline's [%]."""
        self._stats(config, quantity)
        return float(self.change_percent[config][quantity][self._statistic(statistic)])

    def to_dict(self) -> dict:
        """The comparison document: ``{"baseline", "configs": {C: {"Jx": stats, "Jz": stats,
        "change_percent": {"Jx": {"mean", "max", "min"}, "Jz": {...}}}}}`` (stats as
        :meth:`MapStats.to_dict`; the settings are the caller's document's, e.g. summary.json's)."""
        return {"baseline": self.baseline,
                "configs": {c: {**{q: s.to_dict() for q, s in row.items()},
                                "change_percent": {q: dict(v) for q, v in self.change_percent[c].items()}}
                            for c, row in self.stats.items()}}

    def _stats(self, config: str, quantity: str) -> MapStats:
        if config not in self.stats:
            raise InputError(f"configuration {config!r} is not in the comparison; it has {', '.join(self.stats)}")
        if quantity not in self.stats[config]:
            raise InputError(f"quantity {quantity!r} must be 'Jx' or 'Jz'")
        return self.stats[config][quantity]

    @staticmethod
    def _statistic(statistic: str) -> str:
        if statistic not in PERCENT_KEYS:
            raise InputError(f"statistic {statistic!r} must be one of {', '.join(PERCENT_KEYS)}")
        return statistic


def compare_maps(maps: dict[str, InertiaMap], baseline: str = "A") -> InertiaComparison:
    """The paper's Table 5: mean/max/min of Jx, Jz per configuration and % change vs ``baseline``
    (change = 100 (v - v_base) / v_base), as an :class:`InertiaComparison` (``to_dict()``: the document).

    Raises:
        InputError: ``baseline`` is not among the maps, or the maps were not made with the same
            grid (kind and nodes), point and bodies counted (their statistics would not compare).
    """
    if baseline not in maps:
        raise InputError(f"baseline {baseline!r} is not among the maps {sorted(maps)}")
    ref = maps[baseline]
    settings = (ref.grid.kind, ref.grid.shape, tuple(float(v) for v in ref.about_point_m), bool(ref.include_fixed))
    for config, m in maps.items():
        theirs = (m.grid.kind, m.grid.shape, tuple(float(v) for v in m.about_point_m), bool(m.include_fixed))
        if theirs != settings:
            raise InputError(f"the map of {config} was made with (grid kind, nodes, about_point_m, include_fixed) = {theirs}, "
                             f"the baseline {baseline}'s with {settings}: compare maps made with the same settings")
    base = {q: ref.stats(q) for q in ("Jx", "Jz")}
    stats, change = {}, {}
    for config, m in maps.items():
        stats[config] = {q: m.stats(q) for q in ("Jx", "Jz")}
        change[config] = {
            q: {k: 100.0 * (getattr(stats[config][q], k) - getattr(base[q], k)) / getattr(base[q], k) for k in PERCENT_KEYS}
            for q in ("Jx", "Jz")
        }
    return InertiaComparison(baseline, stats, change, *settings, params={c: dict(m.params) for c, m in maps.items()})


#: What the nodes of a comparison's maps are, by grid kind (the first line of :func:`comparison_markdown`).
GRID_WORDS = {
    "host": "over the same end-effector workspace (host-angle grid{note}: the same poses in every configuration)",
    "motor": ("over each configuration's own motor-angle grid{note}, nodes outside A's workspace left out: the same "
              "workspace sampled at different poses in A and in B-D, so the changes compare statistics over different nodes"),
}


def comparison_markdown(comparison: InertiaComparison, grid_note: str = "") -> str:
    """Markdown table in the layout of the paper's Table 5, headed by what its nodes are
    (:data:`GRID_WORDS` of the maps' grid kind; ``grid_note``, e.g. ``", 101 x 101"``, inside it)."""
    base = comparison.baseline
    lines = [
        f"Moment of inertia {GRID_WORDS[comparison.grid_kind].format(note=grid_note)}; "
        f"kg m^2; change relative to configuration {base}.",
        "",
        "| config | Jx mean | Jx max | Jx min | Jz mean | Jz max | Jz min |",
        "|---|---|---|---|---|---|---|",
    ]
    for config in comparison.configs:
        cells = []
        for q in ("Jx", "Jz"):
            for k in PERCENT_KEYS:
                value, pct = comparison.value(config, q, k), comparison.change(config, q, k)
                cells.append(f"{value:.2f}" if config == base else f"{value:.2f} ({pct:+.2f} %)")
        lines.append(f"| {config} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
