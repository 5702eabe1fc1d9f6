"""Map jobs: inertia and dynamics maps over the workspace.

An inertia map is split into blocks of grid rows (:data:`BLOCK_NODES` nodes each) run by
:meth:`cmrobot.executors.Executor.map` with the module-level :func:`inertia_rows` and blocks
of plain data, so that the job reports its progress and can be cancelled between blocks,
and runs unchanged on executors with worker processes. Every block is an
:func:`cmrobot.inertia.inertia_map` of its rows, starting from the closure solver's fixed
start: the result does not depend on the executor. It differs from one
``inertia_map`` over the whole grid only where the continuation path differs (every node
is closed to the robot's closure tolerance either way).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cmrobot.dynamics.maps import QUANTITIES as DYNAMICS_QUANTITIES
from cmrobot.dynamics.maps import TRUNCATION, dynamics_map
from cmrobot.executors import Executor
from cmrobot.inertia.maps import InertiaMap, inertia_map
from cmrobot.rigid.cache import robot_for
from cmrobot.rigid.workspace import WorkspaceGrid
from cmrobot.service.jobs import JobCancelled
from cmrobot.service.jsonout import plain

__all__ = ["BLOCK_NODES", "inertia_rows", "run_map"]

#: Grid nodes per block of an inertia-map job.
BLOCK_NODES = 4096
#: Grid nodes of a dynamics job between two progress reports (whole rows; ~2 s of work).
DYNAMICS_CHUNK_NODES = 164


def _robot(config: str, params: dict):
    """This process's robot for map jobs and their blocks (the process's robot cache)."""
    return robot_for(config, params)


def _grid(robot, request: dict) -> WorkspaceGrid:
    return robot.workspace.grid(request["points_per_axis"], kind=request["grid_kind"],
                                theta1_rad=request["theta1_rad"], theta4_rad=request["theta4_rad"])


def _rows(grid: WorkspaceGrid, first: int, stop: int) -> WorkspaceGrid:
    """Grid rows first..stop-1 of ``grid`` as a grid of their own."""
    return WorkspaceGrid(grid.kind, grid.axis2_rad[first:stop], grid.axis3_rad, grid.theta_rad[first:stop],
                         grid.host_theta_rad[first:stop], grid.inside[first:stop])


def inertia_rows(block: dict) -> dict:
    """Jx, Jz [kg m^2] of grid rows ``block["rows"] = (first, stop)`` of the map ``block`` describes."""
    robot = _robot(block["config"], block["params"])
    grid = _grid(robot, block)
    first, stop = block["rows"]
    result = inertia_map(robot, _rows(grid, first, stop), about_point_m=block["about_point_m"], include_fixed=block["include_fixed"])
    return {"rows": (first, stop), "Jx_kgm2": result.Jx_kgm2, "Jz_kgm2": result.Jz_kgm2, "max_residual_m": result.max_residual_m}


def _grid_document(grid: WorkspaceGrid, request: dict) -> dict:
    return {
        "kind": grid.kind, "points_per_axis": request["points_per_axis"],
        "theta1_rad": request["theta1_rad"], "theta4_rad": request["theta4_rad"],
        "axis2_rad": grid.axis2_rad.tolist(), "axis3_rad": grid.axis3_rad.tolist(), "inside": grid.inside.tolist(),
        "axes": "axis2 = theta2; axis3 = host thetaA3 (host grid) or this configuration's theta3 (motor grid); "
                "arrays indexed [axis2][axis3], null outside the workspace",
    }


def _inertia_job(request: dict, executor: Executor, progress, cancelled) -> dict:
    robot = _robot(request["config"], request["params"])
    grid = _grid(robot, request)
    n2, n3 = grid.shape
    rows_per_block = max(1, BLOCK_NODES // n3)
    blocks = [{**request, "rows": (first, min(n2, first + rows_per_block))} for first in range(0, n2, rows_per_block)]
    per_call = executor.workers or 1
    jx, jz, worst = np.full(grid.shape, np.nan), np.full(grid.shape, np.nan), 0.0
    done = 0
    with executor.session() as session:  # the workers stay up between the progress reports
        for start in range(0, len(blocks), per_call):
            if cancelled():
                raise JobCancelled
            for part in session.map(inertia_rows, blocks[start : start + per_call], desc="inertia map", progress=False):
                first, stop = part["rows"]
                jx[first:stop], jz[first:stop] = part["Jx_kgm2"], part["Jz_kgm2"]
                worst = max(worst, part["max_residual_m"])
                done += 1
            progress(done / len(blocks))
    result = InertiaMap(robot.config, dict(robot.params), grid, jx, jz, np.asarray(request["about_point_m"], float),
                        request["include_fixed"], worst)
    return {
        "config": result.config, "kind": "inertia", "params": request["params"], "grid": _grid_document(grid, request),
        "about_point_m": result.about_point_m.tolist(), "include_fixed": result.include_fixed,
        "Jx_kgm2": plain(jx), "Jz_kgm2": plain(jz),
        "stats": {q: result.stats(q).to_dict() for q in ("Jx", "Jz")},
        "max_residual_m": worst, "units": result.units,
    }


def _dynamics_job(request: dict, executor: Executor, progress, cancelled) -> dict:
    """A dynamics map computed DYNAMICS_CHUNK_NODES at a time (progress between chunks, and
    a cancellation honoured there). Every pose is closed from the same reference pose
    whatever the rows around it, so the chunks give the whole-grid map's numbers."""
    robot = _robot(request["config"], request["params"])
    grid = _grid(robot, request)
    n2, n3 = grid.shape
    step = max(1, DYNAMICS_CHUNK_NODES // n3)
    parts = []
    with executor.session() as session:  # the workers stay up between the progress reports
        for first in range(0, n2, step):
            if cancelled():
                raise JobCancelled
            parts.append(dynamics_map(robot, _rows(grid, first, min(n2, first + step)), executor=session, progress=False))
            progress(min(n2, first + step) / n2)
    arrays = {name: np.concatenate([getattr(part, name) for part in parts]) for name in (*DYNAMICS_QUANTITIES, *TRUNCATION, "mechanism")}
    result = dataclasses.replace(parts[0], grid=grid, **arrays, mechanism_notes=tuple(n for part in parts for n in part.mechanism_notes),
                                 max_residual_m=max(part.max_residual_m for part in parts))
    fields = {k: v for k, v in plain(result).items() if k != "grid"}
    return {"config": robot.config, "kind": "dynamics", "params": request["params"], "grid": _grid_document(grid, request), **fields}


def run_map(request: dict, progress, cancelled, *, executor: Executor | None = None) -> dict:
    """Compute the map job ``request`` (a validated :class:`~cmrobot.service.models.MapRequest` as a dict)."""
    executor = executor or Executor()
    job = _inertia_job if request["kind"] == "inertia" else _dynamics_job
    return job(request, executor, progress, cancelled)
