"""Map jobs: inertia and dynamics maps over the workspace.

A map job is the library's map itself (:func:`cmrobot.inertia.inertia_map`,
:func:`cmrobot.dynamics.maps.dynamics_map`) on the sweep engine
(:func:`cmrobot.sweep.run_sweep`): the engine cuts the grid into its blocks, reports the
fraction of blocks done as the job's progress and honours a cancellation between two
batches of blocks. The job's numbers are therefore the in-process map's, bit for bit,
whatever the executor.
"""

from __future__ import annotations

from cmrobot.dynamics.maps import QUANTITIES as DYNAMICS_QUANTITIES
from cmrobot.dynamics.maps import TRUNCATION as DYNAMICS_TRUNCATION
from cmrobot.dynamics.maps import dynamics_map
from cmrobot.errors import SweepCancelled
from cmrobot.executors import Executor
from cmrobot.inertia.maps import inertia_map
from cmrobot.rigid.cache import robot_for
from cmrobot.rigid.workspace import WorkspaceGrid
from cmrobot.service.jobs import JobCancelled
from cmrobot.service.jsonout import plain

__all__ = ["run_map"]


def _robot(config: str, params: dict):
    """This process's robot for map jobs and their blocks (the process's robot cache)."""
    return robot_for(config, params)


def _grid(robot, request: dict) -> WorkspaceGrid:
    return robot.workspace.grid(request["points_per_axis"], kind=request["grid_kind"],
                                theta1_rad=request["theta1_rad"], theta4_rad=request["theta4_rad"])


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
    result = inertia_map(robot, grid, about_point_m=request["about_point_m"], include_fixed=request["include_fixed"],
                         executor=executor, progress=False, on_progress=progress, cancelled=cancelled)
    return {
        "config": result.config, "kind": "inertia", "params": request["params"], "grid": _grid_document(grid, request),
        "about_point_m": result.about_point_m.tolist(), "include_fixed": result.include_fixed,
        "Jx_kgm2": plain(result.Jx_kgm2), "Jz_kgm2": plain(result.Jz_kgm2),
        "stats": {q: result.stats(q).to_dict() for q in ("Jx", "Jz")},
        "max_residual_m": result.max_residual_m, "units": result.units,
    }


def _dynamics_job(request: dict, executor: Executor, progress, cancelled) -> dict:
    robot = _robot(request["config"], request["params"])
    grid = _grid(robot, request)
    result = dynamics_map(robot, grid, executor=executor, progress=False, on_progress=progress, cancelled=cancelled)
    arrays = (*DYNAMICS_QUANTITIES, *DYNAMICS_TRUNCATION)
    fields = {k: v for k, v in plain(result).items() if k != "grid" and k not in arrays}
    fields.update(plain(result.shown()), units=result.shown_units())  # lengths in mm, under their _mm keys
    return {"config": robot.config, "kind": "dynamics", "params": request["params"], "grid": _grid_document(grid, request), **fields}


def run_map(request: dict, progress, cancelled, *, executor: Executor | None = None) -> dict:
    """Compute the map job ``request`` (a validated :class:`~cmrobot.service.models.MapRequest` as a dict)."""
    executor = executor or Executor()
    job = _inertia_job if request["kind"] == "inertia" else _dynamics_job
    try:
        return job(request, executor, progress, cancelled)
    except SweepCancelled:
        raise JobCancelled from None
