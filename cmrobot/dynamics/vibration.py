"""Modes and residual vibration of a configuration at a pose (the paper's Sections IV, VI).

The default excitation is the paper's: a -50 N force along world Z at the end point A13.
The paper does not give its duration or shape; the default here is a rectangular pulse
of 10 ms (an impulse of 0.5 N s), and a half-sine, a release from the static deflection
and an arbitrary sampled series are available. Residual vibration is measured after the
load ends. Damping is Rayleigh, C = alpha M + beta K; the default gives 2 % at 5 Hz and at
60 Hz (the same coefficients for every configuration, as the paper reuses D's fit).
"""

from __future__ import annotations

import math
import numbers
import threading
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from cmrobot import fem
from cmrobot.bridge.beam_model import BeamModel, build_beam_model
from cmrobot.errors import InputError, MechanismError, ModelError, translate_fem_errors
from cmrobot.rigid.robot import Pose, Robot

__all__ = [
    "DEFAULT_DAMPING",
    "END_PARTICIPATION",
    "MAX_RECORD_S",
    "PULSE_IMPULSE_RTOL",
    "Excitation",
    "ModesResult",
    "VibrationResult",
    "arm_plane_normal",
    "beam_model_at",
    "first_mode_by_direction",
    "mode_kinds",
    "natural_frequencies",
    "simulate_vibration",
]

#: Longest record [s] :func:`simulate_vibration` extends to while the response has not
#: settled (unless told otherwise): 30 s is ~20 decay times of the slowest mode at the
#: default damping (2 % at ~10 Hz: 1/(zeta omega) = 0.8 s).
MAX_RECORD_S = 30.0
#: Each extension of the record is at least this factor longer than the last (so the
#: runs cost at most 1/(1 - 1/1.5) = 3 times the last one).
RECORD_GROWTH = 1.5

#: Rayleigh damping used unless given: 2 % at 5 Hz and 60 Hz.
DEFAULT_DAMPING = fem.RayleighDamping.from_ratios(5.0, 0.02, 60.0, 0.02)
EXCITATION_KINDS = ("rectangular", "half-sine", "release", "series")


@dataclass(frozen=True)
class Excitation:
    """A force at the end point A13.

    Attributes:
        kind: ``"rectangular"``, ``"half-sine"``, ``"release"`` (static deflection under
            ``force_n``, released at t = 0) or ``"series"`` (``series_t_s``, ``series_f_n``).
        force_n: Force amplitude [N], non-zero (the paper: -50 N).
        duration_s: Pulse duration [s] (rectangular, half-sine).
        direction: World axis of the force: ``"x"``, ``"y"`` or ``"z"``.
        series_t_s, series_f_n: Sampled force history [s], [N] for ``"series"``.
    """

    kind: str = "rectangular"
    force_n: float = -50.0
    duration_s: float = 0.01
    direction: str = "z"
    series_t_s: tuple = ()
    series_f_n: tuple = ()

    def __post_init__(self) -> None:
        if self.kind not in EXCITATION_KINDS:
            raise InputError(f"excitation kind {self.kind!r} must be one of {', '.join(EXCITATION_KINDS)}")
        if self.direction not in ("x", "y", "z"):
            raise InputError(f"excitation direction {self.direction!r} must be x, y or z")
        if not np.isfinite(self.force_n):
            raise InputError(f"excitation force_n = {self.force_n!r} N must be finite")
        if self.kind != "series" and self.force_n == 0:
            raise InputError(f"excitation force_n = {self.force_n!r} N excites nothing: a residual vibration needs a non-zero "
                             "force (the paper's: -50 N)")
        if self.kind == "series" and self.series_f_n and not np.any(np.asarray(self.series_f_n, float)):
            raise InputError("the excitation's force series is zero at every sample: it excites nothing; give a non-zero force")
        if self.kind in ("rectangular", "half-sine") and not (np.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputError(f"pulse duration_s = {self.duration_s!r} s must be finite and > 0")

    def loads(self, node: int) -> tuple[list, fem.StaticRelease | None]:
        """fem loads and/or static release for the end node ``node``."""
        dof = "u" + self.direction
        if self.kind == "release":
            return [], fem.StaticRelease(node=node, dof=dof, force_n=self.force_n)
        if self.kind == "rectangular":
            history = fem.RectangularPulse(self.force_n, self.duration_s)
        elif self.kind == "half-sine":
            history = fem.HalfSinePulse(self.force_n, self.duration_s)
        else:
            history = fem.SampledHistory(np.asarray(self.series_t_s, float), np.asarray(self.series_f_n, float))
        return [fem.NodalLoad(history, node, dof)], None

    def to_dict(self) -> dict:
        """JSON-ready description (N, s)."""
        doc = {"kind": self.kind, "force_n": self.force_n, "direction": self.direction, "node": "A13"}
        if self.kind in ("rectangular", "half-sine"):
            doc["duration_s"] = self.duration_s
        return doc


#: A mode counts as moving the end point when its share of the end point's static
#: flexibility (trace of the 3 x 3 translational block) is at least this.
END_PARTICIPATION = 1e-9


def arm_plane_normal(theta1_rad: float) -> np.ndarray:
    """Unit normal of the arm plane (world x at theta1 = 0, turned by the base yaw)."""
    return np.array([np.cos(theta1_rad), np.sin(theta1_rad), 0.0])


#: What a mode does at the end point (:func:`mode_kinds`).
MODE_KINDS = ("lateral", "in-plane", "local")


def mode_kinds(end_shapes: np.ndarray, eigenvalues_rad2_s2: np.ndarray, theta1_rad: float) -> list[str]:
    """Each mode's kind, told by the direction the end point moves in it (not by order).

    A mode is ``"lateral"`` when the end point's translation is mostly along the arm plane's
    normal (|d . n| > 1/sqrt(2)), ``"in-plane"`` otherwise; ``"local"`` when the end point
    barely moves (a share of its static flexibility below :data:`END_PARTICIPATION`, e.g. a
    rod's local mode).

    Args:
        end_shapes: Translation of the end point in each mass-normalised mode, (3, n) [m per sqrt(kg) m].
        eigenvalues_rad2_s2: omega^2 of each mode, ascending [rad^2/s^2].
        theta1_rad: Base yaw [rad].

    Returns:
        One of :data:`MODE_KINDS` per mode.
    """
    lam = np.asarray(eigenvalues_rad2_s2, float)
    motion = np.linalg.norm(end_shapes, axis=0)
    share = motion**2 / np.where(lam > 0, lam, np.inf)
    moves = share >= END_PARTICIPATION * share.sum()
    along_normal = np.abs(arm_plane_normal(theta1_rad) @ end_shapes) > motion / np.sqrt(2.0)
    return ["local" if not m else ("lateral" if a else "in-plane") for m, a in zip(moves, along_normal)]


def first_mode_by_direction(end_shapes: np.ndarray, eigenvalues_rad2_s2: np.ndarray, theta1_rad: float) -> dict:
    """Index of the lowest lateral and of the lowest in-plane mode of :func:`mode_kinds`
    (local modes, in which the end point barely moves, are neither).

    Returns:
        ``{"lateral": index or None, "in_plane": index or None}``.
    """
    kinds = mode_kinds(end_shapes, eigenvalues_rad2_s2, theta1_rad)
    return {key: kinds.index(kind) if kind in kinds else None for key, kind in (("lateral", "lateral"), ("in_plane", "in-plane"))}


@dataclass(frozen=True)
class ModesResult:
    """Natural frequencies of the beam model at a pose.

    Attributes:
        config: Configuration name.
        frequencies_hz: Lowest natural frequencies [Hz].
        end_direction: Unit direction of the end point's motion in each mode (world), (n, 3).
        n_elements: Beam elements in the model.
        beam: The beam model (its ``factors`` and ``options`` hold the section factors,
            formulation, element counts and joint stiffness it was built with).
        modal: The fem modal result.
        params: The robot's parameters (SI, deg) the model was built from.
    """

    config: str
    frequencies_hz: np.ndarray
    end_direction: np.ndarray
    n_elements: int
    beam: BeamModel = field(repr=False)
    modal: object = field(repr=False)
    params: dict = field(default_factory=dict, repr=False)

    def first_in_plane_hz(self) -> float:
        """Lowest frequency whose end-point motion lies mostly in the arm plane [Hz] (NaN if none)."""
        return self._first("in-plane")

    def first_lateral_hz(self) -> float:
        """Lowest frequency whose end-point motion is mostly along the arm plane's normal [Hz] (NaN if none)."""
        return self._first("lateral")

    def kinds(self) -> list[str]:
        """Each mode's kind at A13 (:func:`mode_kinds`): ``"lateral"``, ``"in-plane"`` or ``"local"``."""
        end = self.modal.modes_full[6 * self.beam.end_node : 6 * self.beam.end_node + 3, : self.frequencies_hz.size]
        return mode_kinds(end, self.modal.eigenvalues_rad2_s2[: self.frequencies_hz.size], self.beam.pose.theta_rad[0])

    def _first(self, kind: str) -> float:
        kinds = self.kinds()
        return float(self.frequencies_hz[kinds.index(kind)]) if kind in kinds else float("nan")

    def to_dict(self) -> dict:
        """JSON-ready dict: ``first_in_plane_hz`` / ``first_lateral_hz`` None (JSON null) when
        none of the modes computed is of that kind (JSON has no NaN)."""
        first = {key: (None if math.isnan(value) else value)
                 for key, value in (("first_in_plane_hz", self.first_in_plane_hz()), ("first_lateral_hz", self.first_lateral_hz()))}
        return {"config": self.config, "frequencies_hz": self.frequencies_hz.tolist(),
                "end_direction": self.end_direction.round(6).tolist(), "mode_kinds": self.kinds(),
                **first, "n_elements": self.n_elements}


def _require_beam_model(robot: Robot) -> None:
    if not robot.params:
        raise ModelError(f"robot {robot.config!r} carries no beam model (no material, sections or <beam> declaration: "
                         "a plain URDF); modes and vibration need a CM configuration, cmrobot.load(config, **params)")


@translate_fem_errors
def beam_model_at(robot: Robot, pose: Pose, *, factors=None, elements=None, locked: bool = False, formulation: str = "timoshenko",
                  reducer_stiffness_nm_per_rad: float | None = None) -> BeamModel:
    """The beam model used by :func:`natural_frequencies` and :func:`simulate_vibration`:
    actuated joints held by a torsional spring of ``reducer_stiffness_nm_per_rad`` [N m/rad]
    (None: the robot's parameter of that name) unless ``locked``."""
    _require_beam_model(robot)
    if locked:
        stiffness = None
    elif reducer_stiffness_nm_per_rad is None:
        stiffness = robot.params["reducer_stiffness_nm_per_rad"]
    else:
        stiffness = float(reducer_stiffness_nm_per_rad)
        if not (np.isfinite(stiffness) and stiffness > 0):
            raise InputError(f"reducer_stiffness_nm_per_rad = {reducer_stiffness_nm_per_rad!r} N m/rad must be finite and > 0")
    return build_beam_model(robot, pose, elements=elements, factors=factors, formulation=formulation,
                            reducer_stiffness_nm_per_rad=stiffness)


#: Per robot, the beam model built once at the workspace centre and its assembler, keyed
#: by the options that shape it (see :func:`natural_frequencies`).
_BEAMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_BEAMS_LOCK = threading.Lock()

#: A pose's beam model is a mechanism when its lowest eigenvalue is below this times
#: trace(K) / trace(M) (the scale of its eigenvalues): far below any structural mode.
MECHANISM_RTOL = 1e-10


def _beam_engine(robot: Robot, key: tuple, build) -> tuple[BeamModel, fem.FrameAssembler]:
    """The beam model of ``robot`` at the centre of its workspace (fully checked once:
    symmetry, K >= 0 without mechanism, M > 0) and its re-assembler, cached per robot and
    options. Every pose is then the same model turned with the bodies that carry it."""
    with _BEAMS_LOCK:
        entry = _BEAMS.setdefault(robot, {}).get(key)
    if entry is None:
        ws = robot.workspace
        centre = np.array([0.0, 0.5 * (ws.host_lower_rad[1] + ws.host_upper_rad[1]),
                           0.5 * (ws.host_lower_rad[2] + ws.host_upper_rad[2]), 0.0])
        beam = build(robot, robot.solve(centre, host=True))  # a solve leaves nothing behind in the robot
        beam.frame.assemble()  # the full check, once
        entry = (beam, fem.FrameAssembler(beam.frame))
        with _BEAMS_LOCK:
            _BEAMS[robot][key] = entry
    return entry


@translate_fem_errors
def natural_frequencies(robot: Robot, pose: Pose, *, n_modes: int = 10, factors: Mapping[str, float] | None = None,
                        elements: Mapping[str, int] | None = None, locked: bool = False, formulation: str = "timoshenko") -> ModesResult:
    """Lowest ``n_modes`` natural frequencies [Hz] of the beam model at ``pose``.

    The beam model is built and fully checked once per robot and options (at the centre of
    the workspace) and turned to each pose with the bodies that carry it (element matrices
    re-used, the same numbers as a model built at the pose to 1e-12); at each pose the
    stiffness is factorised and its lowest eigenvalue compared with ``MECHANISM_RTOL``
    trace(K)/trace(M), so a pose where the frame is a mechanism still raises.

    Args:
        locked: Actuated joints rigid; default: the motor + reducer torsional stiffness
            ``reducer_stiffness_nm_per_rad`` of the parameters.

    Raises:
        MechanismError: the beam model is a mechanism at this pose.
    """
    _require_beam_model(robot)
    key = (locked, tuple(sorted((factors or {}).items())), tuple(sorted((elements or {}).items())), formulation)
    base, assembler = _beam_engine(robot, key, lambda r, p: beam_model_at(r, p, factors=factors, elements=elements,
                                                                           locked=locked, formulation=formulation))
    geometry = base.geometry_at(pose.q, robot.model.createData())
    system = assembler.assemble(geometry)
    modal = fem.modal_analysis(system, n_modes)
    scale = float(system.stiffness.diagonal().sum() / system.mass.diagonal().sum())
    if not modal.eigenvalues_rad2_s2[0] > MECHANISM_RTOL * scale:
        system.check()  # names the free node or hinge
        raise MechanismError(f"the beam model of configuration {robot.config} is a mechanism at this pose")
    beam = base.at(pose)
    end = modal.modes_full[6 * beam.end_node : 6 * beam.end_node + 3, :]
    norms = np.linalg.norm(end, axis=0)
    direction = (end / np.where(norms > 0, norms, 1.0)).T
    return ModesResult(robot.config, np.asarray(modal.frequencies_hz), direction, beam.n_elements, beam, modal, dict(robot.params))


def _match_mode(metric, modal, node: int, component: int, band: float = 0.05):
    """The mode a residual vibration matches: among the modes within ``band`` (relative)
    of its dominant frequency, the one that moves the end point most along the measured
    direction (two modes of nearly equal frequency but different directions are told
    apart); the closest frequency when none is that near."""
    freqs = np.asarray(modal.frequencies_hz)
    f = metric.dominant_frequency_hz
    if not np.isfinite(f) or f <= 0:
        return metric
    near = np.flatnonzero(np.abs(freqs - f) <= band * f)
    if near.size == 0:
        near = np.array([int(np.argmin(np.abs(freqs - f)))])
    motion = np.abs(modal.modes_full[6 * node + component, near])
    k = int(near[np.argmax(motion)])
    return replace(metric, matched_mode=k, matched_mode_frequency_hz=float(freqs[k]))


#: An axis whose largest displacement is below this fraction of the largest axis's does not
#: move: what it holds is the round-off of the solve (e.g. world x at theta1 = 0, zero by the
#: arm plane's symmetry, computes as ~1e-17 of z). Double precision times the conditioning of
#: the beam model (K's condition number ~1e6-1e8 here) is ~1e-8 at worst; real motion of a
#: loaded axis is orders above it.
ROUND_OFF_RATIO = 1e-7


def _above_round_off(displacement: np.ndarray) -> list[np.ndarray]:
    """The histories (columns) to take metrics of, an axis at round-off level replaced by
    zeros (metrics then say no motion: amplitude 0, settled, no period) instead of the
    period and decay of noise; the stored histories are left as computed."""
    peak = np.abs(displacement).max(axis=0)
    floor = ROUND_OFF_RATIO * float(peak.max())
    return [np.zeros_like(displacement[:, k]) if peak[k] <= floor else displacement[:, k] for k in range(displacement.shape[1])]


@dataclass(frozen=True)
class VibrationResult:
    """Residual vibration of the end point A13.

    Attributes:
        config: Configuration name.
        host_theta_deg: The pose, host angles [deg].
        t_s: Sample times [s].
        x_m, y_m, z_m: Displacement of A13 along world x, y and z [m].
        metrics: ``{"x": fem.ResidualVibration, "y": ..., "z": ...}`` over the window after the load.
        frequencies_hz: Lowest natural frequencies [Hz].
        excitation: The load.
        damping: Rayleigh coefficients (alpha [1/s], beta [s]).
        factors: Section scale factors.
        n_elements: Beam elements.
        method: Time integration used.
        reducer_stiffness_nm_per_rad: Torsional stiffness of the actuated joints [N m/rad]
            (None: locked).
        dt_s: Time step [s].
        t_end_s: Simulated time [s]: the record's length (longer than asked when it was
            extended until the response settled).
        threshold_ratio: Attenuation threshold, a fraction of the maximum amplitude (used
            unless ``settle_tolerance_m`` is given).
        formulation: Beam element formulation.
        params: The robot's parameters (SI, deg) the model was built from.
        settle_tolerance_m: Absolute attenuation threshold [m], or None (relative).
        requested_t_end_s: The record asked for [s].
        extend_record: The record was allowed to grow until every axis settled.
        max_record_s: Longest record allowed [s].
    """

    config: str
    host_theta_deg: list
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    metrics: dict
    frequencies_hz: np.ndarray
    excitation: Excitation
    damping: fem.RayleighDamping
    factors: dict
    n_elements: int
    method: str
    reducer_stiffness_nm_per_rad: float | None
    dt_s: float
    t_end_s: float
    threshold_ratio: float
    formulation: str
    params: dict = field(repr=False)
    settle_tolerance_m: float | None = None
    requested_t_end_s: float | None = None
    extend_record: bool = False
    max_record_s: float | None = None

    @property
    def settled(self) -> bool:
        """Every axis settled within the record (:func:`fem.settling_time`'s rule)."""
        return all(m.settled for m in self.metrics.values())

    @property
    def locked(self) -> bool:
        """The actuated joints were rigid (no reducer springs)."""
        return self.reducer_stiffness_nm_per_rad is None

    def settling_dict(self) -> dict:
        """JSON-ready: how the settling times were decided (tolerance, record, the rule)."""
        return {"threshold_ratio": self.threshold_ratio, "settle_tolerance_m": self.settle_tolerance_m,
                "extend_record": self.extend_record, "max_record_s": self.max_record_s,
                "min_periods_after": float(self.metrics["z"].min_periods_after),
                "rule": "settled at the time after which |x| stays within the tolerance for the rest of the record, if "
                        "the record runs min_periods_after dominant periods past it; else not settled within the record "
                        "(see residual_amplitude_m over the record's last period, and record_s)"}

    def metrics_dict(self) -> dict:
        """JSON-ready metrics per direction (SI). Modes are numbered from 1 (lowest = 1), as
        everywhere a user reads them: ``matched_mode`` is that number."""
        out = {}
        for axis, m in self.metrics.items():
            doc = {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in m.__dict__.items()}
            if doc.get("matched_mode") is not None:
                doc["matched_mode"] = int(doc["matched_mode"]) + 1
            out[axis] = doc
        return out


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and bool(np.isfinite(value))


def _check_record(t_end_s, dt_s, extend_record, max_record_s, settle_tolerance_m, threshold_ratio) -> tuple[float, float | None]:
    """Validate the record options up front: (longest record [s], absolute tolerance [m] or None)."""
    for name, value in (("t_end_s", t_end_s), ("dt_s", dt_s)):
        if not (_is_number(value) and value > 0):
            raise InputError(f"{name} = {value!r} s must be a finite number > 0")
    if not isinstance(extend_record, (bool, np.bool_)):
        raise InputError(f"extend_record = {extend_record!r} must be True or False")
    if not (_is_number(threshold_ratio) and 0 < threshold_ratio < 1):
        raise InputError(f"threshold_ratio = {threshold_ratio!r} must be a number in (0, 1) (a fraction of the maximum amplitude)")
    tolerance = None
    if settle_tolerance_m is not None:
        if not (_is_number(settle_tolerance_m) and settle_tolerance_m > 0):
            raise InputError(f"settle_tolerance_m = {settle_tolerance_m!r} m must be a finite number > 0 (e.g. 1e-4 for 0.1 mm)")
        tolerance = float(settle_tolerance_m)
    longest = float(t_end_s)
    if extend_record:
        if not (_is_number(max_record_s) and max_record_s > 0):
            raise InputError(f"max_record_s = {max_record_s!r} s must be a finite number > 0")
        longest = max(float(max_record_s), float(t_end_s))
    steps = longest / float(dt_s)
    if steps > fem.transient.MAX_STEPS:
        which = f"max_record_s = {longest:g} s" if extend_record else f"t_end_s = {t_end_s:g} s"
        raise InputError(f"{which} at dt_s = {dt_s:g} s is {steps:.3g} time steps; at most {fem.transient.MAX_STEPS:,} are "
                         "allowed: increase dt_s or shorten the record (max_record_s, or extend_record=False)")
    return longest, tolerance


#: Largest relative difference allowed between the impulse the solvers see (the trapezoid of
#: the load's samples at the time steps: they integrate its piecewise-linear interpolation) and
#: the load's own impulse. A pulse short against the periods excites an amplitude in
#: proportion to its impulse, so this is the amplitude error the sampling may add: a
#: rectangular pulse of whole steps is exact (fem.loads' jump convention), a half-sine of n
#: steps is (pi/2n) cot(pi/2n) - 1 ~ -pi^2/(12 n^2) low (n >= 30 passes), and a pulse
#: shorter than one step is seen as amplitude x dt/2 whatever its duration.
PULSE_IMPULSE_RTOL = 1e-3


def _trapezoid(f: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal integral of samples ``f`` at times ``t`` (numpy >= 1.24 has no np.trapezoid)."""
    return float(0.5 * np.sum((f[1:] + f[:-1]) * np.diff(t)))


def _exact_impulse(excitation: Excitation) -> tuple[float, float]:
    """The excitation's impulse [N s] and the integral of its magnitude [N s] (the scale)."""
    if excitation.kind == "rectangular":
        impulse = excitation.force_n * excitation.duration_s
        return impulse, abs(impulse)
    if excitation.kind == "half-sine":
        impulse = 2.0 / math.pi * excitation.force_n * excitation.duration_s
        return impulse, abs(impulse)
    t, f = np.asarray(excitation.series_t_s, float), np.asarray(excitation.series_f_n, float)
    return _trapezoid(f, t), _trapezoid(np.abs(f), t)


def _check_load_resolved(excitation: Excitation, dt_s: float, longest_s: float) -> None:
    """Refuse a load the time step does not resolve: its sampled impulse off its own by more
    than :data:`PULSE_IMPULSE_RTOL` (e.g. a pulse shorter than ``dt_s``, seen as
    amplitude x dt_s / 2 whatever its duration); and one that outlasts the longest record
    ``longest_s`` [s] (no residual after it to measure; its samples are then never taken)."""
    if excitation.kind == "release":
        return
    loads, _ = excitation.loads(0)
    history = loads[0].history
    if history.end_s >= longest_s:
        raise InputError(f"the {excitation.kind} load lasts until {history.end_s:g} s, not before the end of the longest record "
                         f"({longest_s:g} s): there is no residual vibration after it to measure; shorten the load or "
                         "lengthen the record (t_end_s, max_record_s)")
    t = np.arange(int(math.ceil(history.end_s / dt_s)) + 2, dtype=float) * dt_s
    seen = _trapezoid(history.sample(t, dt_s), t)
    impulse, scale = _exact_impulse(excitation)
    if scale > 0 and abs(seen - impulse) > PULSE_IMPULSE_RTOL * scale:
        if excitation.kind == "series":
            t_series, f_series = np.asarray(excitation.series_t_s, float), np.asarray(excitation.series_f_n, float)
            what = (f"the force series ({t_series.size} samples from {t_series[0]:g} to {t_series[-1]:g} s, "
                    f"{np.diff(t_series).min():g} s apart at least, {f_series[0]:g} N first and {f_series[-1]:g} N last)")
            fix = ("give its samples on the time steps (dt_s dividing their spacing) and let it start (after t = 0) and "
                   "end at zero force: outside its times it is zero, and a jump there is seen as a ramp over one step")
        else:
            what = f"a {excitation.kind} pulse of duration_s = {excitation.duration_s:g} s"
            fix = "use a time step that divides the pulse into whole steps (dt_s = duration_s / n; a half-sine needs n >= 30), or a longer pulse"
        raise InputError(f"{what} at dt_s = {dt_s:g} s: the solver sees the load through its samples at the time steps, "
                         f"an impulse of {seen:.6g} N s instead of {impulse:.6g} N s (off by {100 * abs(seen - impulse) / scale:.3g} % "
                         f"of it, more than {100 * PULSE_IMPULSE_RTOL:g} %); {fix}")


def _next_record_s(metrics: dict, t_end: float, longest: float) -> float:
    """The next record length: long enough, by each unsettled axis's own decay (its damping
    ratio and period from the record so far), for it to fall to the tolerance and run the
    required periods past it; at least RECORD_GROWTH times the last; at most ``longest``."""
    need = RECORD_GROWTH * t_end
    for m in metrics.values():
        if m.settled:
            continue
        period, zeta = m.dominant_period_s, m.damping_ratio
        if np.isfinite(period) and np.isfinite(zeta) and zeta > 0 and m.residual_amplitude_m > m.threshold_m:
            decay_s = np.log(m.residual_amplitude_m / m.threshold_m) * period / (2 * np.pi * zeta)
            need = max(need, 1.2 * (t_end + decay_s + (m.min_periods_after + 1) * period))
        else:
            need = max(need, 2.0 * t_end)
    return min(longest, need)


@translate_fem_errors
def simulate_vibration(
    robot: Robot,
    pose: Pose,
    *,
    excitation: Excitation | None = None,
    damping: fem.RayleighDamping | None = None,
    dt_s: float = 1e-4,
    t_end_s: float = 2.0,
    factors: Mapping[str, float] | None = None,
    elements: Mapping[str, int] | None = None,
    locked: bool = False,
    method: str = "modal-exact",
    formulation: str = "timoshenko",
    threshold_ratio: float = 0.05,
    reducer_stiffness_nm_per_rad: float | None = None,
    settle_tolerance_m: float | None = None,
    extend_record: bool = True,
    max_record_s: float = MAX_RECORD_S,
) -> VibrationResult:
    """Response of A13 (world x, y, z) to ``excitation`` and its residual-vibration metrics.

    The record starts at ``t_end_s`` and, with ``extend_record`` (the default), is run again
    longer until every axis has settled by :func:`fem.settling_time`'s rule (|x| within
    the tolerance for the rest of the record, which runs two dominant periods past the
    settling instant), up to ``max_record_s``; an axis still unsettled there is reported
    "not settled within the record" (``settled=False``, with the record's end and its
    residual amplitude). Each run is at least 1.5 times the last, sized by the unsettled
    axes' own decay, so the runs cost at most ~3 times the last one; the step count of the
    longest record is checked before the first run.

    Args:
        dt_s: Time step [s]; t_end_s: simulated time [s] (the first record).
        method: ``"modal-exact"`` (default: exact for Rayleigh damping), ``"modal-newmark"``
            or ``"newmark"`` (full system, one factorisation).
        threshold_ratio: Attenuation threshold relative to the maximum amplitude.
        reducer_stiffness_nm_per_rad: Torsional stiffness of the actuated joints [N m/rad]
            (None: the robot's parameter ``reducer_stiffness_nm_per_rad``; ignored if ``locked``).
        settle_tolerance_m: Absolute attenuation threshold [m] (e.g. 1e-4 = 0.1 mm) instead
            of the relative ``threshold_ratio``.
        extend_record: Extend the record until the response settles (False: exactly ``t_end_s``).
        max_record_s: Longest record [s] when extending (default :data:`MAX_RECORD_S`).

    Raises:
        InputError: a time step, record length, tolerance or cap that is not a finite
            number > 0, a longest record of more than ``fem.transient.MAX_STEPS`` steps, or a
            load the time step does not resolve (its sampled impulse more than
            :data:`PULSE_IMPULSE_RTOL` off its own: e.g. a pulse shorter than ``dt_s``).
    """
    longest, tolerance = _check_record(t_end_s, dt_s, extend_record, max_record_s, settle_tolerance_m, threshold_ratio)
    excitation = excitation or Excitation()
    _check_load_resolved(excitation, float(dt_s), longest)
    damping = DEFAULT_DAMPING if damping is None else damping
    beam = beam_model_at(robot, pose, factors=factors, elements=elements, locked=locked, formulation=formulation,
                         reducer_stiffness_nm_per_rad=reducer_stiffness_nm_per_rad)
    system = beam.frame.assemble()
    loads, release = excitation.loads(beam.end_node)
    modal = fem.modal_analysis(system) if method.startswith("modal") else None
    axes = ("x", "y", "z")
    t_end = float(t_end_s)
    while True:
        result = fem.simulate(system, duration_s=t_end, dt_s=dt_s, outputs=[(beam.end_node, "u" + a) for a in axes],
                              loads=loads, release=release, damping=damping, method=method, modal=modal)
        start = result.load_end_s
        metrics = {axis: fem.residual_vibration(result.t_s, history, start_s=start, threshold_ratio=threshold_ratio,
                                                threshold_m=tolerance, modal=modal)
                   for axis, history in zip(axes, _above_round_off(result.displacement))}
        if not extend_record or t_end >= longest or all(m.settled for m in metrics.values()):
            break
        t_end = min(longest, math.ceil(_next_record_s(metrics, t_end, longest) / dt_s - 1e-9) * float(dt_s))  # whole steps
    if modal is not None:
        metrics = {axis: _match_mode(m, modal, beam.end_node, k) for k, (axis, m) in enumerate(metrics.items())}
    freqs = np.asarray(modal.frequencies_hz[:10]) if modal is not None else np.asarray(fem.modal_analysis(system, 10).frequencies_hz)
    x, y, z = (result.displacement[:, k].copy() for k in range(3))
    return VibrationResult(robot.config, np.degrees(pose.host_theta_rad).tolist(), result.t_s, x, y, z, metrics, freqs, excitation,
                           damping, dict(beam.factors), beam.n_elements, method, beam.options["reducer_stiffness_nm_per_rad"],
                           float(dt_s), float(t_end), float(threshold_ratio), formulation, dict(robot.params),
                           settle_tolerance_m=tolerance, requested_t_end_s=float(t_end_s), extend_record=bool(extend_record),
                           max_record_s=longest if extend_record else None)
