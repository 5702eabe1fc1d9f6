"""Request bodies of the JSON API (pydantic): every field typed, bounded and documented
(the answers are in :mod:`cmrobot.service.responses`).

SI units and radians. Unknown fields are refused (a misspelt option is an error, not a
silent default); numbers must be finite; model parameters must be names of
:data:`cmrobot.rigid.params.PARAMETERS` with values of their kind. Bounds on sizes (modes,
time steps, grid points, samples) keep every request within seconds of work.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, ValidationInfo, field_validator, model_validator

from cmrobot.documents import parameter_bounds
from cmrobot.errors import CMRobotError
from cmrobot.rigid.params import PARAMETERS, resolve_params
from cmrobot.rigid.payload import MAX_PAYLOAD_KG, MAX_PAYLOAD_SIZE_M, Payload

__all__ = [
    "FrameRequest",
    "InertiaBatchRequest",
    "InertiaRequest",
    "CycleRequest",
    "LimitsRequest",
    "MAX_BATCH_POSES",
    "MAX_MODES_BATCH_POSES",
    "MAX_CYCLE_BOXES",
    "MAX_CYCLE_RATE_HZ",
    "MAX_DYNAMICS_GRID",
    "MAX_INERTIA_GRID",
    "MAX_MOVE_RATE_HZ",
    "MAX_MOVE_SAMPLES",
    "MAX_RECORD_SAMPLES",
    "MAX_STEPS",
    "MapRequest",
    "ModeSceneRequest",
    "MoveSceneRequest",
    "ModesBatchRequest",
    "ModesRequest",
    "MoveRequest",
    "PayloadBody",
    "PoseRequest",
    "SceneRequest",
    "VibrationRequest",
    "parameter_bounds",
]

#: Largest number of time steps (t_end_s / dt_s) of one vibration request (the CLI's
#: default run is 20 000 steps, about 0.2 s of computation).
MAX_STEPS = 200_000
#: Longest record [s] a vibration request may extend to (simulate_vibration's default cap).
MAX_RECORD_S = 30.0
#: Largest response returned with ``include_response`` (samples per signal).
MAX_RESPONSE_SAMPLES = 20_001
#: Largest sampled force history (``series``) [samples].
MAX_SERIES = 4096
#: Largest grid of a map job, points per axis (inertia: 201^2 nodes in well under a second;
#: dynamics: a modal analysis per node).
MAX_INERTIA_GRID = 201
MAX_DYNAMICS_GRID = 41
#: Largest number of samples of one move (rate_hz x duration; 10 s at 1 kHz): the torques
#: cost about 20 ms per 1000 samples, the answer about 0.3 kB per sample.
MAX_MOVE_SAMPLES = 10_000
#: Largest record of a move's flexible response: rate_hz x (duration + 30 s), the move and
#: the longest residual record after it (:data:`cmrobot.motion.flexible.MAX_RESIDUAL_S`),
#: both sampled at rate_hz (about 0.1 kB per sample in the answer).
MAX_RECORD_SAMPLES = 100_000
#: Highest sampling rate of a move [Hz].
MAX_MOVE_RATE_HZ = 10_000.0
#: Most boxes of a cycle job's pattern (the shipped 4 x 3 x 4 pallet; about 10 s of work per
#: configuration and box count of 48 at 500 Hz, every leg's flexible response).
MAX_CYCLE_BOXES = 48
#: Highest sampling rate of a cycle job's legs [Hz] (the whole pallet is sampled at it).
MAX_CYCLE_RATE_HZ = 2000.0
#: Most poses of one batch request (POST /v1/inertia/batch; more: 413): ~0.07 s of CPU and
#: ~0.9 MB of body at full precision (the server's default body limit is 2 MiB).
MAX_BATCH_POSES = 10_000
#: Most poses of one batch of modes (POST /v1/modes/batch; more: 413): each pose costs
#: 10-20 ms on an idle core (its closure, the stiffness factorised, the eigen-solution), and
#: 50-70 ms measured on this 2-core machine at load average ~6 (n_modes 10-50), so 250 poses
#: take 3-5 s idle and at most ~17 s so loaded: within the default 30 s per-request time limit
#: (beyond it: 503, and the batch stops at its next block of poses).
MAX_MODES_BATCH_POSES = 250

Finite = Annotated[float, Field(allow_inf_nan=False)]
Config = Literal["A", "B", "C", "D"]


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _ModelBody(_Body):
    config: Config = Field(description="configuration A (host), B, C or D")
    params: dict[str, Finite] = Field(
        default_factory=dict,
        description="model parameter overrides {name: value} (SI units, angles in deg); names and kinds: GET /v1/parameters",
    )

    def robot_options(self) -> dict:
        """Options of :meth:`cmrobot.service.robots.RobotCache.robot` besides config and
        params (a payload: :class:`_PayloadOptions`)."""
        return {}

    @field_validator("params")
    @classmethod
    def _known_parameters(cls, params: dict[str, float]) -> dict[str, float]:
        unknown = sorted(set(params) - set(PARAMETERS))
        if unknown:
            raise ValueError(f"unknown parameter(s) {unknown}; valid names are: {', '.join(sorted(PARAMETERS))}")
        for name, value in params.items():
            lower, upper, inclusive = parameter_bounds(name)
            if not (lower < value <= upper or (inclusive and value == lower)):
                allowed = f"in {'[' if inclusive else '('}{lower:g}, {upper:g}]"
                raise ValueError(f"parameter {name} = {value!r} must be {allowed} ({PARAMETERS[name].doc})")
        return params


Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class PayloadBody(_Body):
    """A box fixed to the gripper at A13 (:class:`cmrobot.Payload`): its mass, its size or
    inertia tensor (neither: a point mass) and its centre of mass from A13."""

    mass_kg: Finite = Field(gt=0.0, le=MAX_PAYLOAD_KG, description=f"mass [kg], in (0, {MAX_PAYLOAD_KG:g}] (at most the "
                            "parameter rated_payload_kg unless allow_overload)")
    box_m: Vector3 | None = Field(None, description=f"box sides lx, ly, lz [m] along the gripper frame's axes, each in "
                                  f"(0, {MAX_PAYLOAD_SIZE_M:g}] (a uniform solid box; default: a point mass)")
    inertia_kgm2: Annotated[list[Vector3], Field(min_length=3, max_length=3)] | None = Field(
        None, description="inertia tensor about the centre of mass, gripper-frame axes [kg m^2] (instead of box_m)")
    offset_m: Vector3 | None = Field(None, description=f"centre of mass from A13 in the gripper frame [m], each in "
                                     f"[-{MAX_PAYLOAD_SIZE_M:g}, {MAX_PAYLOAD_SIZE_M:g}] (default: centred under the gripper plate)")

    def payload(self) -> Payload:
        """The :class:`cmrobot.Payload` of this body."""
        return Payload(self.mass_kg, box_m=None if self.box_m is None else tuple(self.box_m),
                       inertia_kgm2=None if self.inertia_kgm2 is None else tuple(tuple(row) for row in self.inertia_kgm2),
                       offset_m=None if self.offset_m is None else tuple(self.offset_m))

    @model_validator(mode="after")
    def _a_box(self) -> PayloadBody:
        try:
            self.payload()
        except CMRobotError as exc:  # the library's checks (box and tensor both given, a tensor of no body, ...)
            raise ValueError(str(exc)) from None
        return self


class _PayloadOptions(_ModelBody):
    """The robot of a request that may carry a payload."""

    allow_overload: StrictBool = Field(False, description="accept a payload heavier than the parameter rated_payload_kg")
    payload: PayloadBody | None = Field(None, description="a box on the gripper (default: none), in the Pinocchio model "
                                        "(inertia, torques) and lumped with its offset on A13's node of the beam model")

    @field_validator("payload")
    @classmethod
    def _within_rating(cls, payload: PayloadBody | None, info: ValidationInfo) -> PayloadBody | None:
        if payload is None or info.data.get("allow_overload", True) or "params" not in info.data:
            return payload
        try:
            rated = resolve_params(info.data["params"]).get("rated_payload_kg")
        except CMRobotError:  # parameters that make no robot: refused when the robot is loaded
            return payload
        if rated is not None and payload.mass_kg > rated:
            raise ValueError(f"payload.mass_kg = {payload.mass_kg:g} kg exceeds the rated payload rated_payload_kg = "
                             f"{rated:g} kg (allowed (0, {rated:g}] kg); lighten it, raise rated_payload_kg in params, "
                             "or set allow_overload=true")
        return payload

    def robot_options(self) -> dict:
        """The payload option of :meth:`cmrobot.service.robots.RobotCache.robot` (its rating
        was checked when the body was validated)."""
        return {"payload": None if self.payload is None else self.payload.payload()}


class PoseRequest(_ModelBody):
    """A pose of a configuration."""

    theta_rad: Annotated[list[Finite], Field(min_length=4, max_length=4)] = Field(
        description="theta1..theta4 [rad]: the configuration's motor angles, or host (configuration A) angles with host=true"
    )
    host: StrictBool = Field(False, description="theta_rad are host (configuration A) angles")


class LimitsRequest(PoseRequest):
    """Where each angle may go while the others stay (the sheared B-D workspace)."""


class InertiaRequest(PoseRequest, _PayloadOptions):
    """Composite inertia at a pose (the paper's eq. 5/6)."""

    about_point_m: Annotated[list[Finite], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="x, y, z [m] of the point the axes pass through (eq. 5; origin = eq. 6)")
    include_fixed: StrictBool = Field(True, description="count the bodies fixed to the universe (pedestal, motor 1), as the paper does")


class InertiaBatchRequest(_PayloadOptions):
    """Composite inertia at many poses of one robot (the same as POST /v1/inertia at each, in one answer)."""

    theta_rad: list[Annotated[list[Finite], Field(min_length=4, max_length=4)]] = Field(
        min_length=1, description=f"the poses, theta1..theta4 [rad] each (motor angles, or host angles with host=true); "
                                  f"at most {MAX_BATCH_POSES} (more: 413)")
    host: StrictBool = Field(False, description="theta_rad are host (configuration A) angles")
    about_point_m: Annotated[list[Finite], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="x, y, z [m] of the point the axes pass through (eq. 5; origin = eq. 6)")
    include_fixed: StrictBool = Field(True, description="count the bodies fixed to the universe (pedestal, motor 1), as the paper does")
    include_tensor: StrictBool = Field(False, description="also return every pose's 3 x 3 inertia tensor")


class ModesRequest(PoseRequest, _PayloadOptions):
    """Natural frequencies of the beam model at a pose."""

    n_modes: int = Field(10, ge=1, le=50, description="number of modes")
    locked: StrictBool = Field(False, description="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")


class ModesBatchRequest(_PayloadOptions):
    """Natural frequencies at many poses of one robot (the same as POST /v1/modes at each, in one answer)."""

    theta_rad: list[Annotated[list[Finite], Field(min_length=4, max_length=4)]] = Field(
        min_length=1, description=f"the poses, theta1..theta4 [rad] each (motor angles, or host angles with host=true); "
                                  f"at most {MAX_MODES_BATCH_POSES} (more: 413)")
    host: StrictBool = Field(False, description="theta_rad are host (configuration A) angles")
    n_modes: int = Field(10, ge=1, le=50, description="number of modes at each pose")
    locked: StrictBool = Field(False, description="actuated joints rigid (default: reducer_stiffness_nm_per_rad)")


class FrameRequest(PoseRequest, _PayloadOptions):
    """The beam model (fem-frame JSON) at a pose."""

    locked: StrictBool = Field(False, description="actuated joints rigid")


class VibrationRequest(PoseRequest, _PayloadOptions):
    """Residual vibration of A13 after a force at A13 (the paper's -50 N impulse)."""

    kind: Literal["rectangular", "half-sine", "release", "series"] = Field("rectangular", description="excitation shape")
    force_n: Finite = Field(-50.0, ge=-1e6, le=1e6, description="force amplitude [N]")
    duration_s: Finite = Field(0.01, gt=0.0, le=1.0, description="pulse duration [s] (rectangular, half-sine)")
    direction: Literal["x", "y", "z"] = Field("z", description="world axis of the force")
    series_t_s: Annotated[list[Finite], Field(max_length=MAX_SERIES)] = Field(default_factory=list, description="kind=series: times [s]")
    series_f_n: Annotated[list[Finite], Field(max_length=MAX_SERIES)] = Field(default_factory=list, description="kind=series: forces [N]")
    alpha_per_s: Finite | None = Field(None, ge=0.0, le=1e4, description="Rayleigh alpha [1/s] (default: 2 % at 5 and 60 Hz)")
    beta_s: Finite | None = Field(None, ge=0.0, le=1.0, description="Rayleigh beta [s]")
    dt_s: Finite = Field(1e-4, ge=1e-6, le=1e-2, description="time step [s]")
    t_end_s: Finite = Field(2.0, gt=0.0, le=20.0, description="simulated time [s]")
    method: Literal["modal-exact", "modal-newmark", "newmark"] = Field("modal-exact", description="time integration")
    locked: StrictBool = Field(False, description="actuated joints rigid")
    include_response: StrictBool = Field(False, description="also return t_s, y_m, z_m of A13")
    threshold_ratio: Finite = Field(0.05, gt=0.0, lt=1.0, description="attenuation (settling) tolerance, a fraction of the "
                                    "maximum amplitude")
    settle_tolerance_m: Finite | None = Field(None, gt=0.0, le=1.0, description="absolute attenuation (settling) tolerance [m] "
                                              "(e.g. 1e-4 = 0.1 mm) instead of threshold_ratio")
    extend_record: StrictBool = Field(True, description="extend the record from t_end_s until the response has settled "
                                      "(|x| within the tolerance for the rest of the record, two dominant periods past it)")
    max_record_s: Finite | None = Field(None, gt=0.0, le=MAX_RECORD_S, description="longest record [s] when extending (default: "
                                        "30 s, or fewer where the step limit or, with include_response, the response limit "
                                        "needs it: the answer then says not settled within the record)")

    def longest_record_s(self) -> float:
        """The longest record this request may run [s]: ``max_record_s`` or its default (module constants)."""
        if not self.extend_record:
            return float(self.t_end_s)
        if self.max_record_s is not None:
            return max(float(self.max_record_s), float(self.t_end_s))
        steps = MAX_STEPS if not self.include_response else MAX_RESPONSE_SAMPLES - 1
        return max(float(self.t_end_s), min(MAX_RECORD_S, math.floor(steps * (1 + 1e-12)) * self.dt_s))

    @model_validator(mode="after")
    def _bounded(self) -> VibrationRequest:
        steps = math.floor(self.t_end_s / self.dt_s + 1e-9)
        if steps > MAX_STEPS:
            raise ValueError(f"t_end_s / dt_s = {self.t_end_s:g} / {self.dt_s:g} = {steps} time steps exceeds {MAX_STEPS}; "
                             "use a larger dt_s or a shorter t_end_s")
        if self.include_response and steps + 1 > MAX_RESPONSE_SAMPLES:
            raise ValueError(f"include_response returns at most {MAX_RESPONSE_SAMPLES} samples; this run has {steps + 1} "
                             "(use a larger dt_s or a shorter t_end_s)")
        longest = math.floor(self.longest_record_s() / self.dt_s + 1e-9)
        if longest > MAX_STEPS:
            raise ValueError(f"max_record_s / dt_s = {self.max_record_s:g} / {self.dt_s:g} = {longest} time steps exceeds "
                             f"{MAX_STEPS}; use a larger dt_s, a shorter max_record_s or extend_record=false")
        if self.include_response and longest + 1 > MAX_RESPONSE_SAMPLES:
            raise ValueError(f"include_response returns at most {MAX_RESPONSE_SAMPLES} samples; max_record_s = "
                             f"{self.max_record_s:g} s may run {longest + 1} (use a larger dt_s, a shorter max_record_s or "
                             "leave it out)")
        if self.kind == "series" and (len(self.series_t_s) < 2 or len(self.series_t_s) != len(self.series_f_n)):
            raise ValueError(f"kind=series needs series_t_s and series_f_n of the same length >= 2, got "
                             f"{len(self.series_t_s)} and {len(self.series_f_n)}")
        return self


class ShaperBody(BaseModel):
    """An input shaper for the move (:func:`cmrobot.shaping.design.design_shaper`): one design
    per mode, convolved."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["zv", "zvd", "zvdd", "ei", "ei2", "ei3"] = Field("zv", description="ZV, ZVD, ZVDD (Singer & Seering "
                                                                    "1990), EI, 2- or 3-hump EI (Singhose et al.)")
    frequencies_hz: Annotated[list[Annotated[float, Field(gt=0.0, le=1e4, allow_inf_nan=False)]],
                              Field(min_length=1, max_length=3)] = Field(
        description="undamped natural frequency of each mode to cancel [Hz] (e.g. the first in-plane and first lateral)")
    damping_ratios: Annotated[list[Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)]],
                              Field(min_length=1, max_length=3)] | None = Field(
        None, description="damping ratio of each mode [-] (one for all, or one per mode; default: the request's Rayleigh "
                          "damping at each frequency)")
    tolerable_vibration: Finite = Field(0.05, gt=0.0, lt=1.0, description="EI family: residual allowed at the humps [-]")
    stretch: StrictBool = Field(False, description="slow the move down when the shaped move exceeds a drive limit (else 422)")

    @field_validator("frequencies_hz")
    @classmethod
    def _distinct(cls, frequencies_hz: list[float]) -> list[float]:
        if len(set(frequencies_hz)) != len(frequencies_hz):
            raise ValueError(f"frequencies_hz {frequencies_hz} names a mode twice (its shaper would be convolved with "
                             "itself); give each mode's frequency once, or a more robust kind (zvd, ei2)")
        return frequencies_hz


class MoveRequest(_PayloadOptions):
    """A time-optimal jerk-limited rest-to-rest move (Ruckig), its closed-loop motor torques
    and A13's flexible response (``cmrobot move --json``)."""

    from_theta_rad: Annotated[list[Finite], Field(min_length=4, max_length=4)] = Field(
        description="start pose theta1..theta4 [rad]: motor angles, or host (configuration A) angles with host=true")
    to_theta_rad: Annotated[list[Finite], Field(min_length=4, max_length=4)] = Field(
        description="end pose theta1..theta4 [rad]: motor angles, or host angles with host=true")
    host: StrictBool = Field(False, description="the poses are host (configuration A) angles")
    rate_hz: Finite = Field(1000.0, ge=1.0, le=MAX_MOVE_RATE_HZ, description="sampling rate [Hz] of the move and of the "
                            f"residual record after it; rate_hz x duration <= {MAX_MOVE_SAMPLES} samples, and with the flexible "
                            f"response rate_hz x (duration + 30 s) <= {MAX_RECORD_SAMPLES}")
    synchronization: Literal["phase", "time"] = Field("phase", description="phase: a straight line in motor angles; time: "
                                                      "every motor its own profile, all finishing together")
    tolerance_m: Finite = Field(1e-4, gt=0.0, le=1.0, description="settling tolerance of A13 [m] (1e-4 = 0.1 mm)")
    n_modes: int = Field(16, ge=1, le=50, description="modes of the flexible response (16: converged to 1e-4 of the peak)")
    locked: StrictBool = Field(False, description="actuated joints rigid in the beam model (default: reducer stiffness)")
    rigid_only: StrictBool = Field(False, description="skip the flexible response (no residual block)")
    alpha_per_s: Finite | None = Field(None, ge=0.0, le=1e4, description="Rayleigh alpha [1/s] (default: 2 % at 5 and 60 Hz)")
    beta_s: Finite | None = Field(None, ge=0.0, le=1.0, description="Rayleigh beta [s]")
    shaper: ShaperBody | None = Field(None, description="an input shaper the move is convolved with (default: none); the "
                                      "drive limits are re-checked on the shaped move")


class SceneRequest(PoseRequest):
    """Meshcat commands that draw the robot at a pose."""

    objects: StrictBool = Field(True, description="include the scene objects (false: only the transforms of a pose update)")


class ModeSceneRequest(PoseRequest):
    """Meshcat commands that animate a mode shape of the beam model at a pose."""

    mode: int = Field(1, ge=1, le=50, description="mode number (1 = lowest frequency)")
    locked: StrictBool = Field(False, description="actuated joints rigid")
    scale_m: Finite = Field(0.15, gt=0.0, le=1.0, description="largest nodal translation drawn [m]")
    frames: int = Field(40, ge=2, le=200, description="animation frames per period")


#: Most poses of a move animation (keys of meshcat's animation: a few kB each).
MAX_MOVE_KEYS = 200


class MoveSceneRequest(_ModelBody):
    """Meshcat commands that play a move (a /v1/move answer's samples) in the viewer."""

    t_s: Annotated[list[Finite], Field(min_length=2, max_length=MAX_MOVE_KEYS)] = Field(
        description=f"times of the poses [s], increasing (at most MAX_MOVE_KEYS = {MAX_MOVE_KEYS})")
    theta_rad: Annotated[list[Annotated[list[Finite], Field(min_length=4, max_length=4)]],
                         Field(min_length=2, max_length=MAX_MOVE_KEYS)] = Field(
        description="theta1..theta4 [rad] of the configuration's motors at each time (rows of /v1/move's theta_rad)")
    fps: Finite = Field(60.0, ge=1.0, le=240.0, description="animation frames per second of move time [1/s]")

    @model_validator(mode="after")
    def _paired(self) -> MoveSceneRequest:
        if len(self.t_s) != len(self.theta_rad):
            raise ValueError(f"t_s has {len(self.t_s)} times but theta_rad {len(self.theta_rad)} poses: give one pose per time")
        if any(b <= a for a, b in zip(self.t_s, self.t_s[1:])):
            raise ValueError("t_s must increase strictly (the times of the move's samples in order)")
        return self


class MapRequest(_ModelBody):
    """An inertia or dynamics map over the workspace (a job)."""

    kind: Literal["inertia", "dynamics"] = Field("inertia", description="what is mapped")
    points_per_axis: int = Field(
        51, ge=2, le=MAX_INERTIA_GRID,
        description=f"grid points per axis (inertia <= {MAX_INERTIA_GRID}, dynamics <= {MAX_DYNAMICS_GRID})")
    grid_kind: Literal["host", "motor"] = Field(
        "host", description="host: host-angle grid (the same poses in every configuration); motor: this configuration's motor box")
    theta1_rad: Finite = Field(0.0, description="fixed base yaw [rad] (host value)")
    theta4_rad: Finite = Field(0.0, description="fixed host gripper angle [rad]")
    about_point_m: Annotated[list[Finite], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="inertia: point the axes pass through [m]")
    include_fixed: StrictBool = Field(True, description="inertia: count the bodies fixed to the universe")

    @model_validator(mode="after")
    def _bounded(self) -> MapRequest:
        if self.kind == "dynamics" and self.points_per_axis > MAX_DYNAMICS_GRID:
            raise ValueError(f"points_per_axis = {self.points_per_axis} exceeds {MAX_DYNAMICS_GRID} for a dynamics map "
                             f"({self.points_per_axis ** 2} modal analyses)")
        return self


class CycleRequest(_ModelBody):
    """A pallet cycle of one or more configurations (a job; ``cmrobot cycle``'s report.json
    as its result)."""

    config: Literal["A", "B", "C", "D", "all"] | Annotated[list[Config], Field(min_length=1, max_length=4)] = Field(
        "all", description="a configuration, 'all' (A-D) or a list such as ['A', 'D']")
    pattern: dict[str, Any] = Field(description="the pallet pattern: the YAML file's content as a JSON object (keys of "
                                    "docs/cycles.md: pick_m, pallet_origin_m, box_m, box_mass_kg, rows, columns, layers, "
                                    f"approach_height_m, grip_dwell_s, release_dwell_s; optional name, pick_yaw_deg, yaw_deg); "
                                    f"at most MAX_CYCLE_BOXES = {MAX_CYCLE_BOXES} boxes")
    payload_kg: Finite | None = Field(None, gt=0.0, le=MAX_PAYLOAD_KG, description="box mass [kg] overriding the pattern's "
                                      "box_mass_kg (at most rated_payload_kg unless allow_overload)")
    allow_overload: StrictBool = Field(False, description="accept a box heavier than the parameter rated_payload_kg")
    tolerance_m: Finite = Field(1e-4, gt=0.0, le=1.0, description="A13 must be within this before the release [m] (1e-4 = 0.1 mm)")
    rate_hz: Finite = Field(500.0, ge=10.0, le=MAX_CYCLE_RATE_HZ, description=f"sampling rate of the legs [Hz], at most "
                            f"{MAX_CYCLE_RATE_HZ:g}")
    n_modes: int = Field(20, ge=1, le=50, description="modes of the flexible responses")
    residual_legs: Literal["all", "lower"] = Field("all", description="'all' (default): flexible responses of every leg, "
                                                   "chained through the dwells and from box to box; 'lower': of the loaded legs only "
                                                   "(lift from rest, travel, lower, chained; the approach's ringing dropped)")

    @field_validator("pattern")
    @classmethod
    def _a_pattern(cls, pattern: dict[str, Any]) -> dict[str, Any]:
        from cmrobot.motion.pattern import pattern_from_dict

        try:
            checked = pattern_from_dict(pattern)
        except CMRobotError as exc:  # the file loader's checks: the message names the key
            raise ValueError(str(exc)) from None
        if checked.n_boxes > MAX_CYCLE_BOXES:
            raise ValueError(f"rows x columns x layers = {checked.rows} x {checked.columns} x {checked.layers} = "
                             f"{checked.n_boxes} boxes exceeds this server's limit of MAX_CYCLE_BOXES = {MAX_CYCLE_BOXES}; "
                             "split the pallet or run it in-process (cmrobot cycle)")
        return pattern

    def configs(self) -> list[str]:
        """The configurations, in order."""
        if self.config == "all":
            return ["A", "B", "C", "D"]
        return [self.config] if isinstance(self.config, str) else list(dict.fromkeys(self.config))

    def checked_pattern(self):
        """The :class:`~cmrobot.motion.pattern.PalletPattern` of ``pattern``."""
        from cmrobot.motion.pattern import pattern_from_dict

        return pattern_from_dict(self.pattern)

    def cycle_options(self) -> dict:
        """Keyword options of :func:`cmrobot.motion.cycle.pallet_cycle`."""
        return {"params": dict(self.params), "payload_kg": self.payload_kg, "allow_overload": self.allow_overload,
                "tolerance_m": self.tolerance_m, "rate_hz": self.rate_hz, "n_modes": self.n_modes,
                "residual_legs": self.residual_legs}
