"""One design's objectives and constraint violations: the *cheap evaluation* a search calls
thousands of times, and what each number measures.

A full pallet cycle (:func:`cmrobot.motion.cycle.pallet_cycle`, every box) costs tens of
seconds on this machine, too slow for thousands of designs. The cheap evaluation runs the
same function on the pattern's two **extreme boxes** only -- the first and the last in place
order, (row 0, column 0, layer 0) and (last row, last column, top layer), opposite corners of
the pallet -- each as a one-box pattern at exactly its place (same box, same yaw, same
legs, dwells and settle wait as in the full cycle). On a regular pallet the mean of any
quantity that varies *affinely* over the rows, columns and layers equals the mean of these
two corners, so the estimate is exact to first order in the box's position; what is left is
the curvature of the box time over the pallet and the box-to-box scatter of the settle wait
(tests/design/test_evaluate.py measures it against the full cycle of A-D).

Objectives (:data:`OBJECTIVES`; ``sense`` +1 maximised, -1 minimised):

=============================== ===== =====================================================
name                            unit  what it measures
=============================== ===== =====================================================
``extreme_cycles_per_hour``     1/h   3600 / mean box time of the two extreme boxes, settle
                                      waits included (the cycle report's cycles per hour,
                                      estimated from two boxes)
``extreme_shaped_cycles_per_``  1/h   the same two boxes with the scheduled input shaper
``hour``                              (:func:`cmrobot.shaping.comparison.compare_config`,
                                      strategy ``scheduled_<shaper>``: every leg shaped by
                                      the shaper designed from the design's own mode map at
                                      the leg's end pose and payload; its delays and the
                                      shaped lower legs' settle waits in the box time)
``extreme_peak_torque_share``   1     largest shaft peak torque / peak rating of the four
                                      motors over the two extreme boxes' cycles
``extreme_rms_torque_share``    1     largest shaft RMS torque / rated torque of the four
                                      motors, RMS over both extreme boxes' cycles together
``moving_mass_kg``              kg    mass of every moving body of the model (all but the
                                      fixed pedestal), payload excluded -- exact
``grid_min_first_frequency_hz`` Hz    lowest first natural frequency of the loaded arm
                                      over an n x n grid of the workspace (theta2 x host
                                      thetaA3 at theta1 = theta4 = 0; n = the space's
                                      ``frequency_grid``, corners included): an upper bound
                                      of the minimum over the whole workspace; the lowest
                                      mode of any kind (in-plane or lateral)
``grid_min_in_plane_``          Hz    the same minimum over the in-plane modes only (A13
``frequency_hz``                      moving in the arm plane: the modes the reducers
                                      carry; :func:`cmrobot.dynamics.vibration.mode_kinds`)
``grid_min_lateral_``           Hz    the same over the lateral modes (A13 moving along
``frequency_hz``                      the plane's normal: no reducer strain energy, the
                                      base yaw being the clamp)
``extreme_peak_residual_m``     m     largest peak |deflection| of A13 after the lower leg
                                      of the two extreme boxes: a lower bound of the
                                      maximum over every box
=============================== ===== =====================================================

Constraints (:data:`CONSTRAINTS`; a violation <= 0 is satisfied):

* ``reach``: the fraction of the pattern's pick and its (up to 8) corner boxes -- place and
  above-place poses -- out of the workspace (0: all reachable);
* ``ratings``: the largest of (shaft peak torque / peak rating, shaft RMS torque / rated
  torque, shaft speed / max speed) of the four motors over the extreme boxes' cycles, minus 1;
* ``payload``: (box mass - ``rated_payload_kg``) / ``rated_payload_kg``: the design must be
  rated for the box it carries.

An invalid design -- parameters that make no robot, a closure that fails, a beam frame that
is a mechanism, a box out of reach -- is a *penalised* evaluation, never an exception: its
objectives are :data:`PENALTY` (in the minimised form), its ``valid`` violation is 1 (and
``reach`` its fraction out of reach when that is what failed), and its error is recorded.
What counts as an invalid design is :data:`DESIGN_FAILURES` (the project's own errors and
the FEM layer's mechanism); any other exception is a bug and propagates.

The reach check's inverse kinematics depend on the linkage only (lengths, angles, closures,
the workspace box), not on sections, masses or reducers: it is solved once per linkage in a
process (:func:`cmrobot.rigid.kinematics.kinematic_digest`) and reused by every design sharing it -- exactly, since the
same inputs give the same solves.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import CMRobotError
from cmrobot.fem import errors as fem_errors

__all__ = ["CONSTRAINTS", "DESIGN_FAILURES", "OBJECTIVES", "PENALTY", "DesignPoint", "Evaluation", "Objective", "evaluate_design",
           "evaluate_point", "extreme_boxes"]

#: The minimised objective value of a penalised evaluation.
PENALTY = 1.0e9


@dataclass(frozen=True)
class Objective:
    """What one objective is.

    Attributes:
        name: Its key (the unit is in the name).
        sense: +1 maximised, -1 minimised.
        unit: Its unit.
        doc: What it measures (the module docstring's table).
    """

    name: str
    sense: int
    unit: str
    doc: str


#: Every objective, by name.
OBJECTIVES = {o.name: o for o in (
    Objective("extreme_cycles_per_hour", +1, "1/h", "3600 / mean box time of the pattern's two extreme boxes (settle waits included)"),
    Objective("extreme_shaped_cycles_per_hour", +1, "1/h",
              "3600 / mean box time of the two extreme boxes with the scheduled shaper (its delays and the shaped settle waits)"),
    Objective("extreme_peak_torque_share", -1, "1", "largest shaft peak torque / peak rating of the motors over the extreme boxes"),
    Objective("extreme_rms_torque_share", -1, "1", "largest shaft RMS torque / rated torque of the motors over the extreme boxes"),
    Objective("moving_mass_kg", -1, "kg", "mass of every moving body (all but the fixed pedestal), payload excluded"),
    Objective("grid_min_first_frequency_hz", +1, "Hz", "lowest first natural frequency of the loaded arm over the n x n workspace grid"),
    Objective("grid_min_in_plane_frequency_hz", +1, "Hz", "lowest in-plane natural frequency of the loaded arm over the n x n grid"),
    Objective("grid_min_lateral_frequency_hz", +1, "Hz", "lowest lateral natural frequency of the loaded arm over the n x n grid"),
    Objective("extreme_peak_residual_m", -1, "m", "largest peak |deflection| of A13 after the lower leg of the extreme boxes"),
)}
#: Every constraint: name -> what its violation is (<= 0 satisfied).
CONSTRAINTS = {
    "reach": "fraction of the pick and the corner boxes (place, above-place) out of the workspace",
    "ratings": "largest peak/peak-rating, RMS/rated, speed/max-speed of the motors, minus 1",
    "payload": "(box mass - rated_payload_kg) / rated_payload_kg",
}
#: The violation that marks a design that could not be evaluated (its error is recorded).
VALID = "valid"
_CYCLE_OBJECTIVES = ("extreme_cycles_per_hour", "extreme_peak_torque_share", "extreme_rms_torque_share", "extreme_peak_residual_m")


@dataclass(frozen=True)
class DesignPoint:
    """One design to evaluate: plain, picklable data (a block of an executor).

    Attributes:
        index: Its number in the search (0-based, in evaluation order).
        config: Configuration ``"A"``..``"D"``.
        params: Parameter overrides (SI units, angles in deg) on the shipped set.
        pattern: The pallet pattern.
        objectives, constraints: Names (:data:`OBJECTIVES`, :data:`CONSTRAINTS`).
        evaluation: The space's evaluation settings (:data:`cmrobot.design.space.EVALUATION_DEFAULTS`).
    """

    index: int
    config: str
    params: dict
    pattern: object
    objectives: tuple
    constraints: tuple
    evaluation: dict

    @property
    def label(self) -> str:
        """How a failure names the block."""
        return f"design {self.index} ({self.config})"


@dataclass(frozen=True)
class Evaluation:
    """The objectives and constraint violations of one design.

    Attributes:
        index: The design's number in the search.
        config: Configuration.
        params: The parameter overrides evaluated.
        objectives: name -> value in its natural unit and sense (NaN when penalised).
        violations: constraint name -> violation (<= 0 satisfied), plus ``valid`` (0, or 1
            when the design could not be evaluated).
        error: Why the design could not be evaluated ("" when it was).
        elapsed_s: Wall time of the evaluation [s].
    """

    index: int
    config: str
    params: dict
    objectives: dict
    violations: dict
    error: str = ""
    elapsed_s: float = field(default=0.0, compare=False)

    @property
    def feasible(self) -> bool:
        """Evaluated and every constraint satisfied."""
        return not self.error and all(v <= 0 for v in self.violations.values())

    def minimised(self, names) -> np.ndarray:
        """The objectives ``names`` in the minimised form (``-sense * value``; PENALTY when penalised)."""
        if self.error:
            return np.full(len(names), PENALTY)
        return np.array([-OBJECTIVES[n].sense * self.objectives[n] for n in names], dtype=float)

    def to_dict(self) -> dict:
        """JSON-ready (NaN as None)."""
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v

        return {"index": self.index, "config": self.config, "params": dict(self.params),
                "objectives": {k: clean(v) for k, v in self.objectives.items()},
                "violations": {k: clean(v) for k, v in self.violations.items()}, "feasible": self.feasible,
                "error": self.error, "elapsed_s": self.elapsed_s}

    @classmethod
    def from_dict(cls, data: dict) -> Evaluation:
        """The inverse of :meth:`to_dict` (None back to NaN)."""
        def num(v):
            return float("nan") if v is None else float(v)

        return cls(int(data["index"]), str(data["config"]), dict(data["params"]),
                   {k: num(v) for k, v in data["objectives"].items()}, {k: num(v) for k, v in data["violations"].items()},
                   str(data.get("error", "")), float(data.get("elapsed_s", 0.0)))


def extreme_boxes(pattern) -> list[int]:
    """Indices (place order) of the pattern's extreme boxes: the first and the last (one when
    the pattern has one box)."""
    return [0] if pattern.n_boxes == 1 else [0, pattern.n_boxes - 1]


def _corner_boxes(pattern) -> list[int]:
    """Indices (place order) of the pattern's corner boxes (up to 8)."""
    wanted = {(r, c, l) for r in {0, pattern.rows - 1} for c in {0, pattern.columns - 1} for l in {0, pattern.layers - 1}}
    return [k for k, index in enumerate(pattern.indices()) if index in wanted]


def _one_box(pattern, k: int):
    """Box ``k`` of ``pattern`` as a one-box pattern at exactly its place."""
    r, c, l = pattern.indices()[k]
    origin = pattern.box_centres_m()[k] - 0.5 * pattern.footprint_m  # its corner: the one grid rule, the pattern's
    return dataclasses.replace(pattern, name=f"{pattern.name}: box (row {r}, column {c}, layer {l})", pallet_origin_m=origin,
                               rows=1, columns=1, layers=1, yaw_rad=pattern.yaw_rad[k : k + 1], source="")


#: Reach fractions already solved in this process, by (kinematic digest, targets): a design
#: space that changes no length or angle of the linkage (sections, walls, masses, reducers)
#: asks the same inverse kinematics of every design, so it is solved once per linkage
#: (bounded: the oldest entry goes first).
_REACH: OrderedDict = OrderedDict()
#: Linkages :data:`_REACH` holds at most.
REACH_CACHE_SIZE = 256


def _reach_violation(robot, pattern) -> float:
    """Fraction of the pick and the corner boxes' place / above-place poses out of reach
    (from :data:`_REACH` when this linkage met these targets before)."""
    up = np.array([0.0, 0.0, pattern.approach_height_m])
    places = pattern.place_a13_m(robot.params)
    targets = [(pattern.pick_m, pattern.pick_yaw_rad), (pattern.pick_m + up, pattern.pick_yaw_rad)]
    for k in _corner_boxes(pattern):
        targets += [(places[k], float(pattern.yaw_rad[k])), (places[k] + up, float(pattern.yaw_rad[k]))]
    from cmrobot.rigid.kinematics import kinematic_digest

    key = (kinematic_digest(robot), np.array([[*t, yaw] for t, yaw in targets]).tobytes())
    if key in _REACH:
        _REACH.move_to_end(key)
        return _REACH[key]
    fraction = _solve_reach(robot, targets)
    _REACH[key] = fraction
    while len(_REACH) > REACH_CACHE_SIZE:
        _REACH.popitem(last=False)
    return fraction


def _solve_reach(robot, targets) -> float:
    """Fraction of ``targets`` [(position [m], yaw [rad])] the inverse kinematics cannot reach."""
    from cmrobot.errors import KinematicsError, WorkspaceError
    from cmrobot.rigid.kinematics import inverse_kinematics

    missed, guess = 0, None
    for target, yaw in targets:
        try:
            guess = inverse_kinematics(robot, target, yaw, host_guess_rad=guess, tol_m=1e-10).host_theta_rad
        except (KinematicsError, WorkspaceError):
            missed += 1
    return missed / len(targets)


def _moving_mass_kg(robot) -> float:
    """Mass of every body carried by a joint (the universe holds the fixed pedestal) [kg]."""
    model = robot.model
    return float(sum(model.inertias[i].mass for i in range(1, model.njoints)))


#: The grid frequency objectives, by the kind of mode each takes the minimum over (None: any).
_GRID_FREQUENCIES = {"grid_min_first_frequency_hz": None, "grid_min_in_plane_frequency_hz": "in-plane",
                     "grid_min_lateral_frequency_hz": "lateral"}
#: Modes analysed per grid pose when a kind is asked for, then more if a kind is missing (the
#: lowest in-plane and lateral modes were the first two in every case measured: D empty and
#: loaded, A loaded, 3e4-1e6 N m/rad; docs/design.md).
KIND_MODES = (6, 20)


def _grid_min_frequencies_hz(robot, n: int, names) -> dict:
    """The grid frequency objectives ``names`` (:data:`_GRID_FREQUENCIES`) [Hz]: the lowest
    natural frequency of each kind over the n x n host grid (theta1 = theta4 = 0)."""
    from cmrobot.dynamics.vibration import mode_kinds, natural_frequencies

    kinds = {_GRID_FREQUENCIES[name] for name in names} - {None}
    grid = robot.workspace.grid(n, n, kind="host")
    lowest, guess = dict.fromkeys(names, math.inf), None
    for i, j in grid.serpentine():
        pose = robot.solve(grid.host_theta_rad[i, j], host=True, guess=guess)
        guess = pose
        for n_modes in KIND_MODES if kinds else (1,):
            modes = natural_frequencies(robot, pose, n_modes=n_modes)
            node = modes.beam.end_node
            found = mode_kinds(modes.modal.modes_full[6 * node : 6 * node + 3], modes.modal.eigenvalues_rad2_s2,
                               float(pose.host_theta_rad[0])) if kinds else []
            if kinds <= set(found):
                break
        else:
            raise CMRobotError(f"configuration {robot.config}: no {sorted(kinds - set(found))} mode among the lowest "
                                f"{KIND_MODES[-1]} at host angles {np.degrees(pose.host_theta_rad).round(2).tolist()} deg; "
                                "the grid frequency of that kind is undefined for this design")
        for name in names:
            kind = _GRID_FREQUENCIES[name]
            f = modes.frequencies_hz[0] if kind is None else modes.frequencies_hz[found.index(kind)]
            lowest[name] = min(lowest[name], float(f))
    return lowest


def _cycle_measures(config: str, params: dict, pattern, evaluation: dict) -> dict:
    """Box times, motor loads and residuals of the extreme boxes' one-box cycles."""
    from cmrobot.motion.cycle import pallet_cycle

    times, shares_peak, rms2_t, spans, residuals, speeds = [], [], [], [], [], []
    for k in extreme_boxes(pattern):
        cycle = pallet_cycle(config, _one_box(pattern, k), params=params, payload_kg=evaluation["payload_kg"],
                             allow_overload=True, tolerance_m=evaluation["tolerance_m"], rate_hz=evaluation["rate_hz"],
                             n_modes=evaluation["n_modes"], residual_legs="lower", progress=False)
        motors = [cycle.motors[f"M{i}"] for i in range(1, 5)]
        span = float(cycle.t_s[-1] - cycle.t_s[0])
        times.append(float(cycle.box_time_s[0]))
        shares_peak.append(max(m["peak_torque_share"] for m in motors))
        rms2_t.append(np.array([m["shaft_rms_torque_nm"] ** 2 * span for m in motors]))
        spans.append(span)
        speeds.append(max(m["shaft_peak_speed_rad_s"] / m["max_speed_rad_s"] for m in motors))
        residuals.append(max(m.peak_residual_m for m in cycle.moves if m.leg == "lower"))
        rated = np.array([m["rated_torque_nm"] for m in motors])
    rms_share = float(np.max(np.sqrt(np.sum(rms2_t, axis=0) / np.sum(spans)) / rated))
    return {"extreme_cycles_per_hour": 3600.0 / float(np.mean(times)), "extreme_peak_torque_share": float(max(shares_peak)),
            "extreme_rms_torque_share": rms_share, "extreme_peak_residual_m": float(max(residuals)),
            "speed_share": float(max(speeds)), "mass_kg": float(cycle.payload_kg)}


def _shaped_cycles_per_hour(config: str, params: dict, pattern, mass_kg: float, evaluation: dict) -> float:
    """Boxes per hour of the extreme boxes with the scheduled shaper ``evaluation["shaper"]``
    (mode map of ``shaper_grid`` x ``shaper_grid`` host poses, empty and with the box)."""
    from cmrobot.shaping.comparison import compare_config

    strategy = f"scheduled_{evaluation['shaper']}"
    comparison = compare_config(config, pattern, params=params, payloads_kg=(0.0, mass_kg), tolerance_m=evaluation["tolerance_m"],
                                rate_hz=evaluation["rate_hz"], n_modes=evaluation["n_modes"], boxes="extremes",
                                grid=evaluation["shaper_grid"], strategies=(strategy,), allow_overload=True)
    return comparison.cycles_per_hour(strategy)


def evaluate_design(config: str, params: dict, pattern, *, objectives, constraints, evaluation: dict, index: int = 0) -> Evaluation:
    """The cheap evaluation of one design (module docstring); never raises for a bad design.

    Args:
        config: Configuration ``"A"``..``"D"``.
        params: Parameter overrides (SI units, angles in deg) on the shipped set.
        pattern: The pallet pattern (:func:`cmrobot.motion.pattern.load_pattern`).
        objectives, constraints: Names (:data:`OBJECTIVES`, :data:`CONSTRAINTS`).
        evaluation: The space's evaluation settings.
        index: The design's number in the search.

    Everything runs with the sections meshed at ``evaluation["section_elements_per_area"]``
    (:func:`cmrobot.fem.section_solver.section_mesh`; the library's default when absent): the
    robots, beam models and mode maps of another mesh are other cache entries.
    """
    from cmrobot.fem.section_solver import DEFAULT_ELEMENTS_PER_AREA, section_mesh

    started = time.perf_counter()
    with section_mesh(evaluation.get("section_elements_per_area", DEFAULT_ELEMENTS_PER_AREA)):
        values, violations, error = _measure(config, params, pattern, objectives, constraints, evaluation)
    if error is not None:
        return Evaluation(index, config, dict(params), {n: float("nan") for n in objectives}, violations, error,
                          time.perf_counter() - started)
    return Evaluation(index, config, dict(params), {n: values[n] for n in objectives}, violations, "",
                      time.perf_counter() - started)


def _measure(config: str, params: dict, pattern, objectives, constraints, evaluation: dict) -> tuple[dict, dict, str | None]:
    """``(objective values, violations, error)`` of one design (error None: evaluated)."""
    from cmrobot.rigid.cache import robot_for
    from cmrobot.rigid.payload import Payload

    violations = {name: float("nan") for name in constraints}
    values: dict = {}
    try:
        empty = robot_for(config, params)
        mass = pattern.box_mass_kg if evaluation["payload_kg"] is None else evaluation["payload_kg"]
        rated = float(empty.params["rated_payload_kg"])
        box = Payload(mass, box_m=tuple(pattern.box_m.tolist()), name="pallet box")
        loaded = robot_for(config, params, payload=box)
        if "payload" in constraints:
            violations["payload"] = (mass - rated) / rated
        if "reach" in constraints:
            violations["reach"] = _reach_violation(loaded, pattern)
            if violations["reach"] > 0:
                raise _OutOfReach(f"{violations['reach']:.3g} of the pick and corner poses out of the workspace")
        if "moving_mass_kg" in objectives:
            values["moving_mass_kg"] = _moving_mass_kg(empty)
        grid_names = [name for name in _GRID_FREQUENCIES if name in objectives]
        if grid_names:
            values.update(_grid_min_frequencies_hz(loaded, evaluation["frequency_grid"], grid_names))
        if "ratings" in constraints or any(n in objectives for n in _CYCLE_OBJECTIVES):
            cycle = _cycle_measures(config, params, pattern, evaluation)
            values.update({n: cycle[n] for n in _CYCLE_OBJECTIVES if n in objectives})
            if "ratings" in constraints:
                violations["ratings"] = max(cycle["extreme_peak_torque_share"], cycle["extreme_rms_torque_share"],
                                            cycle["speed_share"]) - 1.0
        if "extreme_shaped_cycles_per_hour" in objectives:
            values["extreme_shaped_cycles_per_hour"] = _shaped_cycles_per_hour(config, params, pattern, mass, evaluation)
        undefined = sorted(n for n in objectives if not math.isfinite(values[n]))
        if undefined:  # a NaN objective would sit on the Pareto front (nothing dominates it) and mislead the knee
            raise CMRobotError(f"objective(s) {undefined} are not finite for this design")
    except DESIGN_FAILURES as exc:  # a bad design, not a bug: anything else surfaces
        violations = {k: (1.0 if not math.isfinite(v) else float(v)) for k, v in violations.items()}  # not computed: 1
        violations[VALID] = 1.0
        return values, violations, f"{type(exc).__name__}: {exc}"
    violations[VALID] = 0.0
    return values, violations, None


class _OutOfReach(Exception):
    """Part of the pattern is out of the workspace (a penalised evaluation)."""


#: What makes a design a penalised evaluation: the project's own errors (a parameter set that
#: makes no robot, a closure that fails, a frame that is a mechanism, a pose out of the
#: workspace or unreachable, a box that never settles...), the FEM layer's mechanism (raised
#: below the project's translation) and the pattern out of reach. Anything else -- a
#: ``ValueError`` of numpy, a ``RuntimeError`` of Pinocchio, a ``TypeError`` -- is a bug and
#: propagates (the executor reports it as a failed block).
DESIGN_FAILURES = (CMRobotError, fem_errors.MechanismError, _OutOfReach)


def evaluate_point(point: DesignPoint) -> Evaluation:
    """:func:`evaluate_design` of a :class:`DesignPoint` (the function an executor runs)."""
    return evaluate_design(point.config, point.params, point.pattern, objectives=point.objectives,
                           constraints=point.constraints, evaluation=point.evaluation, index=point.index)
