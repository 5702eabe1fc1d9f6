"""Why a stiffer reducer can give configuration D a *worse* cycle (docs/design.md, "A stiffer
reducer is not always better"): physics of the move, not a defect of the engine or a cache.

The last box of the shipped pattern (10 kg) is lowered 20 mm in 0.172 s. Raising the reducer
stiffness from 1e5 to 3e5 N m/rad moves the loaded arm's first in-plane mode (the one the
reducers carry) from 12.88 to 16.36 Hz, away from a zero of that leg's acceleration spectrum
near 12.3 Hz, and the leg's residual grows 6.3 x. Guarded here: (1) the growth is the direct
Newmark integration's as well (the independent reference of tests/motion/test_flexible.py),
(2) the spectrum of the leg's acceleration predicts it without any beam model, (3) the
caches on the way tell the two stiffnesses apart (a stale hit would give either number to
both).
"""

from __future__ import annotations

import functools

import numpy as np

import cmrobot
from cmrobot.design.evaluate import _one_box
from cmrobot.dynamics.vibration import mode_kinds, natural_frequencies
from cmrobot.motion.cartesian import cartesian_segment
from cmrobot.motion.cycle import _cycle_robots, _Legs
from cmrobot.motion.flexible import flexible_response, newmark_along_path
from cmrobot.motion.limits import drive_limits
from cmrobot.motion.pattern import load_pattern, solve_pattern
from cmrobot.motion.trajectory import Trajectory
from cmrobot.rigid.cache import robot_for
from cmrobot.rigid.kinematics import forward_kinematics
from cmrobot.rigid.payload import Payload

#: The shipped stiffness and the stiffer one of the design study [N m/rad].
SHIPPED, STIFFER = 1.0e5, 3.0e5
#: Residual record after the leg [s]: the peak residual is in its first periods (>= 2 periods
#: of the 12.9 Hz mode), so the Newmark reference stays cheap.
RECORD_S = 0.3
#: The engine's documented budget against the direct Newmark integration with K(t), M(t):
#: 1 % of the record's peak (tests/motion/test_flexible.py, flexible.STRUCTURE_TOLERANCE).
BUDGET = 0.01


def _pattern():
    return load_pattern("pallet_4x3x4")


def _box(pattern) -> Payload:
    return Payload(pattern.box_mass_kg, box_m=tuple(pattern.box_m.tolist()), name="pallet box")


def _lower_leg(robot, pattern):
    """The last box's lower leg as the pallet cycle plans it (cycle.py's settings: 7 IK
    points, 30 toppra grid points, 500 Hz, the drives' limits)."""
    _, _, places = solve_pattern(robot, _one_box(pattern, pattern.n_boxes - 1))
    place = places[0]
    return cartesian_segment(robot, place.above_m, place.place_m, yaw_rad=place.yaw_rad, host_guess_rad=place.above_host_rad,
                             waypoints=7, gridpoints=30, rate_hz=500.0, limits=drive_limits(robot.params))


@functools.cache
def _responses(stiffness_nm_per_rad: float):
    """(robot, leg, engine response from rest, Newmark along the path) at one stiffness."""
    pattern = _pattern()
    robot = robot_for("D", {"reducer_stiffness_nm_per_rad": stiffness_nm_per_rad}, payload=_box(pattern))
    leg = _lower_leg(robot, pattern)
    response = flexible_response(robot, leg, n_modes=20, residual_s=RECORD_S)
    return robot, leg, response, newmark_along_path(response)


def _residual_peak_m(response, deflection_m) -> float:
    after = response.t_s >= response.move_end_s - 1e-12
    return float(np.linalg.norm(deflection_m[after], axis=1).max())


def _first_in_plane_hz(robot, leg) -> float:
    modes = natural_frequencies(robot, robot.solve(leg.theta_rad[-1]), n_modes=4)
    node = modes.beam.end_node
    kinds = mode_kinds(modes.modal.modes_full[6 * node : 6 * node + 3], modes.modal.eigenvalues_rad2_s2, float(leg.theta_rad[-1, 0]))
    return float(modes.frequencies_hz[kinds.index("in-plane")])


def test_the_stiffer_reducer_rings_more_after_the_lower_leg_in_the_newmark_reference_too():
    """The same leg (the kinematics do not depend on the reducer) rings 6.3 x more at 3e5 than
    at 1e5 N m/rad, by the modal engine and by the direct Newmark integration of the full beam
    model with K(t), M(t) re-assembled at every sample. Each history is within the engine's
    budget (1 % of its record's peak; measured 0.53 % and 0.74 %). The ratio's bound is that
    budget carried to the two residual peaks: 1 % of the record peak is 7.2 % of the small
    (1e5) residual and 1.1 % of the large one, so 8 % (measured 0.09 %)."""
    _, leg_shipped, shipped, ref_shipped = _responses(SHIPPED)
    _, leg_stiffer, stiffer, ref_stiffer = _responses(STIFFER)
    np.testing.assert_array_equal(leg_shipped.theta_rad, leg_stiffer.theta_rad)
    bound = 0.0
    for response, reference in ((shipped, ref_shipped), (stiffer, ref_stiffer)):
        peak = float(np.abs(reference).max())
        np.testing.assert_allclose(response.deflection_m, reference, rtol=0, atol=BUDGET * peak)
        bound += BUDGET * peak / _residual_peak_m(response, reference)
    engine_ratio = _residual_peak_m(stiffer, stiffer.deflection_m) / _residual_peak_m(shipped, shipped.deflection_m)
    newmark_ratio = _residual_peak_m(stiffer, ref_stiffer) / _residual_peak_m(shipped, ref_shipped)
    assert bound < 0.085
    np.testing.assert_allclose(engine_ratio, newmark_ratio, rtol=bound)
    assert newmark_ratio > 4.0  # the finding itself: measured 6.26


def test_the_legs_acceleration_spectrum_predicts_the_growth():
    """Without any beam model: the undamped residual of a mode at f after a rest-to-rest
    move is |int a(t) exp(i 2 pi f t) dt| / (2 pi f) per unit participation, a(t) A13's
    vertical acceleration (the leg is a straight vertical line). The leg's spectrum has a
    zero near 12.3 Hz; the shipped reducer's in-plane mode (12.88 Hz) sits beside it, the
    stiffer one's (16.36 Hz) does not: the spectrum grows 7.2 x between them, the engine's
    residual 6.3 x. The bound, 25 %, covers what the one-mode picture leaves out: the
    mode's participation changes with the stiffness (its shape does), the damping over the
    leg (1.1 % of critical, 2 periods) and the other modes (34.6 / 48.5 Hz: 0.01 mm)."""
    robot_shipped, leg, shipped, _ = _responses(SHIPPED)
    robot_stiffer, _, stiffer, _ = _responses(STIFFER)
    t = leg.t_s
    z = np.array([forward_kinematics(robot_shipped, theta).position_m[2] for theta in leg.theta_rad])
    dt = float(t[1] - t[0])
    a_z = np.gradient(np.gradient(z, dt), dt)  # [m/s^2]; the 500 Hz samples resolve a 12-16 Hz spectrum

    def residual_m(f_hz: float) -> float:
        w = 2 * np.pi * f_hz
        return float(np.abs(np.trapezoid(a_z * np.exp(1j * w * (t - t[0])), t)) / w)

    f_shipped, f_stiffer = _first_in_plane_hz(robot_shipped, leg), _first_in_plane_hz(robot_stiffer, leg)
    np.testing.assert_allclose([f_shipped, f_stiffer], [12.88, 16.36], atol=0.01)  # the docs' numbers (2 decimals)
    grid = np.arange(8.0, 20.0, 0.05)
    notch = float(grid[np.argmin([residual_m(f) for f in grid])])
    assert abs(notch - f_shipped) < 1.0 < abs(notch - f_stiffer)
    spectral_ratio = residual_m(f_stiffer) / residual_m(f_shipped)
    engine_ratio = _residual_peak_m(stiffer, stiffer.deflection_m) / _residual_peak_m(shipped, shipped.deflection_m)
    np.testing.assert_allclose(spectral_ratio, engine_ratio, rtol=0.25)


def test_the_caches_tell_the_reducer_stiffnesses_apart():
    """A response through the process caches (robot cache, beam engine per robot, inverse
    dynamics engine per robot), asked after the other stiffness's, is that of a robot built
    outside every cache, to the bit, and the robot cache's keys differ. (That the reach check's
    kinematic digest leaves the reducer out, as it must, is tests/design/test_evaluate.py's.)"""
    from cmrobot.rigid.cache import robot_key

    pattern = _pattern()
    for stiffness in (STIFFER, SHIPPED):  # the other order from the tests above (their responses are cached)
        cached = _responses(stiffness)[2]
        fresh_robot = cmrobot.load("D", payload=_box(pattern), allow_overload=True, reducer_stiffness_nm_per_rad=stiffness)
        fresh = flexible_response(fresh_robot, _lower_leg(fresh_robot, pattern), n_modes=20, residual_s=RECORD_S)
        np.testing.assert_array_equal(cached.deflection_m, fresh.deflection_m)
        np.testing.assert_array_equal(cached.frequencies_hz, fresh.frequencies_hz)
    shipped, stiffer = _responses(SHIPPED)[0], _responses(STIFFER)[0]
    assert robot_key("D", shipped.params) != robot_key("D", stiffer.params)


def test_the_grid_frequency_objectives_by_kind():
    """``grid_min_in_plane_frequency_hz`` / ``grid_min_lateral_frequency_hz`` say which kind of
    mode ``grid_min_first_frequency_hz`` is (D, the 10 kg box, 2 x 2 grid): the lateral minimum
    does not move with the reducer (no reducer strain energy: equal to 1e-8 relative, the
    eigen-solver's convergence, EIGEN_RTOL 1e-9, with margin), the in-plane one rises with it;
    the first frequency (its own one-mode analysis) is the lower of the two to the same
    1e-8: in-plane at 1e5, lateral at 3e5 -- the plateau of docs/design.md."""
    from cmrobot.design.evaluate import OBJECTIVES, evaluate_design
    from cmrobot.design.space import EVALUATION_DEFAULTS

    names = ("grid_min_first_frequency_hz", "grid_min_in_plane_frequency_hz", "grid_min_lateral_frequency_hz")
    assert all(OBJECTIVES[n].unit == "Hz" and OBJECTIVES[n].sense == 1 for n in names)
    evaluation = {**EVALUATION_DEFAULTS, "frequency_grid": 2}
    by_kind, first = {}, {}
    for stiffness in (SHIPPED, STIFFER):
        params = {"reducer_stiffness_nm_per_rad": stiffness}
        e = evaluate_design("D", params, _pattern(), objectives=names[1:], constraints=(), evaluation=evaluation)
        alone = evaluate_design("D", params, _pattern(), objectives=names[:1], constraints=(), evaluation=evaluation)
        assert not e.error and not alone.error
        by_kind[stiffness] = e.objectives
        first[stiffness] = alone.objectives[names[0]]
    np.testing.assert_allclose(by_kind[STIFFER][names[2]], by_kind[SHIPPED][names[2]], rtol=1e-8)
    assert by_kind[STIFFER][names[1]] > by_kind[SHIPPED][names[1]] + 2.0  # 12.64 -> 15.56 Hz
    np.testing.assert_allclose(first[SHIPPED], by_kind[SHIPPED][names[1]], rtol=1e-8)
    np.testing.assert_allclose(first[STIFFER], by_kind[STIFFER][names[2]], rtol=1e-8)


def _loaded_chain():
    """(robot, the last box's lift -> travel -> lower as one move): D at the shipped reducer,
    the legs planned as the pallet cycle plans them (500 Hz), joined end to start (each leg's
    shorter last step, at rest, taken as a full one, as the flexible response takes it)."""
    pattern = _pattern()
    _, empty, loaded = _cycle_robots("D", pattern, params=None, payload_kg=None, allow_overload=False)
    pick, above_pick, places = solve_pattern(loaded, _one_box(pattern, pattern.n_boxes - 1))
    place = places[0]
    legs = _Legs(loaded, empty, rate_hz=500.0, tolerance_m=1e-4, n_modes=20, residual_legs="lower", waypoints=7, gridpoints=30)
    up = np.array([0.0, 0.0, pattern.approach_height_m])
    parts = [legs.plan("cartesian", True, pattern.pick_m, pattern.pick_m + up, pick, above_pick, pattern.pick_yaw_rad)[0],
             legs.plan("ptp", True, None, None, above_pick, place.above_host_rad, None)[0],
             legs.plan("cartesian", True, place.above_m, place.place_m, place.above_host_rad, None, place.yaw_rad)[0]]
    joined = [np.vstack([getattr(parts[0], a)] + [getattr(p, a)[1:] for p in parts[1:]])
              for a in ("theta_rad", "theta_dot_rad_s", "theta_ddot_rad_s2")]
    t = np.arange(joined[0].shape[0]) / 500.0
    assert t[-1] > 1.2  # the 0.97 s travel between the 0.15 / 0.17 s vertical legs
    return loaded, Trajectory("D", t, *joined)


def test_a_long_leg_carrying_ringing_is_within_the_budget_of_the_newmark_reference():
    """The loaded chain lift -> 1 s travel -> lower of the last box (docs/verification.md,
    Motion): the lift's ringing is carried through the travel, whose structure changes only
    0.5-1.7 % (the structure rule alone: 4 sets of modes) while the frequencies drift (the
    lateral 15.5 Hz mode 0.2-0.5 %, the 33 Hz one 10 %), and the phase of the ringing with
    them. The engine lets each set's modes drift toward the paired modes of its neighbours
    (frequencies, loads, output: move_response._drifting) and refreshes them where the phase
    left on that drift, second order in the sets' spacing (flexible.PHASE_TOLERANCE_RAD),
    would exceed the tolerance: the whole record within the engine's budget against the
    direct Newmark integration with K(t), M(t) re-assembled at every sample, 1 % of the
    record's peak (measured 0.18 % on 17 sets; 0.34 % drifting in time), on at most half the sets the first-order
    rule needed for it (piecewise-constant modes, refreshed on |delta omega| dt / 4: 0.21 % on
    58 sets; on these 17 sets 2.16 %; the structure rule alone 2.57 % on 4)."""
    robot, chain = _loaded_chain()
    response = flexible_response(robot, chain, n_modes=20, residual_s=RECORD_S)
    assert len(response.settings["stage_poses"]) <= 58 // 2
    reference = newmark_along_path(response)
    peak = float(np.abs(reference).max())
    np.testing.assert_allclose(response.deflection_m, reference, rtol=0, atol=BUDGET * peak)
