"""The cheap evaluation against the full computations it stands for, and bad designs penalised."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cmrobot.design.evaluate import OBJECTIVES, PENALTY, evaluate_design, extreme_boxes
from cmrobot.motion.pattern import load_pattern

CONFIGURATIONS = ("A", "B", "C", "D")
EVALUATION = {"frequency_grid": 2, "tolerance_m": 1e-4, "rate_hz": 500.0, "n_modes": 20, "payload_kg": None}
CYCLE = ("extreme_cycles_per_hour", "extreme_peak_torque_share", "extreme_rms_torque_share", "extreme_peak_residual_m")


def _four_boxes():
    """The shipped pattern cut to 2 rows x 1 column x 2 layers: the full cycle stays affordable
    in a test, and its extreme boxes (0 and 3) are opposite corners as on the whole pallet."""
    p = load_pattern("pallet_4x3x4")
    return dataclasses.replace(p, rows=2, columns=1, layers=2, yaw_rad=p.yaw_rad[:4], name="pallet_4x3x4, 2x1x2")


@pytest.mark.parametrize("config", CONFIGURATIONS)
def test_the_extreme_boxes_are_the_full_cycles_boxes(config):
    """The cheap cycle objectives are the full cycle's numbers of the extreme boxes: the same
    legs, waits and loads (``pallet_cycle`` of the whole pattern, shipped designs A-D)."""
    from cmrobot.motion.cycle import pallet_cycle

    pattern = _four_boxes()
    cheap = evaluate_design(config, {}, pattern, objectives=CYCLE, constraints=("ratings",), evaluation=EVALUATION)
    assert not cheap.error
    full = pallet_cycle(config, pattern, residual_legs="lower", progress=False)
    boxes = extreme_boxes(pattern)
    assert boxes == [0, 3]
    # The box time of a box is the same in a one-box cycle as in the whole cycle up to the
    # inverse kinematics' closure (1e-10 m, warm-started from the previous box in the full
    # cycle, cold in the one-box one): 1e-8 relative covers it on boxes of ~3 s.
    np.testing.assert_allclose(cheap.objectives["extreme_cycles_per_hour"], 3600.0 / full.box_time_s[boxes].mean(), rtol=1e-8)
    # peaks and residuals over two of the boxes: bounded by the whole cycle's (a subset), to
    # the same closure round-off
    peak = max(m["peak_torque_share"] for m in full.motors.values())
    assert cheap.objectives["extreme_peak_torque_share"] <= peak * (1 + 1e-8)
    lower = [m.peak_residual_m for m in full.moves if m.leg == "lower"]
    np.testing.assert_allclose(cheap.objectives["extreme_peak_residual_m"], max(lower[0], lower[3]), rtol=1e-6)
    assert cheap.objectives["extreme_peak_residual_m"] <= max(lower) * (1 + 1e-6)


def test_the_grid_frequency_bounds_the_finer_grids_minimum():
    """The 2 x 2 grid's nodes are nodes of the 3 x 3 grid: its minimum is an upper bound of the
    finer minimum, reached exactly when the lowest frequency sits at a corner."""
    from cmrobot.dynamics.vibration import natural_frequencies
    from cmrobot.rigid.cache import robot_for
    from cmrobot.rigid.payload import Payload

    pattern = load_pattern("pallet_4x3x4")
    values = {}
    for n in (2, 3):
        e = evaluate_design("D", {}, pattern, objectives=("grid_min_first_frequency_hz", "moving_mass_kg"), constraints=(),
                            evaluation={**EVALUATION, "frequency_grid": n})
        values[n] = e.objectives["grid_min_first_frequency_hz"]
    assert values[2] >= values[3] * (1 - 1e-9)
    # independent: the corners solved cold, one by one, with the loaded robot
    robot = robot_for("D", {}, payload=Payload(pattern.box_mass_kg, box_m=tuple(pattern.box_m.tolist()), name="pallet box"))
    ws = robot.workspace
    corners = [min(natural_frequencies(robot, robot.solve([0.0, t2, t3, 0.0], host=True), n_modes=1).frequencies_hz[0] for t3 in
               (ws.host_lower_rad[2], ws.host_upper_rad[2])) for t2 in (ws.host_lower_rad[1], ws.host_upper_rad[1])]
    # the warm-started grid and the cold solves close the loops to 1e-10 m: frequencies to 1e-8
    np.testing.assert_allclose(values[2], min(corners), rtol=1e-8)


def test_the_moving_mass_grows_by_a_motor_s_added_mass():
    """Motor 3 rides on the arm: 1.5 kg more on it is 1.5 kg more moving mass; the pedestal's
    mass (fixed) is not counted."""
    import pinocchio as pin

    from cmrobot.rigid.cache import robot_for

    pattern = load_pattern("pallet_4x3x4")
    opts = {"objectives": ("moving_mass_kg", "grid_min_first_frequency_hz"), "constraints": (), "evaluation": EVALUATION}
    shipped = evaluate_design("D", {}, pattern, **opts).objectives["moving_mass_kg"]
    heavier = evaluate_design("D", {"motor3_mass_kg": 31.5}, pattern, **opts).objectives["moving_mass_kg"]
    np.testing.assert_allclose(heavier - shipped, 1.5, rtol=1e-12)
    model = robot_for("D").model
    # Pinocchio's total mass sums the bodies its joints carry; the pedestal, welded to the
    # world, is in the universe's inertia and not in it
    np.testing.assert_allclose(shipped, pin.computeTotalMass(model), rtol=1e-12)
    assert model.inertias[0].mass > 1.0


@pytest.mark.parametrize(("params", "why"), [
    ({"big_arm_wall_m": 0.09}, "too thick"),                # no robot: a tube wall thicker than its section
    ({"forearm_length_m": 0.9}, "out of the workspace"),    # the pallet out of reach
])
def test_an_invalid_design_is_a_penalised_evaluation(params, why):
    pattern = load_pattern("pallet_4x3x4")
    names = ("extreme_cycles_per_hour", "moving_mass_kg")
    e = evaluate_design("D", params, pattern, objectives=names, constraints=("reach", "ratings", "payload"), evaluation=EVALUATION)
    assert why in e.error and not e.feasible
    assert all(math.isnan(v) for v in e.objectives.values())
    np.testing.assert_array_equal(e.minimised(names), [PENALTY, PENALTY])
    assert e.violations["valid"] == 1.0 and e.violations["ratings"] == 1.0  # not computed: violated
    if why == "out of the workspace":  # what was computed is kept: the reach fraction, the payload's margin
        assert 0 < e.violations["reach"] <= 1 and e.violations["payload"] == -0.5  # 10 kg box, 20 kg rated
    else:
        assert e.violations["reach"] == 1.0 and e.violations["payload"] == 1.0


def test_a_design_with_a_nan_objective_is_penalised_not_feasible(monkeypatch):
    """A NaN objective (e.g. a moving mass the model cannot give) used to be a feasible
    evaluation: nothing dominates NaN, so it sat on the front and steered the knee."""
    from cmrobot.design import evaluate

    monkeypatch.setattr(evaluate, "_moving_mass_kg", lambda robot: float("nan"))
    e = evaluate_design("D", {}, load_pattern("pallet_4x3x4"), objectives=("moving_mass_kg", "grid_min_first_frequency_hz"),
                        constraints=("payload",), evaluation=EVALUATION)
    assert not e.feasible and "['moving_mass_kg'] are not finite" in e.error
    np.testing.assert_array_equal(e.minimised(("moving_mass_kg", "grid_min_first_frequency_hz")), [PENALTY, PENALTY])


def test_every_objective_states_its_unit_and_sense():
    for name, o in OBJECTIVES.items():
        assert o.sense in (-1, 1) and o.doc
        assert name.endswith({"1/h": "_per_hour", "1": "_share", "kg": "_kg", "Hz": "_hz", "m": "_m"}[o.unit])


@pytest.mark.parametrize("failure", ["closure", "mechanism", "fem mechanism"])
def test_the_named_failures_are_penalised_evaluations(monkeypatch, failure):
    from cmrobot.design import evaluate
    from cmrobot.errors import ClosureError, MechanismError
    from cmrobot.fem import errors as fem_errors

    error = {"closure": ClosureError("the loops did not close", 1e-3, (0.0, 0.1, 0.2, 0.0)), "mechanism": MechanismError("a mechanism"),
             "fem mechanism": fem_errors.MechanismError("a mechanism")}[failure]

    def fail(robot):
        raise error

    monkeypatch.setattr(evaluate, "_moving_mass_kg", fail)
    e = evaluate_design("D", {}, load_pattern("pallet_4x3x4"), objectives=("moving_mass_kg", "grid_min_first_frequency_hz"),
                        constraints=("payload",), evaluation=EVALUATION)
    assert not e.feasible and e.violations["valid"] == 1.0 and type(error).__name__ in e.error


@pytest.mark.parametrize("bug", [ValueError("a bug"), RuntimeError("a bug"), ZeroDivisionError("a bug"), TypeError("a bug")])
def test_anything_else_is_a_bug_and_surfaces(monkeypatch, bug):
    """A numpy ValueError or a Pinocchio RuntimeError is not a bad design: penalising it would
    hide a bug behind a quiet gap in the front."""
    from cmrobot.design import evaluate

    def fail(robot):
        raise bug

    monkeypatch.setattr(evaluate, "_moving_mass_kg", fail)
    with pytest.raises(type(bug), match="a bug"):
        evaluate_design("D", {}, load_pattern("pallet_4x3x4"), objectives=("moving_mass_kg", "grid_min_first_frequency_hz"),
                        constraints=("payload",), evaluation=EVALUATION)


def test_the_shaped_cycle_s_unshaped_baseline_is_the_extreme_boxes_cycle():
    """``extreme_shaped_cycles_per_hour`` comes from the shaping comparison's legs (its own
    planner of the pick-and-place legs); unshaped, that planner's box times are the one-box
    ``pallet_cycle``'s -- two code paths, the same boxes -- so the shaped figure differs from
    ``extreme_cycles_per_hour`` by the shaper alone (its delays and the shaped settle waits)."""
    from cmrobot.shaping.comparison import compare_config

    pattern = _four_boxes()
    settings = {**EVALUATION, "shaper": "zv", "shaper_grid": 3}
    e = evaluate_design("D", {}, pattern, objectives=("extreme_cycles_per_hour", "extreme_shaped_cycles_per_hour"),
                        constraints=(), evaluation=settings)
    assert not e.error
    comparison = compare_config("D", pattern, payloads_kg=(0.0, pattern.box_mass_kg), boxes="extremes", grid=3,
                                strategies=("scheduled_zv",), allow_overload=True)
    # the two planners close the loops to 1e-10 m from different warm starts: 1e-8 relative
    np.testing.assert_allclose(comparison.cycles_per_hour("unshaped"), e.objectives["extreme_cycles_per_hour"], rtol=1e-8)
    # the shaped box: the unshaped one, minus its settle waits, plus the shaper's delays and the shaped waits
    loaded = {s: [r for r in comparison.legs if r.strategy == s and r.leg == "lower"] for s in ("unshaped", "scheduled_zv")}
    mean_settle = {s: np.mean([r.settle_s for r in legs]) for s, legs in loaded.items()}
    shaped_box_s = (3600.0 / e.objectives["extreme_cycles_per_hour"] - mean_settle["unshaped"]
                    + comparison.delay_per_box_s["scheduled_zv"] + mean_settle["scheduled_zv"])
    np.testing.assert_allclose(e.objectives["extreme_shaped_cycles_per_hour"], 3600.0 / shaped_box_s, rtol=1e-8)
    assert comparison.delay_per_box_s["scheduled_zv"] > 0  # the shaper costs time on every leg


def test_the_reach_check_is_solved_once_per_linkage(monkeypatch):
    """Designs that change sections, walls or reducers share their linkage: the reach check's
    inverse kinematics is taken from the first, and is what solving it again gives; a design
    with another link length is solved afresh."""
    from cmrobot.design import evaluate
    from cmrobot.rigid.cache import robot_for
    from cmrobot.rigid.kinematics import kinematic_digest
    from cmrobot.rigid.payload import Payload

    pattern = load_pattern("pallet_4x3x4")
    box = Payload(pattern.box_mass_kg, box_m=tuple(pattern.box_m.tolist()), name="pallet box")
    shipped = robot_for("D", {}, payload=box)
    thicker = robot_for("D", {"big_arm_h_m": 0.15, "forearm_wall_m": 0.009, "reducer_stiffness_nm_per_rad": 5e5}, payload=box)
    longer = robot_for("D", {"forearm_length_m": 0.9}, payload=box)
    assert kinematic_digest(shipped) == kinematic_digest(thicker)
    assert kinematic_digest(shipped) != kinematic_digest(longer)
    assert kinematic_digest(shipped) != kinematic_digest(robot_for("C", {}, payload=box))
    monkeypatch.setattr(evaluate, "_REACH", evaluate.OrderedDict())
    solved = []
    real = evaluate._solve_reach
    monkeypatch.setattr(evaluate, "_solve_reach", lambda robot, targets: solved.append(robot) or real(robot, targets))
    first = evaluate._reach_violation(shipped, pattern)
    cached = evaluate._reach_violation(thicker, pattern)
    assert solved == [shipped] and cached == first == 0.0
    assert evaluate._reach_violation(longer, pattern) > 0 and solved == [shipped, longer]
    monkeypatch.setattr(evaluate, "_REACH", evaluate.OrderedDict())  # afresh: the same fraction as the cached one
    assert evaluate._reach_violation(thicker, pattern) == cached and solved[-1] is thicker


def test_a_coarser_section_mesh_costs_the_objectives_little_and_leaks_into_nothing():
    """``section_elements_per_area: 100`` (a third of the section time) against the library's
    400, on the shipped D and the corners of the shipped space. Areas and second moments are
    exact polygon integrals on any mesh, so masses, rigid torques and bending stiffness do not
    move; J and the shear areas move by < 5e-3 (tests/fem), and they carry a share of the first
    modes' strain energy: a frequency moves by less than half that, 2.5e-3. The cycles per hour:
    a settle wait is the last instant the residual's envelope exceeds the tolerance, and D's
    envelope ripples at the beat of its first and third modes (13.0 / 31.6 Hz: 54 ms; the last
    box's 12.9 / 34.6 Hz: 46 ms), its peaks 4.5-6 % apart. The mesh moves the envelope by up to
    ~0.3 % (0.27 % at box 0's peak near the crossing, with either engine's modes): the wait
    moves continuously by that over the envelope's decay, ~2 ms (1.1-2.1 ms at tolerances
    0.99-1.01e-4 m, ~3e-4 of the objective; 1e-3 with margin), and where a ripple peak sits
    within those 0.3 % of the tolerance it flips across it and the wait jumps by up to one
    ripple period: 54 ms of the two extreme boxes' 2 x 3.74 s, 7.2e-3 more. Measured: with the
    modes drifting along the path between their sets the shipped D 3.0e-4 (box 0's peak at
    0.71 s 1.0031 / 1.0058 of the tolerance, coarse / fine: 0.3 % from a flip); with them
    drifting in time (a first version) it flipped, 3.7e-3 (0.9984 / 1.0011; the waits 0.685 /
    0.713 s); piecewise constant, 1.0042 / 1.0069 (2.7e-4), and at a tolerance 0.5 % looser
    that engine flips the same way (4.0e-3); the corners' envelopes fall without a ripple at
    their crossings (7e-6, 3e-5)."""
    from cmrobot.design import load_space

    space = load_space("d_sections_reducers")
    pattern = load_pattern("pallet_4x3x4")
    options = {"objectives": space.objectives, "constraints": space.constraints}
    fine_settings = {**space.evaluation, "section_elements_per_area": 400}
    coarse_settings = {**space.evaluation, "section_elements_per_area": 100}
    from cmrobot.rigid.cache import ROBOTS

    for _, params in [space.decode(space.lower), space.decode(space.upper), ("D", {})]:
        coarse = evaluate_design("D", params, pattern, evaluation=coarse_settings, **options)  # first: its robots cached
        fine = evaluate_design("D", params, pattern, evaluation=fine_settings, **options)
        assert not fine.error and not coarse.error
        assert coarse.objectives["moving_mass_kg"] == fine.objectives["moving_mass_kg"]
        assert coarse.objectives["extreme_peak_torque_share"] == fine.objectives["extreme_peak_torque_share"]
        np.testing.assert_allclose(coarse.objectives["grid_min_first_frequency_hz"], fine.objectives["grid_min_first_frequency_hz"],
                                   rtol=2.5e-3)
        np.testing.assert_allclose(coarse.objectives["extreme_cycles_per_hour"], fine.objectives["extreme_cycles_per_hour"],
                                   rtol=1e-3 + 0.054 / (2 * 3.74))  # the continuous part, plus one ripple of the envelope (docstring)
        # the coarse robots and beam models stayed with their mesh: the fine evaluation after them is a fresh one's
        ROBOTS.clear()
        assert evaluate_design("D", params, pattern, evaluation=fine_settings, **options).objectives == fine.objectives
        assert coarse.objectives != fine.objectives  # (so the line above could tell them apart)
