"""Answers of the JSON API (pydantic): the schema of every document a route answers with,
so that ``/openapi.json`` (and ``/docs``) tells what comes back and a generated client
types it.

The routes build their answers with :mod:`cmrobot.documents` and send them as they are
(numbers to the last bit, NaN as ``null``); these models describe them. Every model
forbids fields it does not name, and the service tests validate real answers against
them, so a field added to a document without its description here fails a test. SI units,
angles in rad; ``null`` where a number is undefined (NaN) or unbounded.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from cmrobot.dynamics.maps import QUANTITIES as DYNAMICS_QUANTITIES
from cmrobot.dynamics.maps import TRUNCATION as DYNAMICS_TRUNCATION
from cmrobot.dynamics.maps import shown_name as dynamics_shown_name
from cmrobot.service.models import CycleRequest, MapRequest

__all__ = [
    "MoveSceneDocument",
    "PatternDocument",
    "ConfigurationDocument",
    "CycleResult",
    "DynamicsMapResult",
    "ErrorDocument",
    "FrameDocument",
    "Health",
    "InertiaBatchDocument",
    "InertiaDocument",
    "InertiaMapResult",
    "JobDocument",
    "JobSubmitted",
    "LimitsDocument",
    "ModeSceneDocument",
    "ModesBatchDocument",
    "ModesDocument",
    "MoveDocument",
    "ParameterDocument",
    "PoseDocument",
    "PoseError",
    "SceneDocument",
    "VibrationDocument",
]

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vector4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Matrix3 = Annotated[list[Vector3], Field(min_length=3, max_length=3)]
#: A map quantity over the grid, indexed [axis2][axis3]; null outside the workspace.
GridValues = list[list[float | None]]
JobState = Literal["queued", "running", "done", "failed", "cancelled"]


class _Answer(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _PoseAngles(_Answer):
    config: Literal["A", "B", "C", "D"] = Field(description="configuration")
    theta_rad: Vector4 = Field(description="the configuration's motor angles theta1..theta4 [rad]")
    host_theta_rad: Vector4 = Field(description="the same pose in host (configuration A) angles [rad]")


# -- errors ------------------------------------------------------------------------------------
class ErrorEntry(_Answer):
    """One problem of a request that failed validation."""

    field: str = Field(description="dotted path of the field ('body': the body as a whole)")
    value: Any = Field(description="the value found (JSON; shortened when long)")
    allowed: str = Field(description="what the field allows")


class ErrorBody(_Answer):
    """What went wrong."""

    status: int = Field(description="the HTTP status, repeated")
    type: str = Field(description="kind of error: 'validation', 'http', 'internal', or the project's exception "
                                  "(WorkspaceError, ClosureError, UnknownJob, JobQueueFull, TimeLimitExceeded, ...)")
    message: str = Field(description="what is wrong, what is allowed and how to fix it")
    errors: list[ErrorEntry] | None = Field(None, description="validation errors: one entry per problem")


class ErrorDocument(_Answer):
    """Every error answer of the service (4xx and 5xx)."""

    error: ErrorBody


# -- the pose-based answers -----------------------------------------------------------------
class PoseDocument(_PoseAngles):
    """A closed pose (``cmrobot pose --json`` in radians)."""

    q: dict[str, float] = Field(description="every joint's value [rad] by joint name")
    points: dict[str, Vector3] = Field(description="named points (A1..A13, B1.., ...) in the world frame [m]")
    motors: dict[str, Vector3] = Field(description="motor positions in the world frame [m]")
    closure_residual_m: float = Field(description="largest loop-closure gap at the pose [m]")


class LimitsDocument(_PoseAngles):
    """Range of each motor angle with the others held (the workspace's slice through the pose)."""

    lower_rad: Vector4 = Field(description="lowest value of each motor angle [rad]")
    upper_rad: Vector4 = Field(description="highest value of each motor angle [rad]")


class PayloadDocument(_Answer):
    """The box on the gripper (:meth:`cmrobot.Payload.to_dict`)."""

    name: str = Field(description="label")
    mass_kg: float = Field(description="mass [kg]")
    box_m: Vector3 | None = Field(description="box sides along the gripper frame's axes [m]; null: a point mass or a tensor")
    inertia_com_kgm2: Matrix3 = Field(description="inertia tensor about its centre of mass, gripper-frame axes [kg m^2]")
    offset_m: Vector3 = Field(description="centre of mass from A13 in the gripper frame [m]")
    frame: str = Field(description="the frame of offset_m and inertia_com_kgm2")


PAYLOAD_FIELD = "the payload of the request, or null (an empty gripper)"


class InertiaDocument(_PoseAngles):
    """Composite inertia at a pose (``cmrobot inertia --json`` in radians)."""

    about_point_m: Vector3 = Field(description="point the axes pass through [m]")
    include_fixed: bool = Field(description="bodies fixed to the universe counted")
    Jx_kgm2: float = Field(description="moment of inertia about the x axis [kg m^2]")
    Jy_kgm2: float = Field(description="moment of inertia about the y axis [kg m^2]")
    Jz_kgm2: float = Field(description="moment of inertia about the z axis [kg m^2]")
    inertia_tensor_kgm2: Matrix3 = Field(description="inertia tensor about the point [kg m^2]")
    mass_kg: float = Field(description="mass counted [kg]")
    com_m: Vector3 = Field(description="centre of mass [m]")
    closure_residual_m: float = Field(description="largest loop-closure gap at the pose [m]")
    payload: PayloadDocument | None = Field(description=PAYLOAD_FIELD)


class PoseError(_Answer):
    """A pose of a batch that was not answered."""

    index: int = Field(description="its index in the request's theta_rad (from 0)")
    message: str = Field(description="why (outside the workspace: the bounds; loops that do not close)")


class InertiaBatchDocument(_Answer):
    """Composite inertia at many poses (POST /v1/inertia at each; null at the poses in errors)."""

    config: Literal["A", "B", "C", "D"] = Field(description="configuration")
    n_poses: int = Field(description="poses asked, answered in their order (the angles are not repeated: POST /v1/pose has them)")
    about_point_m: Vector3 = Field(description="point the axes pass through [m]")
    include_fixed: bool = Field(description="bodies fixed to the universe counted")
    Jx_kgm2: list[float | None] = Field(description="moment of inertia about the x axis at each pose [kg m^2]")
    Jy_kgm2: list[float | None] = Field(description="moment of inertia about the y axis at each pose [kg m^2]")
    Jz_kgm2: list[float | None] = Field(description="moment of inertia about the z axis at each pose [kg m^2]")
    com_m: list[list[float | None]] = Field(description="centre of mass at each pose [m]")
    inertia_tensor_kgm2: list[list[list[float | None]]] | None = Field(
        description="every pose's inertia tensor about the point [kg m^2] (include_tensor); null otherwise")
    mass_kg: float | None = Field(description="mass counted [kg] (the same at every pose); null: no pose answered")
    closure_residual_m: float = Field(description="largest loop-closure gap of the batch [m]")
    errors: list[PoseError] = Field(description="the poses not answered (their values are null)")
    payload: PayloadDocument | None = Field(description=PAYLOAD_FIELD)


class ModesDocument(_PoseAngles):
    """Natural frequencies of the beam model (``cmrobot modes --json`` in radians)."""

    frequencies_hz: list[float] = Field(description="lowest natural frequencies, ascending [Hz]")
    end_direction: list[Vector3] = Field(description="unit direction A13 moves in each mode (world frame)")
    mode_kinds: list[Literal["lateral", "in-plane", "local"]] = Field(
        description="what each mode does at A13: lateral (across the arm plane), in-plane, or local (A13 barely moves)")
    first_in_plane_hz: float | None = Field(description="lowest frequency moving A13 in the arm plane [Hz]; null: none among the n_modes computed")
    first_lateral_hz: float | None = Field(description="lowest frequency moving A13 across the arm plane [Hz]; null: none among the n_modes computed")
    n_elements: int = Field(description="beam elements of the model")
    joints: str = Field(description="how the actuated joints are modelled")
    payload: PayloadDocument | None = Field(description=PAYLOAD_FIELD)


class ModesBatchDocument(_Answer):
    """Natural frequencies at many poses (POST /v1/modes at each; null at the poses in errors)."""

    config: Literal["A", "B", "C", "D"] = Field(description="configuration")
    n_poses: int = Field(description="poses asked, answered in their order (the angles are not repeated: POST /v1/pose has them)")
    n_modes: int = Field(description="modes asked at each pose")
    frequencies_hz: list[list[float | None]] = Field(description="the lowest n_modes natural frequencies at each pose, ascending [Hz]")
    first_in_plane_hz: list[float | None] = Field(
        description="lowest frequency moving A13 in the arm plane at each pose [Hz]; null: none among the n_modes computed, or the pose is in errors")
    first_lateral_hz: list[float | None] = Field(
        description="lowest frequency moving A13 across the arm plane at each pose [Hz]; null: none among the n_modes computed, or the pose is in errors")
    n_elements: int | None = Field(description="beam elements of the model (the same at every pose); null: no pose answered")
    joints: str = Field(description="how the actuated joints are modelled")
    closure_residual_m: float = Field(description="largest loop-closure gap of the poses answered [m]")
    errors: list[PoseError] = Field(description="the poses not answered (their values are null)")
    payload: PayloadDocument | None = Field(description=PAYLOAD_FIELD)


class Excitation(_Answer):
    """The force at A13."""

    kind: Literal["rectangular", "half-sine", "release", "series"]
    force_n: float = Field(description="force amplitude [N]")
    direction: Literal["x", "y", "z"] = Field(description="world axis of the force")
    node: str = Field(description="where the force acts")
    duration_s: float | None = Field(None, description="pulse duration [s] (rectangular, half-sine)")


class Damping(_Answer):
    """Rayleigh damping C = alpha M + beta K."""

    alpha_per_s: float = Field(description="alpha [1/s]")
    beta_s: float = Field(description="beta [s]")


class ResidualMetrics(_Answer):
    """Residual-vibration metrics of A13 along one world axis (SI; null: undefined)."""

    window_start_s: float = Field(description="start of the evaluation window [s]")
    window_end_s: float = Field(description="end of the window [s]")
    max_amplitude_m: float = Field(description="largest |displacement| in the window [m]")
    time_of_max_s: float = Field(description="time of that maximum [s]")
    dominant_frequency_hz: float | None = Field(description="FFT peak frequency [Hz]")
    dominant_period_s: float | None = Field(description="1 / dominant frequency [s]")
    zero_crossing_period_s: float | None = Field(description="mean period between upward zero crossings [s]")
    matched_mode: int | None = Field(description="number (from 1) of the closest natural frequency")
    matched_mode_frequency_hz: float | None = Field(description="that natural frequency [Hz]")
    threshold_m: float | None = Field(description="attenuation threshold [m]")
    threshold_kind: Literal["relative", "absolute"] = Field(description="how the threshold was given")
    threshold_ratio: float | None = Field(description="threshold / max amplitude (relative threshold)")
    attenuation_time_s: float | None = Field(description="time from the window start until the response stays below the threshold [s]")
    settled: bool = Field(description="false: not settled within the record (the threshold is exceeded within "
                                      "min_periods_after dominant periods of its end)")
    residual_amplitude_m: float = Field(description="largest |displacement| over the last dominant period of the record [m]")
    time_within_s: float = Field(description="how long the record stays within the threshold at its end [s]")
    min_periods_after: float = Field(description="dominant periods the record must run past the settling time")
    log_decrement: float | None = Field(description="logarithmic decrement")
    damping_ratio: float | None = Field(description="damping ratio from the decrement")
    n_peaks: int = Field(description="peaks used")


class Settling(_Answer):
    """How the settling times were decided (the one rule of :func:`cmrobot.fem.settling_time`)."""

    threshold_ratio: float = Field(description="relative tolerance: a fraction of each axis' max amplitude")
    settle_tolerance_m: float | None = Field(description="absolute tolerance [m], or null (relative)")
    extend_record: bool = Field(description="the record grew until every axis settled")
    max_record_s: float = Field(description="cap on the record's growth [s]")
    min_periods_after: float = Field(description="dominant periods the record must run past the settling time")
    rule: str = Field(description="the rule in words")


class AxisMetrics(_Answer):
    """The metrics along each world axis."""

    x: ResidualMetrics
    y: ResidualMetrics
    z: ResidualMetrics


class VibrationDocument(_PoseAngles):
    """Residual vibration of A13 after the excitation (one configuration of ``cmrobot vibration``'s metrics.json)."""

    excitation: Excitation
    damping: Damping
    method: Literal["modal-exact", "modal-newmark", "newmark"] = Field(description="time integration")
    joints: str = Field(description="how the actuated joints are modelled")
    metrics: AxisMetrics
    frequencies_hz: list[float] = Field(description="natural frequencies of the model [Hz]")
    n_elements: int = Field(description="beam elements of the model")
    dt_s: float = Field(description="time step [s]")
    t_end_s: float = Field(description="simulated time [s]")
    record_s: float = Field(description="length of the record run (grown from t_end_s until settled, up to max_record_s) [s]")
    settled: bool = Field(description="every axis settled within the record")
    settling: Settling
    t_s: list[float] | None = Field(None, description="include_response: sample times [s]")
    y_m: list[float] | None = Field(None, description="include_response: displacement of A13 along world y [m]")
    z_m: list[float] | None = Field(None, description="include_response: displacement of A13 along world z [m]")
    payload: PayloadDocument | None = Field(description=PAYLOAD_FIELD)


# -- the beam model (fem-frame/2) -----------------------------------------------------------
class FrameExcitation(_Answer):
    node: int = Field(description="node of A13")
    point: str
    dof: str
    force_n: float = Field(description="the paper's force [N]")


class FrameContext(_PoseAngles):
    """Where the beam model comes from."""

    excitation: FrameExcitation
    point_nodes: dict[str, int] = Field(description="node of each named point")
    member_elements: dict[str, list[int]] = Field(description="elements of each member")
    note: str


class FrameNode(_Answer):
    index: int
    name: str
    xyz_m: Vector3 = Field(description="position in the world frame [m]")


class FrameElement(_Answer):
    """A beam element (SI)."""

    index: int
    name: str
    nodes: Annotated[list[int], Field(min_length=2, max_length=2)]
    formulation: str = Field(description="timoshenko, euler-bernoulli or paper")
    E_pa: float
    G_pa: float
    rho_kgm3: float
    area_m2: float
    iy_m4: float
    iz_m4: float
    j_m4: float
    ip_m4: float
    shear_area_y_m2: float
    shear_area_z_m2: float
    rotary_inertia: bool
    torsional_inertia: str = Field(description="polar or torsion_constant")
    local_axes: Matrix3 = Field(description="rows: the local axes in the world frame")
    ref_vector_z: Vector3 = Field(description="local z (OpenSees vecxz)")


class FrameMass(_Answer):
    node: int
    mass_kg: float
    inertia_kgm2: Matrix3 = Field(description="about the centre of mass [kg m^2]")
    offset_m: Vector3 = Field(description="centre of mass from the node [m]")
    name: str


class FrameSupport(_Answer):
    node: int
    dofs: list[str]


class FrameHinge(_Answer):
    index: int
    name: str
    master: int
    slave: int
    axis: Vector3
    stiffness_nm_per_rad: float
    locked: bool


class FrameDocument(_Answer):
    """The beam model at a pose in fem-frame/2 JSON (``cmrobot frame`` in radians)."""

    cmrobot: FrameContext
    schema_: str = Field(alias="schema", description="fem-frame/2")
    units: dict[str, str]
    dof_order: list[str]
    nodes: list[FrameNode]
    elements: list[FrameElement]
    masses: list[FrameMass]
    supports: list[FrameSupport]
    hinges: list[FrameHinge]


# -- the page's scenes ----------------------------------------------------------------------
class MeshcatCommand(BaseModel):
    """One Meshcat viewer command (``viewer.handle_command``); its other fields depend on its type."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(description="set_object, set_transform, set_property, delete, set_animation, ...")
    path: str = Field(description="scene-tree path it acts on")


class SceneDocument(_PoseAngles):
    """Meshcat commands that draw the robot at a pose."""

    commands: list[MeshcatCommand]


class ModeSceneDocument(SceneDocument):
    """Meshcat commands that animate a mode shape."""

    mode: int = Field(description="mode number (1 = lowest)")
    frequency_hz: float = Field(description="its natural frequency [Hz]")


class MoveSceneDocument(_Answer):
    """Meshcat commands that play a move: one ``set_animation`` (keys on every drawn body)."""

    config: Literal["A", "B", "C", "D"] = Field(description="configuration")
    duration_s: float = Field(description="time from the first pose to the last [s] (the animation plays in real time)")
    commands: list[MeshcatCommand]


class PatternDocument(_Answer):
    """A shipped pallet pattern."""

    key: str = Field(description="its name (cmrobot cycle --pattern KEY)")
    pattern: dict[str, Any] = Field(description="the YAML file's content: the pattern of POST /v1/cycle (docs/cycles.md)")


# -- moves -------------------------------------------------------------------------------------
class Planner(_Answer):
    """How the move was planned (link-side joint limits)."""

    planner: Literal["ruckig"]
    synchronization: Literal["phase", "time"] = Field(description="phase: a straight line in motor angles; time: all finish together")
    max_velocity_rad_s: Vector4 = Field(description="joint speed limits [rad/s]")
    max_accel_rad_s2: Vector4 = Field(description="joint acceleration limits [rad/s^2]")
    max_jerk_rad_s3: Vector4 = Field(description="joint jerk limits [rad/s^3]")


class MotorRating(_Answer):
    """One motor over the move against its ratings (:func:`cmrobot.motion.rating_summary`)."""

    joint_peak_torque_nm: float = Field(description="peak |torque| at the joint, link side [N m]")
    joint_rms_torque_nm: float = Field(description="RMS torque at the joint over the move [N m]")
    shaft_peak_torque_nm: float = Field(description="peak |torque| at the motor shaft (reducer and rotor inertia) [N m]")
    shaft_rms_torque_nm: float = Field(description="RMS shaft torque [N m]")
    shaft_peak_speed_rad_s: float = Field(description="peak |shaft speed| [rad/s]")
    peak_power_w: float = Field(description="peak mechanical power [W]")
    rated_torque_nm: float = Field(description="motor's rated (continuous) torque [N m]")
    peak_torque_nm: float = Field(description="motor's peak torque [N m]")
    max_speed_rad_s: float = Field(description="motor's top speed [rad/s]")
    reducer_ratio: float = Field(description="reducer ratio N")
    peak_torque_share: float = Field(description="shaft peak torque / peak_torque_nm")
    rms_torque_share: float = Field(description="shaft RMS torque / rated_torque_nm")
    within_ratings: bool = Field(description="peak, RMS and speed all within the ratings")


class Drives(_Answer):
    """The drive limits of the parameter set (motor side unless named joint_)."""

    max_speed_rad_s: Vector4 = Field(description="motor top speeds [rad/s]")
    rated_torque_nm: Vector4 = Field(description="rated torques [N m]")
    peak_torque_nm: Vector4 = Field(description="peak torques [N m]")
    rotor_inertia_kgm2: Vector4 = Field(description="rotor inertias [kg m^2]")
    reducer_ratio: Vector4 = Field(description="reducer ratios")
    max_accel_rad_s2: Vector4 = Field(description="joint acceleration limits [rad/s^2]")
    max_jerk_rad_s3: Vector4 = Field(description="joint jerk limits [rad/s^3]")
    joint_max_speed_rad_s: Vector4 = Field(description="joint speed limits (motor speed / ratio) [rad/s]")


class MoveResidual(_Answer):
    """A13's residual vibration after the move."""

    peak_m: float = Field(description="peak |elastic deflection| of A13 after the move ends [m]")
    settle_s: float | None = Field(description="time after the move until the envelope stays within tolerance_m [s]")
    tolerance_m: float = Field(description="the settling tolerance [m]")
    peak_during_move_m: float = Field(description="peak |elastic deflection| during the move [m]")
    envelope: str = Field(description="how the settling envelope is bounded")
    modes: int = Field(description="modes of the response")
    first_frequency_hz: float = Field(description="lowest natural frequency of the end pose's beam model [Hz]")
    mode_sets: int = Field(description="poses along the path whose modes the response was computed on (cmrobot.motion.flexible.stage_poses)")


class MoveDocument(_Answer):
    """A rest-to-rest move (``cmrobot move --json`` with the end poses in radians)."""

    config: Literal["A", "B", "C", "D"] = Field(description="configuration")
    from_theta_rad: Vector4 = Field(description="start pose, motor angles [rad]")
    to_theta_rad: Vector4 = Field(description="end pose, motor angles [rad]")
    from_host_theta_rad: Vector4 = Field(description="start pose, host (configuration A) angles [rad]")
    to_host_theta_rad: Vector4 = Field(description="end pose, host angles [rad]")
    duration_s: float = Field(description="duration of the move [s]")
    rate_hz: float = Field(description="sampling rate [Hz] (the last step may be shorter: it ends exactly at duration_s)")
    planner: Planner
    payload_kg: float = Field(description="payload mass [kg] (0: an empty gripper)")
    payload: PayloadDocument | None = Field(description=PAYLOAD_FIELD)
    t_s: list[float] = Field(description="sample times [s]")
    theta_rad: list[Vector4] = Field(description="motor angles theta1..theta4 per sample [rad]")
    theta_dot_rad_s: list[Vector4] = Field(description="their speeds [rad/s]")
    theta_ddot_rad_s2: list[Vector4] = Field(description="their accelerations [rad/s^2]")
    torque_nm: list[Vector4] = Field(description="torques at the driving joints theta1..theta4, link side [N m]")
    torque_is: str = Field(description="what torque_nm is")
    motors: dict[str, MotorRating] = Field(description="M1..M4 against their ratings")
    drives: Drives
    residual: MoveResidual | None = Field(None, description="A13's residual vibration (absent: rigid_only or a move of no length)")
    deflection_t_s: list[float] | None = Field(None, description="times of a13_deflection_m [s] (the move, then the record after it)")
    a13_deflection_m: list[Vector3] | None = Field(None, description="A13's elastic deflection from its static sag, world axes "
                                                   "of the end pose [m]")
    flexible_model: str | None = Field(None, description="what the flexible response models")
    shaping: dict[str, Any] | None = Field(None, description="the input shaper applied (absent: none): shaper (kind, "
                                           "times_s, amplitudes, designs), delay_s, stretch, duration_s, "
                                           "unshaped_duration_s, peaks (per motor, against the limits)")


# -- the configurations and parameters ------------------------------------------------------
class ConfigurationDocument(_Answer):
    """A configuration and its workspace."""

    name: Literal["A", "B", "C", "D"]
    actuated_joints: list[str]
    host_lower_rad: Vector4 = Field(description="host box, lower corner [rad]")
    host_upper_rad: Vector4 = Field(description="host box, upper corner [rad]")
    host_map: Annotated[list[Vector4], Field(min_length=4, max_length=4)] = Field(
        description="motor angles = host_map @ host angles")
    motor_box_lower_rad: Vector4 = Field(description="box of the motor angles, lower corner [rad]")
    motor_box_upper_rad: Vector4 = Field(description="box of the motor angles, upper corner [rad]")
    points: list[str] = Field(description="names of the points")
    note: str


class ParameterDocument(_Answer):
    """A model parameter."""

    name: str
    value: float = Field(description="default value (SI, angles in deg)")
    derived: bool = Field(description="derived from others unless set")
    unit: str
    lower: float | None = Field(description="lowest plausible value; null: unbounded")
    upper: float | None = Field(description="highest plausible value; null: unbounded")
    lower_inclusive: bool
    kind: str
    description: str


# -- jobs -----------------------------------------------------------------------------------
class JobSubmitted(_Answer):
    """A job accepted (a map or a cycle)."""

    id: str = Field(description="job id (16 hex digits)")
    state: Literal["queued"]
    url: str = Field(description="where its state and result are: GET this")


class MapGrid(_Answer):
    """The grid of a map."""

    kind: Literal["host", "motor"]
    points_per_axis: int
    theta1_rad: float
    theta4_rad: float
    axis2_rad: list[float] = Field(description="theta2 of each row [rad]")
    axis3_rad: list[float] = Field(description="host thetaA3 (host grid) or theta3 (motor grid) of each column [rad]")
    inside: list[list[bool]] = Field(description="node inside the workspace, [axis2][axis3]")
    axes: str


class MapStats(_Answer):
    """Statistics of a quantity over the nodes inside the workspace."""

    quantity: str
    mean: float | None
    max: float | None
    min: float | None
    range: float | None
    argmax_host_deg: list[float] = Field(description="(theta2, host thetaA3) of the maximum [deg]")
    argmin_host_deg: list[float] = Field(description="(theta2, host thetaA3) of the minimum [deg]")
    argmax_theta_deg: list[float] = Field(description="(theta2, theta3) of the maximum [deg]")
    argmin_theta_deg: list[float] = Field(description="(theta2, theta3) of the minimum [deg]")


class InertiaMapResult(_Answer):
    """An inertia map (``cmrobot inertia-map``)."""

    config: Literal["A", "B", "C", "D"]
    kind: Literal["inertia"]
    params: dict[str, float] = Field(description="the parameter overrides of the request")
    grid: MapGrid
    about_point_m: Vector3
    include_fixed: bool
    Jx_kgm2: GridValues = Field(description="Jx over the grid [kg m^2]")
    Jz_kgm2: GridValues = Field(description="Jz over the grid [kg m^2]")
    stats: dict[str, MapStats] = Field(description="statistics of Jx and Jz")
    max_residual_m: float = Field(description="largest loop-closure gap met [m]")
    units: dict[str, str]


class MapExcitation(_Answer):
    """The pulse of a dynamics map."""

    kind: Literal["rectangular", "half-sine", "release", "series"]
    force_n: float = Field(description="[N]")
    duration_s: float = Field(description="[s]")
    direction: Literal["x", "y", "z"]
    series_t_s: list[float]
    series_f_n: list[float]


class _DynamicsMapBase(_Answer):
    """A dynamics map (``cmrobot dynamics-map``)."""

    config: Literal["A", "B", "C", "D"]
    kind: Literal["dynamics"]
    params: dict[str, float] = Field(description="every parameter of the model (SI, deg)")
    grid: MapGrid
    mechanism: list[list[bool]] = Field(description="beam model is a mechanism at the node (values null)")
    mechanism_notes: list[tuple[list[float], str]] = Field(description="(host angles [deg], message) of each mechanism pose")
    excitation: MapExcitation
    damping: Damping
    n_modes: int
    truncation_target: float
    threshold_ratio: float
    settle_tolerance_m: float | None = Field(description="absolute attenuation threshold [m], or null (relative)")
    settings: dict[str, Any] = Field(description="what else made the map (joints, elements, reference pose, ...)")
    max_residual_m: float = Field(description="largest loop-closure gap met [m]")
    units: dict[str, str]


def _dynamics_units() -> dict[str, str]:
    """Unit of each quantity of a dynamics map, as the answer shows them (lengths in mm, ``_mm`` keys)."""
    return {key: unit for key, unit, _ in map(dynamics_shown_name, (*DYNAMICS_QUANTITIES, *DYNAMICS_TRUNCATION))}


#: The dynamics map's quantities, one grid of values each (named by the dynamics layer).
DynamicsMapResult = create_model(
    "DynamicsMapResult",
    __base__=_DynamicsMapBase,
    __doc__="A dynamics map (``cmrobot dynamics-map``): each quantity over the grid, null outside the workspace.",
    **{name: (GridValues, Field(description=f"{name} over the grid [{unit}]"))
       for name, unit in _dynamics_units().items()},
)


class CyclePattern(_Answer):
    """The pallet pattern of a cycle, checked (SI units, yaw in deg)."""

    name: str
    pick_m: Vector3 = Field(description="A13 at the pick [m]")
    pick_yaw_deg: float = Field(description="gripper yaw at the pick [deg]")
    pallet_origin_m: Vector3 = Field(description="the pallet's corner on its top surface [m]")
    box_m: Vector3 = Field(description="box sides along the gripper's x, y, z as it holds the box [m] (on the pallet turned by the place yaw)")
    box_mass_kg: float = Field(description="the pattern's box mass [kg] (payload_kg may override it)")
    rows: int
    columns: int
    layers: int
    approach_height_m: float = Field(description="lift above the pick and each place [m]")
    grip_dwell_s: float = Field(description="gripper closing [s]")
    release_dwell_s: float = Field(description="gripper opening [s]")
    yaw_deg: list[float] = Field(description="gripper yaw at each place, in place order [deg]")
    n_boxes: int = Field(description="rows x columns x layers")
    source: str = Field(description="the file it was read from ('' when sent as a JSON object)")


class CycleMove(_Answer):
    """One leg of one box."""

    box: Annotated[list[int], Field(min_length=3, max_length=3)] = Field(description="(row, column, layer), 0-based")
    leg: Literal["lift", "travel", "lower", "retreat", "return", "approach"]
    planner: Literal["cartesian", "ptp"] = Field(description="cartesian: straight line (toppra); ptp: Ruckig point to point")
    loaded: bool = Field(description="the box is carried")
    start_s: float = Field(description="start within the cycle [s]")
    duration_s: float = Field(description="time of the leg [s]")
    peak_residual_m: float | None = Field(description="largest A13 deflection after the leg [m] (null: not computed)")
    settle_s: float | None = Field(description="time after the leg until A13 stays within tolerance_m [s] (null: not computed)")


class CycleConfig(_Answer):
    """One configuration's pallet cycle."""

    config: Literal["A", "B", "C", "D"]
    payload_kg: float = Field(description="box mass carried [kg]")
    tolerance_m: float = Field(description="settling tolerance of A13 before the release [m]")
    n_boxes: int
    cycle_time_s: float = Field(description="time of the whole pallet, waits included [s]")
    cycle_time_without_waits_s: float = Field(description="the same without the settle waits [s]")
    cycles_per_hour: float = Field(description="boxes per hour with the settle waits")
    cycles_per_hour_without_waits: float = Field(description="boxes per hour releasing at once")
    mean_box_time_s: float = Field(description="[s]")
    mean_wait_s: float = Field(description="mean settle wait [s]")
    max_wait_s: float = Field(description="longest settle wait [s]")
    within_ratings: bool = Field(description="every motor within its ratings over the pallet")
    motors: dict[str, MotorRating] = Field(description="M1..M4 over the whole pallet against their ratings")
    settings: dict[str, Any] = Field(description="rate, modes, residual legs, IK and toppra grid, payload, elapsed time")
    wait_s: list[float] = Field(description="settle wait before each release [s], in place order")
    box_time_s: list[float] = Field(description="time of each box (legs, dwells, wait) [s]")
    moves: list[CycleMove] = Field(description="every leg of every box, in time order")


class CycleResult(_Answer):
    """A pallet cycle (``cmrobot cycle``'s report.json)."""

    kind: Literal["cycle"]
    pattern: CyclePattern
    payload_kg: float = Field(description="box mass carried [kg]")
    tolerance_m: float = Field(description="settling tolerance of A13 [m]")
    configs: dict[str, CycleConfig] = Field(description="each configuration's cycle")


class JobDocument(_Answer):
    """A job: its state, progress and (when done) its result."""

    id: str = Field(description="job id (16 hex digits)")
    kind: Literal["inertia", "dynamics", "cycle"]
    state: JobState = Field(description="queued -> running -> done, failed or cancelled")
    progress: float = Field(description="share of the work done, in [0, 1]")
    message: str | None = Field(description="why it failed or was cancelled")
    cancel_requested: bool = Field(description="a cancellation was asked for (a running job stops at its next block)")
    created_s: float = Field(description="submission time [s since the epoch]")
    updated_s: float = Field(description="last change [s since the epoch]")
    request: MapRequest | CycleRequest = Field(description="the request that made it")
    result: Annotated[InertiaMapResult | DynamicsMapResult | CycleResult, Field(discriminator="kind")] | None = Field(
        None, description="the map or the cycle (GET /v1/jobs/{id} of a done job only)")


class Health(BaseModel):
    """The answer of ``GET /v1/health``: the server is up (for a load balancer's or a
    container's health check)."""

    model_config = ConfigDict(extra="forbid")

    status: Literal["ok"] = Field(description="always 'ok': a server that answers is healthy")
    version: str = Field(description="the cmrobot package version the server runs")
    uptime_s: float = Field(ge=0.0, description="time since the answering worker process started serving [s]")
    jobs_running: int = Field(ge=0, description="map jobs running now, over every worker process (the shared job table)")
    jobs_queued: int = Field(ge=0, description="map jobs queued, waiting for their worker's job thread")
