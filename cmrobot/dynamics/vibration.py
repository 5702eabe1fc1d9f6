"""Modes and residual vibration of a configuration at a pose (the paper's Sections IV, VI).

The default excitation is the paper's: a -50 N force along world Z at the end point A13.
The paper does not give its duration or shape; the default here is a rectangular pulse
of 10 ms (an impulse of 0.5 N s), and a half-sine, a release from the static deflection
and an arbitrary sampled series are available. Residual vibration is measured after the
load ends. Damping is Rayleigh, C = alpha M + beta K; the default gives 2 % at 5 Hz and at
60 Hz (the same coefficients for every configuration, as the paper reuses D's fit).
"""

from __future__ import annotations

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
    "Excitation",
    "ModesResult",
    "VibrationResult",
    "arm_plane_normal",
    "beam_model_at",
    "first_mode_by_direction",
    "natural_frequencies",
    "simulate_vibration",
]

#: Rayleigh damping used unless given: 2 % at 5 Hz and 60 Hz.
DEFAULT_DAMPING = fem.RayleighDamping.from_ratios(5.0, 0.02, 60.0, 0.02)
EXCITATION_KINDS = ("rectangular", "half-sine", "release", "series")


@dataclass(frozen=True)
class Excitation:
    """A force at the end point A13.

    Attributes:
        kind: ``"rectangular"``, ``"half-sine"``, ``"release"`` (static deflection under
            ``force_n``, released at t = 0) or ``"series"`` (``series_t_s``, ``series_f_n``).
        force_n: Force amplitude [N] (the paper: -50 N).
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


def first_mode_by_direction(end_shapes: np.ndarray, eigenvalues_rad2_s2: np.ndarray, theta1_rad: float) -> dict:
    """Index of the lowest lateral and of the lowest in-plane mode, told apart by the
    direction the end point moves (not by their order).

    A mode is lateral when the end point's translation is mostly along the arm plane's
    normal (|d . n| > 1/sqrt(2)), in-plane otherwise; modes in which the end point barely
    moves (a share of its static flexibility below :data:`END_PARTICIPATION`, e.g. a rod's
    local mode) are neither.

    Args:
        end_shapes: Translation of the end point in each mass-normalised mode, (3, n) [m per sqrt(kg) m].
        eigenvalues_rad2_s2: omega^2 of each mode, ascending [rad^2/s^2].
        theta1_rad: Base yaw [rad].

    Returns:
        ``{"lateral": index or None, "in_plane": index or None}``.
    """
    lam = np.asarray(eigenvalues_rad2_s2, float)
    motion = np.linalg.norm(end_shapes, axis=0)
    share = motion**2 / np.where(lam > 0, lam, np.inf)
    moves = share >= END_PARTICIPATION * share.sum()
    along_normal = np.abs(arm_plane_normal(theta1_rad) @ end_shapes) > motion / np.sqrt(2.0)
    out = {}
    for kind, mask in (("lateral", moves & along_normal), ("in_plane", moves & ~along_normal)):
        out[kind] = int(np.argmax(mask)) if mask.any() else None
    return out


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
        return self._first("in_plane")

    def first_lateral_hz(self) -> float:
        """Lowest frequency whose end-point motion is mostly along the arm plane's normal [Hz] (NaN if none)."""
        return self._first("lateral")

    def _first(self, kind: str) -> float:
        end = self.modal.modes_full[6 * self.beam.end_node : 6 * self.beam.end_node + 3, : self.frequencies_hz.size]
        k = first_mode_by_direction(end, self.modal.eigenvalues_rad2_s2[: self.frequencies_hz.size], self.beam.pose.theta_rad[0])[kind]
        return float(self.frequencies_hz[k]) if k is not None else float("nan")

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {"config": self.config, "frequencies_hz": self.frequencies_hz.tolist(),
                "end_direction": self.end_direction.round(6).tolist(), "first_in_plane_hz": self.first_in_plane_hz(),
                "first_lateral_hz": self.first_lateral_hz(), "n_elements": self.n_elements}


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
                            joint_stiffness_nm_per_rad=stiffness)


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
def natural_frequencies(robot: Robot, pose: Pose, n_modes: int = 10, *, factors: Mapping[str, float] | None = None,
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
        t_end_s: Simulated time [s].
        threshold_ratio: Attenuation threshold, a fraction of the maximum amplitude.
        formulation: Beam element formulation.
        params: The robot's parameters (SI, deg) the model was built from.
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

    @property
    def locked(self) -> bool:
        """The actuated joints were rigid (no reducer springs)."""
        return self.reducer_stiffness_nm_per_rad is None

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
) -> VibrationResult:
    """Response of A13 (world x, y, z) to ``excitation`` and its residual-vibration metrics.

    Args:
        dt_s: Time step [s]; t_end_s: simulated time [s].
        method: ``"modal-exact"`` (default: exact for Rayleigh damping), ``"modal-newmark"``
            or ``"newmark"`` (full system, one factorisation).
        threshold_ratio: Attenuation threshold relative to the maximum amplitude.
        reducer_stiffness_nm_per_rad: Torsional stiffness of the actuated joints [N m/rad]
            (None: the robot's parameter ``reducer_stiffness_nm_per_rad``; ignored if ``locked``).
    """
    excitation = excitation or Excitation()
    damping = DEFAULT_DAMPING if damping is None else damping
    beam = beam_model_at(robot, pose, factors=factors, elements=elements, locked=locked, formulation=formulation,
                         reducer_stiffness_nm_per_rad=reducer_stiffness_nm_per_rad)
    system = beam.frame.assemble()
    loads, release = excitation.loads(beam.end_node)
    modal = fem.modal_analysis(system) if method.startswith("modal") else None
    axes = ("x", "y", "z")
    result = fem.simulate(system, duration_s=t_end_s, dt_s=dt_s, outputs=[(beam.end_node, "u" + a) for a in axes],
                          loads=loads, release=release, damping=damping, method=method, modal=modal)
    start = result.load_end_s
    metrics = {axis: fem.residual_vibration(result.t_s, history, start_s=start, threshold_ratio=threshold_ratio, modal=modal)
               for axis, history in zip(axes, _above_round_off(result.displacement))}
    if modal is not None:
        metrics = {axis: _match_mode(m, modal, beam.end_node, k) for k, (axis, m) in enumerate(metrics.items())}
    freqs = np.asarray(modal.frequencies_hz[:10]) if modal is not None else np.asarray(fem.modal_analysis(system, 10).frequencies_hz)
    x, y, z = (result.displacement[:, k].copy() for k in range(3))
    return VibrationResult(robot.config, np.degrees(pose.host_theta_rad).tolist(), result.t_s, x, y, z, metrics, freqs, excitation,
                           damping, dict(beam.factors), beam.n_elements, method, beam.options["joint_stiffness_nm_per_rad"],
                           float(dt_s), float(t_end_s), float(threshold_ratio), formulation, dict(robot.params))
