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

import asyncio
import math
import time
from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse
from starlette.responses import Response

from cmrobot import __version__, documents
from cmrobot.dynamics.modes_batch import modes_batch
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation, beam_model_at, natural_frequencies, simulate_vibration
from cmrobot.errors import InputError, WorkspaceError, translate_fem_errors
from cmrobot.inertia.batch import inertia_batch
from cmrobot.inertia.composite import composite_inertia
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.service import scene
from cmrobot.service.cycles import check_cycle, run_cycle
from cmrobot.service.errors import error_response
from cmrobot.service.jobs import JobStore
from cmrobot.service.jsonout import JSONRoute, encode_json
from cmrobot.service.models import (
    MAX_BATCH_POSES,
    MAX_MODES_BATCH_POSES,
    MAX_MOVE_SAMPLES,
    MAX_RECORD_SAMPLES,
    CycleRequest,
    FrameRequest,
    InertiaBatchRequest,
    InertiaRequest,
    LimitsRequest,
    MapRequest,
    ModesBatchRequest,
    ModeSceneRequest,
    ModesRequest,
    MoveRequest,
    MoveSceneRequest,
    PoseRequest,
    SceneRequest,
    VibrationRequest,
)
from cmrobot.service.responses import (
    ConfigurationDocument,
    ErrorDocument,
    FrameDocument,
    Health,
    InertiaBatchDocument,
    InertiaDocument,
    JobDocument,
    JobSubmitted,
    LimitsDocument,
    ModesBatchDocument,
    ModeSceneDocument,
    ModesDocument,
    MoveDocument,
    MoveSceneDocument,
    ParameterDocument,
    PatternDocument,
    PoseDocument,
    SceneDocument,
    VibrationDocument,
)
from cmrobot.service.robots import RobotCache, solve_fresh
from cmrobot.service.runtime import Runtime

__all__ = ["JSONDocument", "api_router", "error_responses", "job_store", "robot_provider", "runtime"]


class JSONDocument(JSONResponse):
    """A JSON response (numpy values made plain, NaN as null). A document is sent as the
    route built it (:mod:`cmrobot.documents`, numbers to the last bit); the route's
    ``response_model`` (:mod:`cmrobot.service.responses`) describes it in the OpenAPI document."""

    def render(self, content) -> bytes:
        return encode_json(content)


# -- the computations (run on a computing thread, each with its own robot copy) -------------
def _pose(robots: RobotCache, body: PoseRequest) -> dict:
    with robots.robot(body.config, body.params) as robot:
        return documents.pose_document(robot, solve_fresh(robot, body.theta_rad, host=body.host))


def _inertia(robots: RobotCache, body: InertiaRequest) -> dict:
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        result = composite_inertia(robot, pose, about_point_m=body.about_point_m, include_fixed=body.include_fixed)
        return {**documents.inertia_document(result, pose), "payload": documents.payload_document(robot)}


def _inertia_batch(robots: RobotCache, body: InertiaBatchRequest) -> dict:
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        batch = inertia_batch(robot, body.theta_rad, host=body.host, about_point_m=body.about_point_m,
                              include_fixed=body.include_fixed)
        return {**documents.inertia_batch_document(batch, include_tensor=body.include_tensor),
                "payload": documents.payload_document(robot)}


def _too_many_poses(count: int, most: int) -> Response:
    return error_response(413, "TooManyPoses", f"{count} poses in one batch; at most {most} are accepted: "
                                               "split the poses over several requests")


def _modes(robots: RobotCache, body: ModesRequest) -> dict:
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        modes = natural_frequencies(robot, pose, n_modes=body.n_modes, locked=body.locked)
        return {**documents.modes_document(robot, pose, modes, locked=body.locked), "payload": documents.payload_document(robot)}


def _modes_batch(robots: RobotCache, body: ModesBatchRequest, deadline_s: float) -> dict:
    """The modes at every pose of the batch; past ``deadline_s`` (time.monotonic(), the request's
    time limit: its answer is a 503 already) the batch stops at its next block of poses."""
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        batch = modes_batch(robot, body.theta_rad, host=body.host, n_modes=body.n_modes, locked=body.locked,
                            cancelled=lambda: time.monotonic() > deadline_s, progress=False)
        return {**documents.modes_batch_document(robot, batch), "payload": documents.payload_document(robot)}


def _excitation(body: VibrationRequest) -> Excitation:
    if body.kind == "series":
        return Excitation("series", direction=body.direction, series_t_s=tuple(body.series_t_s), series_f_n=tuple(body.series_f_n))
    return Excitation(body.kind, body.force_n, body.duration_s, body.direction)


def _damping(body: VibrationRequest | MoveRequest):
    """The Rayleigh damping of ``alpha_per_s`` / ``beta_s`` (the default when neither is given)."""
    from cmrobot import fem

    if body.alpha_per_s is None and body.beta_s is None:
        return DEFAULT_DAMPING
    return translate_fem_errors(fem.RayleighDamping)(body.alpha_per_s or 0.0, body.beta_s or 0.0)


def _vibration(robots: RobotCache, body: VibrationRequest) -> dict:
    damping = _damping(body)
    excitation = _excitation(body)
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        result = simulate_vibration(robot, pose, excitation=excitation, damping=damping, dt_s=body.dt_s, t_end_s=body.t_end_s,
                                    locked=body.locked, method=body.method, threshold_ratio=body.threshold_ratio,
                                    settle_tolerance_m=body.settle_tolerance_m, extend_record=body.extend_record,
                                    max_record_s=body.longest_record_s())
        doc = documents.vibration_document(robot, pose, result, locked=body.locked, include_response=body.include_response)
    return {**doc, "dt_s": body.dt_s, "t_end_s": body.t_end_s, "payload": documents.payload_document(robot)}


def _frame(robots: RobotCache, body: FrameRequest) -> dict:
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        return documents.frame_document(robot, pose, beam_model_at(robot, pose, locked=body.locked))


def _move_poses(robot, body: MoveRequest) -> tuple:
    """The end poses of a move, each checked against the workspace (the error names the field)."""
    poses = []
    for name in ("from_theta_rad", "to_theta_rad"):
        try:
            poses.append(robot.workspace.check(getattr(body, name), host=body.host))
        except WorkspaceError as exc:
            raise WorkspaceError(f"{name} = {getattr(body, name)} rad: {exc}") from None
    return tuple(poses)


def _check_move_size(body: MoveRequest, duration_s: float) -> None:
    """InputError when the move at ``body.rate_hz`` has more samples than this server computes
    (:data:`~cmrobot.service.models.MAX_MOVE_SAMPLES`; with the flexible response, the move
    and the longest residual record, :data:`~cmrobot.service.models.MAX_RECORD_SAMPLES`)."""
    from cmrobot.motion.flexible import MAX_RESIDUAL_S

    samples = math.ceil(duration_s * body.rate_hz - 1e-9) + 1
    if samples > MAX_MOVE_SAMPLES:
        raise InputError(f"rate_hz x duration = {body.rate_hz:g} Hz x {duration_s:.4f} s = {samples} samples exceeds this "
                         f"server's limit of MAX_MOVE_SAMPLES = {MAX_MOVE_SAMPLES} samples of one move; use rate_hz <= "
                         f"{math.floor((MAX_MOVE_SAMPLES - 1) / max(duration_s, 1e-9)):d} Hz or run it in-process")
    record = math.ceil((duration_s + MAX_RESIDUAL_S) * body.rate_hz)
    if not body.rigid_only and record > MAX_RECORD_SAMPLES:
        raise InputError(f"rate_hz x (duration + residual record) = {body.rate_hz:g} Hz x ({duration_s:.4f} + "
                         f"{MAX_RESIDUAL_S:g}) s = {record} samples of the flexible response may exceed this server's limit of "
                         f"MAX_RECORD_SAMPLES = {MAX_RECORD_SAMPLES}; use rate_hz <= "
                         f"{math.floor(MAX_RECORD_SAMPLES / (duration_s + MAX_RESIDUAL_S)):d} Hz, rigid_only=true, "
                         "or run it in-process")


def _move(robots: RobotCache, body: MoveRequest) -> dict:
    from cmrobot.motion import closed_loop_torques, drive_limits, flexible_response, point_to_point

    damping = _damping(body)
    with robots.robot(body.config, body.params, **body.robot_options()) as robot:
        _move_poses(robot, body)
        limits = drive_limits(robot.params)
        options = {"host": body.host, "limits": limits, "synchronization": body.synchronization}
        # the work bounded before it is done: the plan's duration does not depend on the rate,
        # so a plan sampled at 1 Hz (a few samples) tells how many the asked rate would take
        duration_s = point_to_point(robot, body.from_theta_rad, body.to_theta_rad, rate_hz=1.0, **options).duration_s
        _check_move_size(body, duration_s)
        trajectory = point_to_point(robot, body.from_theta_rad, body.to_theta_rad, rate_hz=body.rate_hz, **options)
        shaped = None
        if body.shaper is not None:
            shaped = _shaped(robot, trajectory, body, damping, limits)
            _check_move_size(body, shaped.trajectory.duration_s)
            trajectory = shaped.trajectory
        torques = closed_loop_torques(robot, trajectory)
        flexible = None
        if not body.rigid_only and trajectory.n_samples >= 3:  # a move of (almost) no length has no response
            flexible = flexible_response(robot, trajectory, n_modes=body.n_modes, damping=damping, tolerance_m=body.tolerance_m,
                                         locked=body.locked)
        doc = documents.move_document(robot, trajectory, torques, limits, flexible, angles="rad")
        if shaped is not None:
            doc["shaping"] = shaped.to_dict()
        return doc


def _shaped(robot, trajectory, body: MoveRequest, damping, limits):
    """The move convolved with the request's shaper (the drive limits re-checked)."""
    from cmrobot.shaping.design import design_shaper, modal_damping_ratio
    from cmrobot.shaping.moves import shape_move

    spec = body.shaper
    zetas = spec.damping_ratios if spec.damping_ratios is not None else modal_damping_ratio(damping, spec.frequencies_hz)
    if spec.damping_ratios is None and max(zetas) >= 1.0:
        over = [f for f, z in zip(spec.frequencies_hz, zetas) if z >= 1.0]
        raise InputError(f"shaper.frequencies_hz {over} Hz: the request's Rayleigh damping (alpha {damping.alpha_per_s:g} 1/s, "
                         f"beta {damping.beta_s:g} s) makes those modes over-damped (damping ratio {max(zetas):.3g} >= 1), "
                         "and input shapers are for underdamped modes; give the modes' own frequencies (the robot's first "
                         "modes are a few Hz to tens of Hz) or shaper.damping_ratios")
    if len(list(zetas)) not in (1, len(spec.frequencies_hz)):
        raise InputError(f"shaper.damping_ratios has {len(list(zetas))} values for {len(spec.frequencies_hz)} frequencies; "
                         "give one for all or one per frequency")
    shaper = design_shaper(spec.kind, spec.frequencies_hz, zetas, tolerable_vibration=spec.tolerable_vibration)
    return shape_move(trajectory, shaper, robot=robot, limits=limits, stretch=spec.stretch)


def _limits(robots: RobotCache, body: LimitsRequest) -> dict:
    workspace = robots.workspace(body.config, body.params)
    workspace.check(body.theta_rad, host=body.host)
    return {"config": body.config, **documents.limits_document(workspace, body.theta_rad, host=body.host)}


def _scene(robots: RobotCache, body: SceneRequest) -> dict:
    with robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        return {"config": robot.config, **documents.pose_angles(pose), "commands": scene.pose_commands(robot, pose, objects=body.objects)}


def _move_scene(robots: RobotCache, body: MoveSceneRequest) -> dict:
    with robots.robot(body.config, body.params) as robot:
        poses = []
        for k, theta in enumerate(body.theta_rad):
            try:
                poses.append(solve_fresh(robot, theta, host=False))  # as /v1/scene draws each pose
            except WorkspaceError as exc:
                raise WorkspaceError(f"theta_rad[{k}]: {exc}") from None
        commands = scene.move_commands(robot, poses, body.t_s, fps=body.fps)
        return {"config": robot.config, "duration_s": body.t_s[-1] - body.t_s[0], "commands": commands}


def _patterns() -> list[dict]:
    import yaml

    from cmrobot.motion.pattern import SHIPPED_PATTERNS

    return [{"key": name, "pattern": yaml.safe_load(path.read_text(encoding="utf-8"))} for name, path in SHIPPED_PATTERNS.items()]


def _mode_scene(robots: RobotCache, body: ModeSceneRequest) -> dict:
    with robots.robot(body.config, body.params) as robot:
        pose = solve_fresh(robot, body.theta_rad, host=body.host)
        modes = natural_frequencies(robot, pose, n_modes=body.mode, locked=body.locked)
        commands = scene.mode_commands(modes, body.mode - 1, robot, scale_m=body.scale_m, frames=body.frames)
        return {"config": robot.config, **documents.pose_angles(pose), "mode": body.mode,
                "frequency_hz": float(modes.frequencies_hz[body.mode - 1]), "commands": commands}


def _configurations(robots: RobotCache) -> list[dict]:
    out = []
    for name in CONFIGURATIONS:
        with robots.robot(name, {}) as robot:
            out.append(documents.configuration_document(robot))
    return out


def _check_map(robots: RobotCache, body: MapRequest) -> None:
    """Load the map's robot (bad parameters fail now, not in the job) and check the fixed angles."""
    workspace = robots.workspace(body.config, body.params)
    for index, name in ((0, "theta1_rad"), (3, "theta4_rad")):
        value, lower, upper = getattr(body, name), workspace.host_lower_rad[index], workspace.host_upper_rad[index]
        if not lower <= value <= upper:
            raise WorkspaceError(f"{name} = {value!r} rad is outside the workspace's host range "
                                 f"[{lower:.6g}, {upper:.6g}] rad ([{math.degrees(lower):.2f}, {math.degrees(upper):.2f}] deg)")


# -- the shared objects of a request (FastAPI dependencies) ----------------------------------
async def runtime(request: Request) -> Runtime:
    """This worker process's :class:`~cmrobot.service.runtime.Runtime` (made by the app's lifespan)."""
    return request.app.state.runtime


async def job_store(rt: Annotated[Runtime, Depends(runtime)]) -> JobStore:
    """The job table shared by the worker processes."""
    return rt.jobs


async def robot_provider(rt: Annotated[Runtime, Depends(runtime)]) -> RobotCache:
    """The robots of this process (one copy per request)."""
    return rt.robots


RuntimeDep = Annotated[Runtime, Depends(runtime)]
JobsDep = Annotated[JobStore, Depends(job_store)]
RobotsDep = Annotated[RobotCache, Depends(robot_provider)]


# -- the error answers each route can give (all with the error document) ---------------------
ERROR_DESCRIPTIONS = {
    400: "the body could not be read (not UTF-8 text)",
    404: "no job of that id on this server",
    405: "the path asked with a method it does not have (the Allow header lists those it has)",
    413: "the request body is larger than this server's limit (max_body_bytes), or a batch of more poses than the "
         "route accepts (MAX_BATCH_POSES, MAX_MODES_BATCH_POSES)",
    422: "the body failed validation (one entry per problem in errors), or the project refused it: "
         "a pose outside the workspace, loops that cannot close, parameters that make no robot, a payload above "
         "rated_payload_kg (without allow_overload), a move of more samples than the server's limit, a pallet pattern "
         "with a missing or bad key or more boxes than the server's limit (MAX_CYCLE_BOXES)",
    429: "as many jobs (maps, cycles) as this server accepts are queued or running (Retry-After)",
    500: "an unexpected error (its details are in the server log only)",
    503: "the computation took longer than this server's per-request time limit (Retry-After)",
}
#: Every route: another method on its path, a body over the limit (checked before routing),
#: the time limit (every route computes on a computing thread) and an unexpected failure.
EVERY_ROUTE = (405, 413, 500, 503)
#: Routes that read a JSON body.
WITH_BODY = (400, 422)


def error_responses(*codes: int) -> dict:
    """``responses=`` of a route: each of ``codes`` (and of :data:`EVERY_ROUTE`) answered with
    :class:`~cmrobot.service.responses.ErrorDocument`."""
    return {code: {"model": ErrorDocument, "description": ERROR_DESCRIPTIONS[code]} for code in sorted({*codes, *EVERY_ROUTE})}


def _unknown_job(job_id: str) -> Response:
    return error_response(404, "UnknownJob", f"no job {job_id[:40]!r} on this server (ids: GET /v1/jobs)")


# -- the routes (one function per family, registered in this order: the OpenAPI document's) --
def api_router() -> APIRouter:
    """The ``/v1`` routes."""
    # operation ids are the routes' names (a generated client's functions: pose, inertia, ...)
    router = APIRouter(prefix="/v1", default_response_class=JSONDocument, route_class=JSONRoute,
                       generate_unique_id_function=lambda route: route.name)
    for add_routes in (_add_server_routes, _add_rigid_routes, _add_dynamics_routes, _add_viewer_routes, _add_job_routes):
        add_routes(router)
    return router


def _add_server_routes(router: APIRouter) -> None:
    """What the server knows without a pose: health, configurations, parameters."""

    @router.get("/health", response_model=Health, responses=error_responses(),
                summary="Health check: status 'ok', the package version, uptime [s], map jobs running and queued")
    async def health(rt: RuntimeDep):
        # on a thread of its own, not a computing thread: a server busy computing still answers
        counts = await asyncio.to_thread(rt.jobs.counts)
        return JSONDocument(Health(status="ok", version=__version__, uptime_s=rt.uptime_s, jobs_running=counts["running"],
                                   jobs_queued=counts["queued"]).model_dump())

    @router.get("/configurations", response_model=list[ConfigurationDocument], responses=error_responses(),
                summary="Configurations A-D: actuated joints, workspace (host box, host map) [rad]")
    async def configurations(rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_configurations, robots))

    @router.get("/parameters", response_model=list[ParameterDocument], responses=error_responses(),
                summary="Model parameters: name, default value, unit, bounds, description")
    async def parameters(rt: RuntimeDep):
        return JSONDocument(await rt.compute(documents.parameters_document))


def _add_rigid_routes(router: APIRouter) -> None:
    """The rigid robot at a pose: slider limits, the closed pose, its inertia (one pose or a batch)."""
    computing = error_responses(*WITH_BODY)

    @router.post("/limits", response_model=LimitsDocument, responses=computing,
                 summary="Range of each motor angle [rad] with the others held (slider limits in the sheared B-D workspace)")
    async def limits(body: LimitsRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.quick(_limits, robots, body))

    @router.post("/pose", response_model=PoseDocument, responses=computing,
                 summary="Close the loops at a pose: named points and motors [m], joint angles q [rad] (cmrobot pose --json)")
    async def pose(body: PoseRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.quick(_pose, robots, body))

    @router.post("/inertia", response_model=InertiaDocument, responses=computing,
                 summary="Jx, Jy, Jz, inertia tensor [kg m^2], mass, centre of mass at a pose (cmrobot inertia --json)")
    async def inertia(body: InertiaRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.quick(_inertia, robots, body))

    @router.post("/inertia/batch", name="inertia_batch", response_model=InertiaBatchDocument, responses=computing,
                 summary=f"Jx, Jy, Jz [kg m^2] and centre of mass [m] at up to {MAX_BATCH_POSES} poses in one answer "
                         "(bad poses named in errors, their values null; more poses: 413)")
    async def inertia_batch_(body: InertiaBatchRequest, rt: RuntimeDep, robots: RobotsDep):
        if len(body.theta_rad) > MAX_BATCH_POSES:
            return _too_many_poses(len(body.theta_rad), MAX_BATCH_POSES)
        return JSONDocument(await rt.compute(_inertia_batch, robots, body))


def _add_dynamics_routes(router: APIRouter) -> None:
    """The beam model at a pose: modes, residual vibration, the model itself, a move's response."""
    computing = error_responses(*WITH_BODY)

    @router.post("/modes", response_model=ModesDocument, responses=computing,
                 summary="Natural frequencies [Hz] of the beam model at a pose (cmrobot modes --json)")
    async def modes(body: ModesRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_modes, robots, body))

    @router.post("/modes/batch", name="modes_batch", response_model=ModesBatchDocument, responses=computing,
                 summary=f"Natural frequencies [Hz] (the lowest n_modes, the first in-plane and lateral) at up to "
                         f"{MAX_MODES_BATCH_POSES} poses in one answer (bad poses named in errors, their values null; "
                         "more poses: 413)")
    async def modes_batch_(body: ModesBatchRequest, rt: RuntimeDep, robots: RobotsDep):
        if len(body.theta_rad) > MAX_MODES_BATCH_POSES:
            return _too_many_poses(len(body.theta_rad), MAX_MODES_BATCH_POSES)
        deadline_s = time.monotonic() + rt.settings.time_limit_s
        return JSONDocument(await rt.compute(_modes_batch, robots, body, deadline_s))

    @router.post("/vibration", response_model=VibrationDocument, responses=computing,
                 summary="Residual vibration of A13 after a force pulse at A13 (cmrobot vibration metrics)")
    async def vibration(body: VibrationRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_vibration, robots, body))

    @router.post("/frame", response_model=FrameDocument, responses=computing,
                 summary="The beam model at a pose as fem-frame JSON (cmrobot frame)")
    async def frame(body: FrameRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_frame, robots, body))

    @router.post("/move", response_model=MoveDocument, responses=computing,
                 summary="A time-optimal jerk-limited rest-to-rest move (Ruckig): samples, closed-loop motor torques against "
                         "the ratings, A13's flexible response and residual vibration (cmrobot move --json, angles in rad)")
    async def move(body: MoveRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_move, robots, body))


def _add_viewer_routes(router: APIRouter) -> None:
    """What the page draws: Meshcat scenes of a pose, a move and a mode, and the shipped pallet patterns."""
    computing = error_responses(*WITH_BODY)

    @router.post("/scene", name="scene", response_model=SceneDocument, responses=computing,
                 summary="Meshcat commands drawing the robot at a pose (the page's viewer)")
    async def scene_(body: SceneRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_scene, robots, body))

    @router.post("/scene/move", response_model=MoveSceneDocument, responses=computing,
                 summary="Meshcat commands playing a move (the poses of a /v1/move answer) as a Meshcat animation")
    async def move_scene(body: MoveSceneRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_move_scene, robots, body))

    @router.get("/patterns", response_model=list[PatternDocument], responses=error_responses(),
                summary="The shipped pallet patterns: each one's name and file content (the pattern of POST /v1/cycle)")
    async def patterns(rt: RuntimeDep):
        return JSONDocument(await rt.compute(_patterns))

    @router.post("/scene/mode", response_model=ModeSceneDocument, responses=computing,
                 summary="Meshcat commands animating a mode shape of the beam model at a pose")
    async def mode_scene(body: ModeSceneRequest, rt: RuntimeDep, robots: RobotsDep):
        return JSONDocument(await rt.compute(_mode_scene, robots, body))


def _add_job_routes(router: APIRouter) -> None:
    """Long work as jobs: maps and pallet cycles started, listed, read, cancelled and removed."""

    @router.post("/maps", status_code=202, response_model=JobSubmitted, responses=error_responses(*WITH_BODY, 429),
                 summary="Start an inertia or dynamics map over the workspace as a job; returns its id")
    async def maps(body: MapRequest, rt: RuntimeDep, robots: RobotsDep, jobs: JobsDep):
        await rt.compute(_check_map, robots, body)
        request_doc = body.model_dump()
        job_id = await rt.compute(jobs.submit, body.kind, request_doc)
        rt.runner.submit(job_id, request_doc)
        return JSONDocument({"id": job_id, "state": "queued", "url": f"/v1/jobs/{job_id}"}, status_code=202)

    @router.post("/cycle", status_code=202, response_model=JobSubmitted, responses=error_responses(*WITH_BODY, 429),
                 summary="Start a pallet cycle of one or more configurations as a job (cmrobot cycle's report.json as its "
                         "result, progress per box); returns its id")
    async def cycle(body: CycleRequest, rt: RuntimeDep, jobs: JobsDep):
        await rt.compute(check_cycle, body)  # the rating and every box's pose refused now, not in the job
        request_doc = body.model_dump()
        job_id = await rt.compute(jobs.submit, "cycle", request_doc)
        rt.runner.submit(job_id, request_doc, run=run_cycle)
        return JSONDocument({"id": job_id, "state": "queued", "url": f"/v1/jobs/{job_id}"}, status_code=202)

    @router.get("/jobs", name="jobs", response_model=list[JobDocument], responses=error_responses(),
                summary="Jobs kept by the server, newest first (without results)")
    async def jobs_(rt: RuntimeDep, jobs: JobsDep):
        return JSONDocument(await rt.compute(jobs.list))

    @router.get("/jobs/{job_id}", response_model=JobDocument, responses=error_responses(404),
                summary="A job's state and progress, and its result when done")
    async def job(job_id: str, rt: RuntimeDep, jobs: JobsDep):
        doc = await rt.compute(jobs.get, job_id)
        return _unknown_job(job_id) if doc is None else JSONDocument(doc)

    @router.post("/jobs/{job_id}/cancel", response_model=JobDocument, responses=error_responses(404),
                 summary="Cancel a job: a queued one at once, a running one at its next block; the job is kept (state cancelled)")
    async def cancel_job(job_id: str, rt: RuntimeDep, jobs: JobsDep):
        doc = await rt.compute(jobs.cancel, job_id)
        return _unknown_job(job_id) if doc is None else JSONDocument(doc)

    @router.delete("/jobs/{job_id}", status_code=204, response_class=Response, responses=error_responses(404),
                   summary="Remove a job (a queued or running one is cancelled first); GET answers 404 afterwards")
    async def delete_job(job_id: str, rt: RuntimeDep, jobs: JobsDep):
        if not await rt.compute(jobs.delete, job_id):
            return _unknown_job(job_id)
        return Response(status_code=204)
