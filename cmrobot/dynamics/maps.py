"""Dynamics maps: natural frequencies, end-point compliance and residual vibration over the workspace.

For every node of a host-angle grid (the same end-effector poses in every configuration,
as :func:`cmrobot.inertia.maps.inertia_map`; nodes outside the workspace masked) the beam
model of the closed pose gives

* the first **lateral** and the first **in-plane** natural frequency [Hz], told apart by
  the direction A13 moves in the mode (:func:`~cmrobot.dynamics.vibration.first_mode_by_direction`),
  not by their order;
* the static **compliance** of A13 along world Y and Z [m/N] (``K^-1`` at A13);
* the **residual vibration** of the standard excitation (a rectangular pulse at A13, by
  default -50 N for 10 ms along Z, Rayleigh damping :data:`DEFAULT_DAMPING`): max |Y| and
  max |Z| [m] after the pulse, the dominant period [s] and the attenuation time [s] of
  the excitation direction, from the exact modal solution of the pulse on the lowest
  ``n_modes`` modes (:func:`cmrobot.fem.rectangular_pulse_response`: each mode's state at
  the end of the pulse, then its free decay, evaluated analytically -- the attenuation
  time is measured on the analytic response over as long a window as it needs, ended
  where the envelope falls below the threshold: :func:`cmrobot.fem.settling_time`'s rule
  on an unbounded record, so it always settles), with a rigorous bound on the peaks'
  truncation error (``truncation_y_m``, ``truncation_z_m``). The threshold is
  ``threshold_ratio`` x the peak, or an absolute ``settle_tolerance_m``.

Speed: per configuration the beam model is built once at a reference pose and every
entity kept in its rigid body's frame (:meth:`BeamModel.geometry_at`); each pose only
re-places it and re-assembles it (:class:`cmrobot.fem.FrameAssembler`: cached element
matrices, fixed patterns), factorises K once (static compliance and the eigen-solver share
it), computes the lowest modes by subspace iteration warm-started along the grid row from the
Ritz blocks of the row's last four nodes, extrapolated (:func:`fem.extrapolated_guess`: a
cubic; from fewer at the row's second to fourth node, from the last block alone after a
mechanism pose; cold -- a fixed pseudo-random start -- at each row's first node, so the numbers
do not depend on the blocks; every eigenvalue within :data:`EIGEN_RTOL` of the exact one) and
evaluates the closed-form response -- the peak and attenuation searches of a grid row's poses at
once (:func:`fem.pulse_metrics`), after the row's modes. Nothing is time-stepped. The section
solutions behind the beam model come from the disk cache of :mod:`fem.section_solver` after the
first run.

Mechanism check: the full check (:meth:`fem.AssembledSystem.check`: symmetry, K >= 0,
M > 0) runs once per configuration at the reference pose. The mass matrix stays positive
definite at every pose (each element's and body's mass matrix is turned rigidly, the
constraint map keeps full column rank), so the only property the pose can change is K's
nullity; each pose checks it, rigorously, by factorising K and comparing its lowest
eigenvalue with :data:`MECHANISM_RTOL` x trace(K)/trace(M). A mechanism pose is named in a
warning, NaN in the map and True in ``mechanism``; the sweep goes on.

Sweeps run in blocks of grid rows on a :class:`cmrobot.executors.Executor`; a worker
rebuilds its robot and beam model from plain data and keeps them in the process's robot
cache (:data:`cmrobot.rigid.cache.ROBOTS`). Every pose is closed from the
reference pose (:meth:`ClosureSolver.solve_near`: the tangent predictor, exact for
the ideal parallelograms, Newton where it is not), not from its neighbour in the sweep: the
model is sensitive to its geometry at ~1e4 x round-off (K^-1 of stubby members and stiff
springs), so a pose reached along another path would differ at 1e-12. The numbers are
therefore the same, bit for bit, whatever the executor or the blocks.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cmrobot import fem
from cmrobot.dynamics.vibration import DEFAULT_DAMPING, Excitation, beam_model_at, first_mode_by_direction
from cmrobot.errors import CMRobotError, InputError, MechanismWarning, translate_fem_errors
from cmrobot.executors import Executor, Session
from cmrobot.fem._threads import blas_threads
from cmrobot.inertia.maps import MapStats, map_stats
from cmrobot.rigid.cache import ROBOTS, robot_for, urdf_sha256
from cmrobot.rigid.robot import Robot
from cmrobot.rigid.workspace import WorkspaceGrid
from cmrobot.sweep import BlockStore, run_sweep

__all__ = [
    "DEFAULT_N_MODES",
    "MECHANISM_RTOL",
    "IN_MM",
    "QUANTITIES",
    "DynamicsComparison",
    "DynamicsMap",
    "TruncationRatio",
    "compare_dynamics_maps",
    "check_cost",
    "dynamics_comparison_markdown",
    "dynamics_map",
    "estimate_dynamics_map",
    "shown_name",
]

#: Bound on the relative error of every eigenvalue (ω²) the map's eigen-solver returns
#: (:mod:`fem.subspace`): the frequencies (half of it) are within 5e-10 of the exact ones,
#: so within 1e-8 of the shift-invert Lanczos solution the maps used before (whose own
#: error, measured against the dense inverted pencil, is ~3e-11 on these models): 20 x margin.
#: 1e-10 (100 x) cost a subspace step more at one pose in three (2.44 steps a pose against 2.15
#: on five rows of D's 41 x 41 grid), ~0.3 ms of ~7 ms a pose.
EIGEN_RTOL = 1e-9
#: Modes superposed first; more are added at a pose whose truncation bound exceeds the target.
DEFAULT_N_MODES = 16
#: Default truncation target: both peaks' bounds below this share of the larger peak.
DEFAULT_TRUNCATION_TARGET = 1e-3
#: A pose is a mechanism when K cannot be factorised or its lowest eigenvalue is below
#: this times trace(K)/trace(M) (the structures' lowest are ~1e-6 of that, round-off ~1e-16).
MECHANISM_RTOL = 1e-10
#: The mapped quantities and their units (the arrays of :class:`DynamicsMap`).
QUANTITIES = {
    "lateral_hz": "Hz",
    "in_plane_hz": "Hz",
    "compliance_y_m_per_n": "m/N",
    "compliance_z_m_per_n": "m/N",
    "max_y_m": "m",
    "max_z_m": "m",
    "period_s": "s",
    "attenuation_s": "s",
}
#: Bounds of the peaks' mode-truncation error [m], and the modes it took to meet the target.
TRUNCATION = ("truncation_y_m", "truncation_z_m", "modes_used")
#: The angles of a map's documents: the host angles of its settings and mechanism notes in deg, its grid's arrays
#: in rad where their names end in _rad (the service's documents).
ANGLES_UNIT = "deg (arrays in rad where named _rad)"
#: The arrays the documents (CSV, JSON, figures, service answers) show in mm: their
#: document key, unit and the factor from the map's SI value (every other array is shown as it is).
IN_MM = {
    "compliance_y_m_per_n": ("compliance_y_mm_per_n", "mm/N", 1e3),
    "compliance_z_m_per_n": ("compliance_z_mm_per_n", "mm/N", 1e3),
    "max_y_m": ("max_y_mm", "mm", 1e3),
    "max_z_m": ("max_z_mm", "mm", 1e3),
    "truncation_y_m": ("truncation_y_mm", "mm", 1e3),
    "truncation_z_m": ("truncation_z_mm", "mm", 1e3),
}
#: What one pose costs, roughly (serial, this 2-core machine): seconds per DOF and mode.
SECONDS_PER_DOF_MODE = 1.2e-6
#: Largest estimated wall time accepted before starting [s] (2 h).
MAX_ESTIMATED_S = 2 * 3600.0
#: Grid nodes per block of work (whole grid rows).
BLOCK_NODES = 256
#: Blocks per worker of a parallel executor: the last blocks of a sweep keep every worker busy
#: (a 41 x 41 map on 2 workers: blocks of 2 rows, ~0.8 s each; a block costs ~1 ms more than
#: its poses, and the warm starts run along each row whatever the blocks).
BLOCKS_PER_WORKER = 16
#: A grid row's poses wait for their pulse search together (vectorised over the poses,
#: :mod:`fem.pulse_search`), at most this many at a time from the row's first node: each waits
#: as its pulse response (~0.12 MB for D), so that a map's memory does not grow with the length
#: of its rows (a whole 201-node row held 24 MB; 1001 nodes would hold 120 MB). Counted from the
#: row's start, so every partition into blocks (whole rows) gives the same batches and bits.
PULSE_BATCH_POSES = 64


def shown_name(name: str) -> tuple[str, str, float]:
    """``(key, unit, factor)``: how the documents show the map's array ``name`` (a key of
    :data:`QUANTITIES` or :data:`TRUNCATION`): lengths in mm (:data:`IN_MM`), the rest as it is."""
    if name in IN_MM:
        return IN_MM[name]
    if name not in QUANTITIES and name not in TRUNCATION:
        raise InputError(f"quantity {name!r} must be one of {', '.join([*QUANTITIES, *TRUNCATION])}")
    return name, QUANTITIES.get(name, "1"), 1.0


@dataclass(frozen=True)
class TruncationRatio:
    """The largest mode-truncation bound of a map's peaks, relative (NaN: no peak > 0).

    Attributes:
        y, z: Over the map, the largest bound of the peak along Y / Z over that peak [1].
        larger_peak: The largest of the pose's two bounds over the larger of its two peaks [1]
            (what ``truncation_target`` bounds, unless the modes ran out).
        truncation_target: The map's target of that share.
        n_modes: The modes the map superposed first.
    """

    y: float
    z: float
    larger_peak: float
    truncation_target: float
    n_modes: int

    def to_dict(self) -> dict:
        """JSON-ready ``{"y", "z", "larger_peak"}`` (the map's document carries its target)."""
        return {"y": self.y, "z": self.z, "larger_peak": self.larger_peak}


@dataclass(frozen=True)
class DynamicsMap:
    """Dynamics of one configuration over a grid of the workspace (NaN outside it and at
    mechanism poses).

    Attributes:
        config: Configuration name.
        params: Parameters of the model (SI, deg).
        grid: The grid (host angles: the same poses in every configuration).
        lateral_hz, in_plane_hz: First lateral / in-plane natural frequency [Hz], grid.shape.
        compliance_y_m_per_n, compliance_z_m_per_n: Static compliance of A13 along world Y, Z [m/N].
        max_y_m, max_z_m: Largest |Y|, |Z| displacement of A13 after the pulse [m].
        period_s: Dominant damped period of the response along the excitation axis [s].
        attenuation_s: Time after the pulse from which that response stays within
            ``threshold_ratio`` x its peak (or ``settle_tolerance_m``) for ever [s]
            (:func:`cmrobot.fem.settling_time`'s rule on an unbounded record).
        truncation_y_m, truncation_z_m: The all-mode peaks lie within these of max_y_m,
            max_z_m [m] (mode truncation and search, a rigorous bound).
        modes_used: Modes superposed at each pose (``n_modes``, 1.5 x as many while the bounds
            exceed ``truncation_target`` x the larger peak, up to ``4 n_modes``).
        mechanism: True where the beam model is a mechanism (values NaN).
        mechanism_notes: ``((host theta deg, message), ...)`` of the mechanism poses.
        excitation: The pulse.
        damping: Rayleigh damping.
        n_modes: Modes superposed first.
        truncation_target: The target of the truncation bounds (share of the larger peak).
        threshold_ratio: Attenuation threshold relative to the peak (unless ``settle_tolerance_m``).
        settings: Everything else that made the map (joints, elements, reference pose, ...).
        max_residual_m: Largest closure gap met [m].
        units: Unit of each quantity.
        settle_tolerance_m: Absolute attenuation threshold [m], or None (relative).
    """

    config: str
    params: dict
    grid: WorkspaceGrid
    lateral_hz: np.ndarray
    in_plane_hz: np.ndarray
    compliance_y_m_per_n: np.ndarray
    compliance_z_m_per_n: np.ndarray
    max_y_m: np.ndarray
    max_z_m: np.ndarray
    period_s: np.ndarray
    attenuation_s: np.ndarray
    truncation_y_m: np.ndarray
    truncation_z_m: np.ndarray
    modes_used: np.ndarray
    mechanism: np.ndarray
    mechanism_notes: tuple
    excitation: Excitation
    damping: fem.RayleighDamping
    n_modes: int
    truncation_target: float
    threshold_ratio: float
    settings: dict
    max_residual_m: float
    units: dict = field(default_factory=lambda: {**QUANTITIES, "truncation_y_m": "m", "truncation_z_m": "m", "modes_used": "1",
                                                 "angles": ANGLES_UNIT})
    settle_tolerance_m: float | None = None

    def stats(self, name: str) -> MapStats:
        """:class:`~cmrobot.inertia.maps.MapStats` of one quantity (a key of :data:`QUANTITIES`)
        over the inside nodes that have a value."""
        if name not in QUANTITIES and name not in TRUNCATION:
            raise InputError(f"quantity {name!r} must be one of {', '.join([*QUANTITIES, *TRUNCATION])}")
        return map_stats(self.grid, getattr(self, name), name)

    def truncation_ratio(self) -> TruncationRatio:
        """Largest truncation bound over the map relative to its own peak and to the larger
        of the pose's two peaks (:class:`TruncationRatio`)."""
        out = {}
        larger = np.fmax(self.max_y_m, self.max_z_m)
        for axis in ("y", "z"):
            peak, bound = getattr(self, f"max_{axis}_m"), getattr(self, f"truncation_{axis}_m")
            ok = np.isfinite(peak) & (peak > 0)
            out[axis] = float(np.max(bound[ok] / peak[ok])) if ok.any() else float("nan")
        both = np.fmax(self.truncation_y_m, self.truncation_z_m)
        ok = np.isfinite(larger) & (larger > 0)
        out["larger_peak"] = float(np.max(both[ok] / larger[ok])) if ok.any() else float("nan")
        return TruncationRatio(**out, truncation_target=self.truncation_target, n_modes=self.n_modes)

    def shown(self) -> dict[str, np.ndarray]:
        """Every quantity and truncation array as the documents show it (:func:`shown_name`:
        lengths in mm under ``_mm`` keys), in the order of :data:`QUANTITIES`, :data:`TRUNCATION`."""
        return {shown_name(name)[0]: shown_name(name)[2] * getattr(self, name) for name in (*QUANTITIES, *TRUNCATION)}

    def shown_units(self) -> dict[str, str]:
        """The unit of each key of :meth:`shown` (and of the angles)."""
        return {**{shown_name(name)[0]: shown_name(name)[1] for name in (*QUANTITIES, *TRUNCATION)}, "angles": ANGLES_UNIT}

    def shown_stats(self, name: str) -> MapStats:
        """:class:`~cmrobot.inertia.maps.MapStats` of one quantity as the documents show it
        (``name``: a key of :data:`QUANTITIES`; the statistics carry the shown key and unit)."""
        self.stats(name)  # checks the name
        key, _, factor = shown_name(name)
        return map_stats(self.grid, factor * getattr(self, name), key)

    def csv_header(self) -> tuple[str, ...]:
        """Columns of :meth:`csv_rows` (lengths in mm: the keys of :meth:`shown`)."""
        return ("theta2_deg", "theta3_host_deg", "theta3_deg", *(shown_name(n)[0] for n in (*QUANTITIES, *TRUNCATION)), "mechanism")

    def csv_rows(self):
        """One row per inside node (see :meth:`csv_header`); mechanism 1/0."""
        host, theta = np.degrees(self.grid.host_theta_rad), np.degrees(self.grid.theta_rad)
        arrays = list(self.shown().values())
        for i, j in zip(*np.nonzero(self.grid.inside)):
            yield (host[i, j, 1], host[i, j, 2], theta[i, j, 2], *(a[i, j] for a in arrays), int(self.mechanism[i, j]))


# -- workers -------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Worker:
    """What one process keeps per configuration, parameter set and map options (in the
    robot cache, :meth:`RobotCache.derived`; shared by the process's threads: the robot and
    the assembler keep no state between calls, the Pinocchio data are the robot's per thread)."""

    robot: Robot
    beam: object
    assembler: fem.FrameAssembler
    n_dof: int


#: What a dynamics-map worker is called in the robot cache.
_WORKER_KIND = "dynamics-map worker"


def _options(locked: bool, reference) -> tuple:
    """The cache options of a worker: the joints and the reference pose [rad, host]."""
    return bool(locked), tuple(np.round(np.asarray(reference, float), 15).tolist())


@translate_fem_errors
def _make_worker(robot: Robot, reference_host_rad: np.ndarray, locked: bool) -> _Worker:
    """The beam model at the reference pose, checked once (symmetry, K >= 0, M > 0), and its assembler."""
    pose = robot.solve(reference_host_rad, host=True)
    beam = beam_model_at(robot, pose, locked=locked)
    system = beam.frame.assemble(check=False)
    system.check(allow_free_modes=True)
    return _Worker(robot, beam, fem.FrameAssembler(beam.frame), system.n_dof)


def _worker(block: dict) -> _Worker:
    """The worker of a block: its robot rebuilt from plain data, both from the process's robot cache."""
    # the caller checked the payload against its rating
    robot = robot_for(block["config"], block["params"], tol_m=block["tol_m"], payload=block.get("payload"))
    reference, locked = np.asarray(block["reference_host_rad"], float), block["locked"]
    return ROBOTS.derived(robot, _WORKER_KIND, _options(locked, reference), lambda: _make_worker(robot, reference, locked))


class _Mechanism(Exception):
    """Internal: this pose's beam model is a mechanism (message says where)."""


def _mechanism_message(system: fem.AssembledSystem) -> str:
    try:
        system.check()
    except fem.MechanismError as exc:
        return str(exc)
    except fem.FEMError as exc:
        return f"stiffness singular: {exc}"
    return f"lowest eigenvalue below {MECHANISM_RTOL:g} x trace(K)/trace(M)"


def _factorised(worker: _Worker, q: np.ndarray) -> fem.AssembledSystem:
    """The beam model assembled at the closed configuration ``q`` with K factorised once
    (statics, modes and the mechanism check share the factor); _Mechanism if K is singular."""
    # the geometry is the reference pose's (checked once) moved rigidly by the kinematics: not checked again
    system = worker.assembler.assemble(worker.beam.geometry_at(q, worker.robot.data), checked=False)
    try:
        system.stiffness_factor  # noqa: B018 - factorise once: statics, modes and the check share it
    except fem.FEMError:
        raise _Mechanism(_mechanism_message(system)) from None
    return system


def _lowest_modes(system: fem.AssembledSystem, n_modes: int, guess: np.ndarray | None) -> fem.ModalResult:
    """The lowest ``n_modes`` modes of one pose: subspace iteration on K's factor, warm-started
    from ``guess`` (the previous pose's Ritz block; :mod:`fem.subspace`), every eigenvalue within
    :data:`EIGEN_RTOL` of the exact one; a failed warm start is started again cold."""
    try:
        return fem.modal_analysis(system, n_modes, method="subspace", guess=guess, rtol=EIGEN_RTOL)
    except fem.FEMError:
        if guess is None:
            raise
        return fem.modal_analysis(system, n_modes, method="subspace", rtol=EIGEN_RTOL)


def _check_not_mechanism(system: fem.AssembledSystem, modal: fem.ModalResult) -> None:
    """_Mechanism if the lowest eigenvalue is below :data:`MECHANISM_RTOL` x trace(K)/trace(M)."""
    scale = float(system.stiffness.diagonal().sum() / system.mass.diagonal().sum())
    if not modal.eigenvalues_rad2_s2[0] > MECHANISM_RTOL * scale:
        raise _Mechanism(_mechanism_message(system))


def _frequencies(modal: fem.ModalResult, end: int, theta1_rad: float) -> dict:
    """``{"lateral", "in_plane"}``: the first lateral and in-plane frequency [Hz] (NaN if none)."""
    which = first_mode_by_direction(modal.modes_full[6 * end : 6 * end + 3], modal.eigenvalues_rad2_s2, theta1_rad)
    return {k: float(modal.frequencies_hz[i]) if i is not None else math.nan for k, i in which.items()}


def _pulse_response(modal: fem.ModalResult, end: int, options: dict) -> fem.PulseResponse:
    """The pulse's response on ``modal`` at A13's translations (outputs 0, 1, 2 = X, Y, Z)."""
    return fem.rectangular_pulse_response(modal, load=(end, "u" + options["direction"]), amplitude_n=options["force_n"],
                                          duration_s=options["duration_s"], damping=options["damping"],
                                          outputs=[(end, "ux"), (end, "uy"), (end, "uz")])


def _pulse_peaks(worker: _Worker, poses: list[dict], options: dict) -> list[tuple[int, fem.PulseMetrics, dict]]:
    """``(modes used, metrics, peaks)`` of each pose (:func:`_pose`'s dicts: its response on its
    modes, its Ritz block and configuration), with modes added (1.5 x as many, up to ``max_modes``)
    where the peaks' truncation bounds exceed the target; ``peaks[k] = (peak [m], bound [m])`` of
    output k (1 = Y, 2 = Z). The peak and attenuation searches of all the poses at once
    (:func:`fem.pulse_metrics`), then of those given more modes (their system assembled again:
    the same bits)."""
    axis = "xyz".index(options["direction"])
    most = min(options["max_modes"], worker.n_dof - 2)
    out: list = [None] * len(poses)
    responses, blocks = [p["response"] for p in poses], [p["modes"] for p in poses]
    todo = list(range(len(poses)))
    while todo:  # add modes until the truncation bound is below the target (or no more may be added)
        searched = [responses[i] for i in todo]
        metrics = fem.pulse_metrics(searched, axis, threshold_ratio=options["threshold_ratio"], threshold_m=options.get("threshold_m"))
        others = {k: fem.pulse_peaks(searched, k) for k in (1, 2) if k != axis}
        again = []
        for n, i in enumerate(todo):
            peaks = {axis: (metrics[n].max_amplitude_m, metrics[n].peak_bound_m), **{k: (v[n][0], v[n][2]) for k, v in others.items()}}
            used = responses[i].n_modes
            if max(peaks[1][1], peaks[2][1]) <= options["truncation_target"] * max(peaks[1][0], peaks[2][0]) or used >= most:
                out[i] = (used, metrics[n], peaks)
                continue
            modal = _lowest_modes(_factorised(worker, poses[i]["q"]), min(used + (used + 1) // 2, most), blocks[i])
            responses[i], blocks[i] = _pulse_response(modal, worker.beam.end_node, options), modal.ritz_block
            again.append(i)
        todo = again
    return out


def _pose(worker: _Worker, q: np.ndarray, theta1_rad: float, options: dict, guess: np.ndarray | None = None) -> dict:
    """The modes and statics of one closed configuration ``q`` (``guess``: vectors to start the
    eigen-solver from; the result's ``"modes"`` -- the Ritz block -- are the next pose's): the
    frequencies, compliances and the pulse's response on the modes, searched with the row's."""
    system = _factorised(worker, q)
    modal = _lowest_modes(system, options["n_modes"], guess)
    _check_not_mechanism(system, modal)
    end = worker.beam.end_node
    flexibility = system.flexibility([(end, "ux"), (end, "uy"), (end, "uz"), (end, "u" + options["direction"])])  # the pulse's (one solve)
    frequency = _frequencies(modal, end, theta1_rad)
    return {
        "lateral_hz": frequency["lateral"], "in_plane_hz": frequency["in_plane"],
        "compliance_y_m_per_n": flexibility[1, 1], "compliance_z_m_per_n": flexibility[2, 2],
        "modes": modal.ritz_block, "response": _pulse_response(modal, end, options), "q": q,
    }


def _pulse_row(worker: _Worker, poses: dict[int, dict], values: dict, options: dict) -> None:
    """The residual vibration of a batch of one grid row's poses (``poses``: index -> :func:`_pose`'s
    dict, at most :data:`PULSE_BATCH_POSES`) searched together; every quantity of the poses written
    into ``values``."""
    if not poses:
        return
    for i, (used, metrics, peaks) in zip(poses, _pulse_peaks(worker, list(poses.values()), options)):
        row = {"max_y_m": peaks[1][0], "max_z_m": peaks[2][0], "period_s": metrics.period_s, "attenuation_s": metrics.attenuation_time_s,
               "truncation_y_m": peaks[1][1], "truncation_z_m": peaks[2][1], "modes_used": used,
               **{name: poses[i][name] for name in ("lateral_hz", "in_plane_hz", "compliance_y_m_per_n", "compliance_z_m_per_n")}}
        for name, value in row.items():
            values[name][i] = value


def _map_block(block: dict) -> dict:
    """One block of grid nodes (module-level, picklable): plain data in, arrays out; one BLAS
    thread (every product and solve of a pose is small: threads gain nothing, and spin on a loaded machine)."""
    with blas_threads(1):
        return _map_poses(block)


def _map_poses(block: dict) -> dict:
    worker = _worker(block)
    thetas = np.asarray(block["theta_rad"], float)
    solver = worker.robot.solver
    reference = solver.solve(worker.robot.workspace.from_host(np.asarray(block["reference_host_rad"], float)))
    names = (*QUANTITIES, *TRUNCATION)
    values = {name: np.full(len(thetas), np.nan) for name in names}
    mechanism = np.zeros(len(thetas), bool)
    notes, worst = [], 0.0
    options = block["options"]
    row_start = np.asarray(block.get("row_start", np.ones(len(thetas), bool)), bool)
    history: list[np.ndarray] = []  # the Ritz blocks of the row's last poses, newest first, one grid step apart
    stale: list[np.ndarray] = []  # after a mechanism pose: the block before it (two steps away), alone
    row: dict[int, dict] = {}  # the row's poses waiting for their pulse search (at most PULSE_BATCH_POSES)
    for i, theta in enumerate(thetas):
        # every pose closed from the reference pose: the same bits whatever the blocks
        closed = solver.solve_near(theta, reference)
        worst = max(worst, closed.residual_m)
        if row_start[i]:  # the eigen-solver's warm starts run along a grid row, cold at its first node
            _pulse_row(worker, row, values, options)
            history, stale, row = [], [], {}
        start = history or stale
        guess = fem.extrapolated_guess(start) if start else None
        if len(row) == PULSE_BATCH_POSES:
            _pulse_row(worker, row, values, options)
            row = {}
        try:
            row[i] = _pose(worker, closed.q, float(theta[0]), options, guess)
            history = [row[i]["modes"], *history[: fem.subspace.EXTRAPOLATION_BLOCKS - 1]]
        except _Mechanism as exc:
            mechanism[i] = True
            notes.append((i, str(exc)))
            history, stale = [], start[:1]
    _pulse_row(worker, row, values, options)
    return {"values": values, "mechanism": mechanism, "notes": notes, "max_residual_m": worst}


# -- the map -------------------------------------------------------------------------------
def _identity(common: dict, grid: WorkspaceGrid, rows_per_block: int, urdf_digest: str) -> str:
    """What a map is, for its block store: the model (URDF digest, parameters, tolerance),
    the reference pose, the options, the grid's angles and mask and the blocks."""
    digest = hashlib.sha256()
    head = {**common, "reference_host_rad": np.asarray(common["reference_host_rad"], float).tolist(), "sweep": "dynamics map",
            "urdf_sha256": urdf_digest, "units": "SI", "rows_per_block": rows_per_block, "grid_kind": grid.kind, "shape": list(grid.shape)}
    digest.update(json.dumps(head, sort_keys=True, default=repr).encode("utf-8"))
    for array in (grid.theta_rad, grid.inside):
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def _blocks(grid: WorkspaceGrid, rows_per_block: int, common: dict) -> tuple[list[dict], list[tuple[np.ndarray, np.ndarray]]]:
    """Blocks of whole grid rows (boustrophedon order inside a block) and their node indices."""
    n2, _ = grid.shape
    blocks, where = [], []
    for first in range(0, n2, rows_per_block):
        row_cols = [(i, np.flatnonzero(grid.inside[i])[:: 1 if i % 2 == 0 else -1]) for i in range(first, min(n2, first + rows_per_block))]
        cols = np.concatenate([c for _, c in row_cols])
        if cols.size == 0:
            continue
        rows = np.concatenate([np.full(c.size, i) for i, c in row_cols])
        row_start = np.concatenate([np.arange(c.size) == 0 for _, c in row_cols])
        blocks.append({**common, "theta_rad": grid.theta_rad[rows, cols].copy(), "row_start": row_start})
        where.append((rows, cols))
    return blocks, where


def _check_settings(robot: Robot, excitation, damping, n_modes, threshold_ratio,
                    settle_tolerance_m=None) -> tuple[Excitation, fem.RayleighDamping]:
    if robot.spec is None or robot.spec.beam is None or "link_young_pa" not in robot.params:
        raise InputError(f"robot {robot.config!r} has no beam model; a dynamics map needs cmrobot.load(config, **params)")
    excitation = Excitation() if excitation is None else excitation
    if not isinstance(excitation, Excitation) or excitation.kind != "rectangular":
        raise InputError(f"excitation {excitation!r}: a dynamics map uses the exact modal solution of a rectangular pulse; "
                         "give Excitation('rectangular', force_n, duration_s, direction)")
    damping = DEFAULT_DAMPING if damping is None else damping
    if not isinstance(damping, fem.RayleighDamping) or not (damping.alpha_per_s > 0 or damping.beta_s > 0):
        raise InputError(f"damping {damping!r} must be a fem.RayleighDamping with alpha > 0 or beta > 0 "
                         "(undamped residual vibration never attenuates)")
    if not isinstance(n_modes, (int, np.integer)) or isinstance(n_modes, bool) or not 2 <= n_modes <= 200:
        raise InputError(f"n_modes = {n_modes!r} must be an integer in [2, 200] (default {DEFAULT_N_MODES})")
    if not (isinstance(threshold_ratio, (int, float)) and 0 < threshold_ratio < 1):
        raise InputError(f"threshold_ratio = {threshold_ratio!r} must be a number in (0, 1) (default 0.05)")
    if settle_tolerance_m is not None and not (isinstance(settle_tolerance_m, (int, float)) and not isinstance(settle_tolerance_m, bool)
                                               and np.isfinite(settle_tolerance_m) and settle_tolerance_m > 0):
        raise InputError(f"settle_tolerance_m = {settle_tolerance_m!r} m must be a finite number > 0 (e.g. 1e-4 for 0.1 mm)")
    return excitation, damping


def _reference_host(robot: Robot, grid: WorkspaceGrid) -> np.ndarray:
    """The pose every worker builds its beam model at: the middle of the workspace [rad, host]."""
    ws = robot.workspace
    return np.array([grid.host_theta_rad[..., 0].flat[0], 0.5 * (ws.host_lower_rad[1] + ws.host_upper_rad[1]),
                     0.5 * (ws.host_lower_rad[2] + ws.host_upper_rad[2]), grid.host_theta_rad[..., 3].flat[0]])


def _local_worker(robot: Robot, reference: np.ndarray, locked: bool) -> _Worker:
    """This process's worker for the caller's robot (built once, in the robot cache under
    the key a block of this robot looks up: the serial blocks use the caller's robot)."""
    return ROBOTS.derived(robot, _WORKER_KIND, _options(locked, reference), lambda: _make_worker(robot, reference, locked))


def _as_grid(robot: Robot, grid: WorkspaceGrid | int, theta1_rad: float, theta4_rad: float) -> WorkspaceGrid:
    """``grid`` itself, or the host-angle grid of that many points per axis."""
    if not isinstance(grid, WorkspaceGrid):
        grid = robot.workspace.grid(grid, kind="host", theta1_rad=theta1_rad, theta4_rad=theta4_rad)
    return grid


def _estimate(worker: _Worker, grid: WorkspaceGrid, n_modes: int) -> tuple[float, float]:
    """``(seconds, bytes)`` of a map on ``grid`` with ``worker``'s beam model (:func:`estimate_dynamics_map`)."""
    poses = int(grid.inside.sum())
    seconds = poses * SECONDS_PER_DOF_MODE * worker.n_dof * (int(n_modes) + 8)
    return seconds, 8.0 * (len(QUANTITIES) + len(TRUNCATION) + 1) * grid.inside.size


@translate_fem_errors
def estimate_dynamics_map(robot: Robot, grid: WorkspaceGrid | int = 41, *, n_modes: int = DEFAULT_N_MODES,
                          locked: bool = False, theta1_rad: float = 0.0, theta4_rad: float = 0.0) -> tuple[float, float]:
    """``(seconds, bytes)``: the estimated serial time of :func:`dynamics_map` (about
    :data:`SECONDS_PER_DOF_MODE` per reduced DOF and mode per pose, measured on a 2-core
    machine) and the memory of its result arrays.

    Raises:
        InputError: a bad grid or ``n_modes``.
    """
    _check_settings(robot, None, None, n_modes, 0.05)
    grid = _as_grid(robot, grid, theta1_rad, theta4_rad)
    return _estimate(_local_worker(robot, _reference_host(robot, grid), locked), grid, n_modes)


def check_cost(what: str, seconds: float, memory_bytes: float, max_estimated_s: float, *, workers: int = 1) -> None:
    """Refuse a sweep whose estimated wall time (``seconds`` of serial work over ``workers``)
    exceeds ``max_estimated_s`` (InputError with the estimate)."""
    if not (isinstance(max_estimated_s, (int, float)) and max_estimated_s > 0):
        raise InputError(f"max_estimated_s = {max_estimated_s!r} must be a number > 0 [s]")
    wall = seconds / max(1, workers)
    if wall > max_estimated_s:
        raise InputError(
            f"{what} is estimated at {wall / 3600:.2f} h ({seconds / 3600:.2f} h of serial work on {workers} worker(s), "
            f"{memory_bytes / 1e6:.0f} MB of results), over the limit of {max_estimated_s / 3600:.2f} h; use a coarser grid, "
            "fewer modes or more workers (or raise the limit)"
        )


@translate_fem_errors
def dynamics_map(
    robot: Robot,
    grid: WorkspaceGrid | int = 41,
    *,
    executor: Executor | Session | None = None,
    progress: bool | None = None,
    theta1_rad: float = 0.0,
    theta4_rad: float = 0.0,
    excitation: Excitation | None = None,
    damping: fem.RayleighDamping | None = None,
    n_modes: int = DEFAULT_N_MODES,
    truncation_target: float = DEFAULT_TRUNCATION_TARGET,
    threshold_ratio: float = 0.05,
    settle_tolerance_m: float | None = None,
    locked: bool = False,
    rows_per_block: int | None = None,
    max_estimated_s: float = MAX_ESTIMATED_S,
    on_progress: Callable[[float], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
    store_dir: str | os.PathLike | None = None,
) -> DynamicsMap:
    """Frequencies, compliance and residual vibration of ``robot`` over the workspace (module docstring).

    Args:
        robot: A CM robot configuration (``cmrobot.load``).
        grid: A :class:`WorkspaceGrid` or the number of points per axis of the host-angle grid.
        executor: Where the blocks run (:class:`~cmrobot.executors.Executor` or an open
            :class:`~cmrobot.executors.Session`, which keeps its workers and their robots for
            several maps); default serial, in this process.
        progress: Progress bar (None: only on a terminal).
        theta1_rad, theta4_rad: Fixed host base yaw and gripper angles [rad] (a number grid).
        excitation: A rectangular pulse at A13 (default: -50 N, 10 ms, along Z).
        damping: Rayleigh damping (default :data:`DEFAULT_DAMPING`, 2 % at 5 and 60 Hz).
        n_modes: Lowest modes superposed first (2-200).
        truncation_target: At a pose where a peak's truncation bound exceeds this share of
            the larger peak, 1.5 x as many modes are taken (up to 4 n_modes); > 0.
        threshold_ratio: Attenuation threshold relative to the peak (0-1, default 5 %).
        settle_tolerance_m: Absolute attenuation threshold [m] instead (e.g. 1e-4 = 0.1 mm).
        locked: Actuated joints rigid (default: the motor + reducer stiffness).
        rows_per_block: Grid rows per block of work (default: about :data:`BLOCK_NODES` nodes,
            and at least :data:`BLOCKS_PER_WORKER` blocks per worker of a parallel executor).
        max_estimated_s: Refuse a map whose estimated wall time (serial work over the
            executor's workers) exceeds this [s] (default 2 h).
        on_progress: Called with the fraction of blocks done (0-1] as they finish.
        cancelled: Asked between blocks (batches of the executor's parallelism); True
            stops the map with SweepCancelled.
        store_dir: A directory the blocks' results are written to as they finish, and
            read back from instead of computed: a map that stopped (cancelled, killed)
            resumes there with the same arguments. A directory holding another map is refused.

    The blocks run on the sweep engine (:func:`cmrobot.sweep.run_sweep`).

    Raises:
        InputError: a bad grid, option or excitation, or a map estimated to cost too much
            (the estimate is in the message); ``store_dir`` holds another map.
        ModelError, ParameterError: the robot has no beam model.
        SweepCancelled: ``cancelled()`` was true between two blocks.
    """
    excitation, damping = _check_settings(robot, excitation, damping, n_modes, threshold_ratio, settle_tolerance_m)
    grid = _as_grid(robot, grid, theta1_rad, theta4_rad)
    executor = _check_executor(executor)
    reference = _reference_host(robot, grid)
    worker = _local_worker(robot, reference, locked)  # this process works with the caller's robot
    seconds, memory = _estimate(worker, grid, n_modes)
    check_cost(f"a dynamics map of configuration {robot.config} on {grid.shape[0]} x {grid.shape[1]} nodes with {n_modes} modes",
               seconds, memory, max_estimated_s, workers=executor.parallelism)
    rows_per_block = _rows_per_block(rows_per_block, grid, executor.parallelism)
    options = _map_options(excitation, damping, n_modes, truncation_target, threshold_ratio, settle_tolerance_m)
    common = _common(robot, locked, reference, options)
    blocks, where = _blocks(grid, rows_per_block, common)
    store = None if store_dir is None else BlockStore(store_dir, _identity(common, grid, rows_per_block, urdf_sha256(robot)))
    results = run_sweep(_map_block, blocks, executor=executor, desc=f"dynamics map {robot.config}", progress=progress,
                        on_progress=on_progress, cancelled=cancelled, store=store)
    folded = _fold(results, where, grid)
    _warn_mechanisms(robot, grid, folded.notes)
    return DynamicsMap(robot.config, dict(robot.params), grid, **folded.arrays, mechanism=folded.mechanism,
                       mechanism_notes=tuple(folded.notes), excitation=excitation, damping=damping, n_modes=int(n_modes),
                       truncation_target=float(truncation_target), threshold_ratio=float(threshold_ratio),
                       settings=_settings(robot, worker, locked, reference, rows_per_block, executor), max_residual_m=folded.worst,
                       settle_tolerance_m=None if settle_tolerance_m is None else float(settle_tolerance_m))


# -- the steps of the map --------------------------------------------------------------------
def _check_executor(executor) -> Executor | Session:
    """``executor``, or a serial one for None; InputError for anything else."""
    executor = Executor() if executor is None else executor
    if not isinstance(executor, (Executor, Session)):
        raise InputError(f"executor {executor!r} must be a cmrobot.executors.Executor or an open Session")
    return executor


def _rows_per_block(rows_per_block, grid: WorkspaceGrid, workers: int) -> int:
    """Grid rows per block: the caller's, checked, or about :data:`BLOCK_NODES` nodes and at
    least :data:`BLOCKS_PER_WORKER` blocks per worker of a parallel executor."""
    n2, n3 = grid.shape
    if rows_per_block is None:
        rows_per_block = max(1, BLOCK_NODES // max(1, n3))
        if workers > 1:
            rows_per_block = max(1, min(rows_per_block, -(-n2 // (BLOCKS_PER_WORKER * workers))))
    if not isinstance(rows_per_block, (int, np.integer)) or rows_per_block < 1:
        raise InputError(f"rows_per_block = {rows_per_block!r} must be an integer >= 1")
    return int(rows_per_block)


def _map_options(excitation: Excitation, damping: fem.RayleighDamping, n_modes: int, truncation_target: float,
                 threshold_ratio: float, settle_tolerance_m: float | None) -> dict:
    """The per-pose options a block carries (plain data)."""
    if not (isinstance(truncation_target, (int, float)) and truncation_target > 0):
        raise InputError(f"truncation_target = {truncation_target!r} must be a number > 0 (default {DEFAULT_TRUNCATION_TARGET})")
    return {"n_modes": int(n_modes), "max_modes": 4 * int(n_modes), "truncation_target": float(truncation_target),
            "direction": excitation.direction, "force_n": excitation.force_n, "duration_s": excitation.duration_s,
            "damping": damping, "threshold_ratio": float(threshold_ratio),
            "threshold_m": None if settle_tolerance_m is None else float(settle_tolerance_m)}


def _common(robot: Robot, locked: bool, reference: np.ndarray, options: dict) -> dict:
    """What every block carries besides its poses: the model as plain data, the reference pose and the options."""
    return {"config": robot.config, "params": dict(robot.params), "tol_m": robot.solver.tol_m, "locked": bool(locked),
            "reference_host_rad": reference, "options": options, "payload": getattr(robot, "payload", None)}


@dataclass
class _Folded:
    """The blocks' results folded into the grid's arrays."""

    arrays: dict
    mechanism: np.ndarray
    notes: list
    worst: float


def _fold(results, where: list, grid: WorkspaceGrid) -> _Folded:
    """Fold ``(index, result)`` blocks into grid-shaped arrays as they come (one block held at a time)."""
    folded = _Folded({name: np.full(grid.shape, np.nan) for name in (*QUANTITIES, *TRUNCATION)}, np.zeros(grid.shape, bool), [], 0.0)
    host_deg = np.degrees(grid.host_theta_rad)
    for index, result in results:
        rows, cols = where[index]
        for name, values in result["values"].items():
            folded.arrays[name][rows, cols] = values
        folded.mechanism[rows, cols] = result["mechanism"]
        folded.worst = max(folded.worst, result["max_residual_m"])
        folded.notes += [(tuple(np.round(host_deg[rows[i], cols[i]], 6).tolist()), message) for i, message in result["notes"]]
    return folded


def _warn_mechanisms(robot: Robot, grid: WorkspaceGrid, notes: list) -> None:
    """One MechanismWarning naming the mechanism poses (the first five), if any."""
    if notes:
        shown = "; ".join(f"{pose} deg" for pose, _ in notes[:5]) + (" ..." if len(notes) > 5 else "")
        warnings.warn(MechanismWarning(
            f"configuration {robot.config}: the beam model is a mechanism at {len(notes)} of {int(grid.inside.sum())} poses "
            f"(host angles {shown}); the first: {notes[0][1]} These poses are NaN in the map and True in its mechanism array."
        ), stacklevel=3)


def _settings(robot: Robot, worker: _Worker, locked: bool, reference: np.ndarray, rows_per_block: int, executor) -> dict:
    """What else made the map (its ``settings``)."""
    beam = worker.beam
    return {
        "joints": "locked" if locked else f"motor + reducer torsional stiffness {robot.params['reducer_stiffness_nm_per_rad']:g} N m/rad",
        "n_elements": beam.n_elements, "n_dof": worker.n_dof, "formulation": beam.options["formulation"],
        "section_method": beam.options["section_method"], "reference_host_deg": np.degrees(reference).tolist(),
        "mechanism_rtol": MECHANISM_RTOL, "rows_per_block": int(rows_per_block), "executor": executor.kind,
    }


# -- comparison (the paper's Table 5 for the dynamics) ---------------------------------------
STATISTICS = ("mean", "max", "min")


@dataclass(frozen=True)
class DynamicsComparison:
    """Mean, max and min of every quantity per configuration and the % change against the
    baseline (the paper's Table 5 for the dynamics; :func:`compare_dynamics_maps`).

    Attributes:
        baseline: The configuration the changes are relative to.
        stats: ``{config: {quantity: MapStats or None}}`` in SI (keys of :data:`QUANTITIES`;
            None: the map has no value of it).
        change_percent: ``{config: {quantity: {"mean", "max", "min"}}}``: 100 (v - v_base) / v_base
            (None where the map has no value, or the baseline's statistic is 0: no relative change).
        units: Unit of each quantity (SI).
    """

    baseline: str
    stats: dict
    change_percent: dict
    units: dict = field(default_factory=lambda: dict(QUANTITIES))

    @property
    def configs(self) -> tuple[str, ...]:
        """The configurations compared, in the maps' order."""
        return tuple(self.stats)

    def to_dict(self) -> dict:
        """The comparison document, as the documents show it (:func:`shown_name`: lengths in mm
        under ``_mm`` keys): ``{"baseline", "quantities": {key: unit}, "configs": {C: {key: stats,
        ..., "change_percent": {key: {"mean", "max", "min"}}}}}``."""
        configs = {}
        for config, row in self.stats.items():
            shown, change = {}, {}
            for name, stats in row.items():
                key, _, factor = shown_name(name)
                shown[key] = None if stats is None else _scaled_stats(stats, key, factor).to_dict()
                change[key] = dict(self.change_percent[config][name])
            configs[config] = {**shown, "change_percent": change}
        return {"baseline": self.baseline, "quantities": {shown_name(name)[0]: shown_name(name)[1] for name in self.units},
                "configs": configs}


def _scaled_stats(stats: MapStats, quantity: str, factor: float) -> MapStats:
    """``stats`` of ``factor`` x the values, named ``quantity`` (the extremes' poses as they are)."""
    if factor == 1.0:
        return dataclasses.replace(stats, quantity=quantity)
    return dataclasses.replace(stats, quantity=quantity, mean=factor * stats.mean, max=factor * stats.max,
                               min=factor * stats.min, range=factor * stats.range)


def _percent_change(value: float, base: float) -> float | None:
    """``100 (value - base) / base``; None against a zero baseline (no relative change to state)."""
    return None if base == 0.0 else 100.0 * (value - base) / base


def compare_dynamics_maps(maps: dict[str, DynamicsMap], baseline: str = "A") -> DynamicsComparison:
    """Mean, max and min of every quantity per configuration and the % change against ``baseline``
    (:class:`DynamicsComparison`, SI; its ``to_dict()`` is the document, lengths in mm).

    Raises:
        InputError: ``baseline`` is not among the maps.
    """
    if baseline not in maps:
        raise InputError(f"baseline {baseline!r} is not among the maps {sorted(maps)}")
    base = {name: maps[baseline].stats(name) for name in QUANTITIES}
    stats, change = {}, {}
    for config, m in maps.items():
        stats[config], change[config] = {}, {}
        for name in QUANTITIES:
            try:
                stats[config][name] = m.stats(name)
            except CMRobotError:
                stats[config][name], change[config][name] = None, {k: None for k in STATISTICS}
                continue
            change[config][name] = {k: _percent_change(getattr(stats[config][name], k), getattr(base[name], k)) for k in STATISTICS}
    return DynamicsComparison(baseline, stats, change)


LABELS = {
    "lateral_hz": "first lateral frequency [Hz]",
    "in_plane_hz": "first in-plane frequency [Hz]",
    "compliance_y_mm_per_n": "compliance Y [mm/N]",
    "compliance_z_mm_per_n": "compliance Z [mm/N]",
    "max_y_mm": "max \\|Y\\| [mm]",
    "max_z_mm": "max \\|Z\\| [mm]",
    "period_s": "period [s]",
    "attenuation_s": "attenuation time [s]",
}


def dynamics_comparison_markdown(comparison: DynamicsComparison, grid_note: str = "") -> str:
    """Markdown table in the spirit of the paper's Table 5: one row per quantity and
    statistic, one column per configuration, the change relative to the baseline in brackets
    (as the documents show them: lengths in mm)."""
    comparison = comparison.to_dict()
    base = comparison["baseline"]
    configs = list(comparison["configs"])
    lines = [
        f"Dynamics over the same end-effector workspace (host-angle grid{grid_note}); change relative to configuration {base}.",
        "",
        "| quantity | statistic | " + " | ".join(configs) + " |",
        "|---|---|" + "---:|" * len(configs),
    ]
    for name in comparison["quantities"]:
        for stat in STATISTICS:
            cells = []
            for config in configs:
                row = comparison["configs"][config]
                if row[name] is None:
                    cells.append("n/a")
                    continue
                value, pct = row[name][stat], row["change_percent"][name][stat]
                cells.append(f"{value:.4g}" if config == base or pct is None else f"{value:.4g} ({pct:+.1f} %)")
            lines.append(f"| {LABELS[name]} | {stat} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
