"""The versioned JSON endpoints (``/v1``). SI units and radians; see ``/docs``.

Poses, their inertia and slider limits are computed at once on the event loop when the
robot is loaded (well under a millisecond); every other computation runs on a computing
thread within the per-request time limit. Every pose is closed from the solver's fixed
start on a robot copy used by this request alone (:mod:`cmrobot.service.robots`), so an
answer equals the in-process ``pose = robot.solve(theta, host=...)``
followed by the same call (``composite_inertia``, ``natural_frequencies``, ...) to the
last bit.
"""

from __future__ import annotations

import math

from fastapi import APIRouter, Request
from starlette.responses import Response

from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation, beam_model_at, natural_frequencies, simulate_vibration
from cmrobot.errors import WorkspaceError, translate_fem_errors
from cmrobot.inertia.composite import composite_inertia
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.service import documents, scene
from cmrobot.service.errors import error_response
from cmrobot.service.jsonout import encode_json
from cmrobot.service.models import (
    FrameRequest,
    InertiaRequest,
    LimitsRequest,
    MapRequest,
    ModeSceneRequest,
    ModesRequest,
    PoseRequest,
    SceneRequest,
    VibrationRequest,
)
from cmrobot.service.robots import solve_fresh

__all__ = ["JSONDocument", "api_router"]


class JSONDocument(Response):
    """A JSON response (numpy values made plain, NaN as null)."""

    media_type = "application/json"

    def render(self, content) -> bytes:
        return encode_json(content)


def _runtime(request: Request):
    return request.app.state.runtime


# -- the computations (run on a computing thread, each with its own robot copy) -------------
def _pose(rt, body: PoseRequest) -> dict:
    with rt.robots.robot(body.config, body.params) as robot:
        return documents.pose_document(robot, solve_fresh(robot, body.theta_rad, host=body.host))


def _inertia(rt, body: InertiaRequest) -> dict:
    with rt.robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        result = composite_inertia(robot, pose, about_point_m=body.about_point_m, include_fixed=body.include_fixed)
        return documents.inertia_document(result, pose)


def _modes(rt, body: ModesRequest) -> dict:
    with rt.robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        modes = natural_frequencies(robot, pose, body.n_modes, locked=body.locked)
        return documents.modes_document(robot, pose, modes, locked=body.locked)


def _excitation(body: VibrationRequest) -> Excitation:
    if body.kind == "series":
        return Excitation("series", direction=body.direction, series_t_s=tuple(body.series_t_s), series_f_n=tuple(body.series_f_n))
    return Excitation(body.kind, body.force_n, body.duration_s, body.direction)


def _vibration(rt, body: VibrationRequest) -> dict:
    from cmrobot import fem

    if body.alpha_per_s is None and body.beta_s is None:
        damping = DEFAULT_DAMPING
    else:
        damping = translate_fem_errors(fem.RayleighDamping)(body.alpha_per_s or 0.0, body.beta_s or 0.0)
    excitation = _excitation(body)
    with rt.robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        result = simulate_vibration(robot, pose, excitation=excitation, damping=damping, dt_s=body.dt_s, t_end_s=body.t_end_s,
                                    locked=body.locked, method=body.method)
        doc = documents.vibration_document(robot, pose, result, locked=body.locked, include_response=body.include_response)
    return {**doc, "dt_s": body.dt_s, "t_end_s": body.t_end_s}


def _frame(rt, body: FrameRequest) -> dict:
    with rt.robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        return documents.frame_document(robot, pose, beam_model_at(robot, pose, locked=body.locked))


def _limits(rt, body: LimitsRequest) -> dict:
    workspace = rt.robots.workspace(body.config, body.params)
    workspace.check(body.theta_rad, host=body.host)
    return {"config": body.config, **documents.limits_document(workspace, body.theta_rad, host=body.host)}


def _scene(rt, body: SceneRequest) -> dict:
    with rt.robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        return {"config": robot.config, **documents.pose_angles(pose), "commands": scene.pose_commands(robot, pose, objects=body.objects)}


def _mode_scene(rt, body: ModeSceneRequest) -> dict:
    with rt.robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        modes = natural_frequencies(robot, pose, body.mode, locked=body.locked)
        commands = scene.mode_commands(modes, body.mode - 1, robot, scale_m=body.scale_m, frames=body.frames)
        return {"config": robot.config, **documents.pose_angles(pose), "mode": body.mode,
                "frequency_hz": float(modes.frequencies_hz[body.mode - 1]), "commands": commands}


def _configurations(rt) -> list[dict]:
    out = []
    for name in CONFIGURATIONS:
        with rt.robots.robot(name, {}) as robot:
            out.append(documents.configuration_document(robot))
    return out


def _check_map(rt, body: MapRequest) -> None:
    """Load the map's robot (bad parameters fail now, not in the job) and check the fixed angles."""
    workspace = rt.robots.workspace(body.config, body.params)
    for index, name in ((0, "theta1_rad"), (3, "theta4_rad")):
        value, lower, upper = getattr(body, name), workspace.host_lower_rad[index], workspace.host_upper_rad[index]
        if not lower <= value <= upper:
            raise WorkspaceError(f"{name} = {value!r} rad is outside the workspace's host range "
                                 f"[{lower:.6g}, {upper:.6g}] rad ([{math.degrees(lower):.2f}, {math.degrees(upper):.2f}] deg)")


# -- the routes ------------------------------------------------------------------------------
def api_router() -> APIRouter:
    """The ``/v1`` routes."""
    router = APIRouter(prefix="/v1", default_response_class=JSONDocument)

    @router.get("/configurations", summary="Configurations A-D: actuated joints, workspace (host box, host map) [rad]")
    async def configurations(request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(_configurations, rt))

    @router.get("/parameters", summary="Model parameters: name, default value, unit, bounds, description")
    async def parameters(request: Request):
        return JSONDocument(await _runtime(request).compute(documents.parameters_document))

    @router.post("/limits", summary="Range of each motor angle [rad] with the others held (slider limits in the sheared B-D workspace)")
    async def limits(body: LimitsRequest, request: Request):
        return JSONDocument(await _runtime(request).quick(_limits, body))

    @router.post("/pose", summary="Close the loops at a pose: named points and motors [m], joint angles q [rad] (cmrobot pose --json)")
    async def pose(body: PoseRequest, request: Request):
        return JSONDocument(await _runtime(request).quick(_pose, body))

    @router.post("/inertia", summary="Jx, Jy, Jz, inertia tensor [kg m^2], mass, centre of mass at a pose (cmrobot inertia --json)")
    async def inertia(body: InertiaRequest, request: Request):
        return JSONDocument(await _runtime(request).quick(_inertia, body))

    @router.post("/modes", summary="Natural frequencies [Hz] of the beam model at a pose (cmrobot modes --json)")
    async def modes(body: ModesRequest, request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(_modes, rt, body))

    @router.post("/vibration", summary="Residual vibration of A13 after a force pulse at A13 (cmrobot vibration metrics)")
    async def vibration(body: VibrationRequest, request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(_vibration, rt, body))

    @router.post("/frame", summary="The beam model at a pose as fem-frame JSON (cmrobot frame)")
    async def frame(body: FrameRequest, request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(_frame, rt, body))

    @router.post("/scene", summary="Meshcat commands drawing the robot at a pose (the page's viewer)")
    async def scene_(body: SceneRequest, request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(_scene, rt, body))

    @router.post("/scene/mode", summary="Meshcat commands animating a mode shape of the beam model at a pose")
    async def mode_scene(body: ModeSceneRequest, request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(_mode_scene, rt, body))

    @router.post("/maps", status_code=202, summary="Start an inertia or dynamics map over the workspace as a job; returns its id")
    async def maps(body: MapRequest, request: Request):
        rt = _runtime(request)
        await rt.compute(_check_map, rt, body)
        request_doc = body.model_dump()
        job_id = await rt.compute(rt.jobs.submit, body.kind, request_doc)
        rt.runner.submit(job_id, request_doc)
        return JSONDocument({"id": job_id, "state": "queued", "url": f"/v1/jobs/{job_id}"}, status_code=202)

    @router.get("/jobs", summary="Jobs kept by the server, newest first (without results)")
    async def jobs(request: Request):
        rt = _runtime(request)
        return JSONDocument(await rt.compute(rt.jobs.list))

    @router.get("/jobs/{job_id}", summary="A job's state and progress, and its result when done")
    async def job(job_id: str, request: Request):
        rt = _runtime(request)
        doc = await rt.compute(rt.jobs.get, job_id)
        if doc is None:
            return error_response(404, "UnknownJob", f"no job {job_id[:40]!r} on this server (ids: GET /v1/jobs)")
        return JSONDocument(doc)

    @router.delete("/jobs/{job_id}", summary="Cancel a job (a running one stops at its next block)")
    async def cancel_job(job_id: str, request: Request):
        rt = _runtime(request)
        doc = await rt.compute(rt.jobs.cancel, job_id)
        if doc is None:
            return error_response(404, "UnknownJob", f"no job {job_id[:40]!r} on this server (ids: GET /v1/jobs)")
        return JSONDocument(doc)

    return router

