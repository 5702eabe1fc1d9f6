"""Legs that follow each other without a pause (a pallet cycle's lift, travel and lower): the
leg-by-leg flexible response, each leg started from the vibration the one before left
(``flexible_response(..., initial=)``), against one continuous simulation of the legs joined
into one move; and the cycle's settle wait is that of the chained response."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import cmrobot
from cmrobot.errors import InputError
from cmrobot.motion import Trajectory, point_to_point
from cmrobot.motion import flexible as flex
from cmrobot.rigid.payload import Payload

from .conftest import response_on_poses

BOX = Payload(20.0, box_m=(0.4, 0.3, 0.25))
#: A fast traverse that rings (0.3-0.7 mm residual) and a short lower leg right after it.
START, ABOVE = np.radians([0, 0, 30, -20]), np.radians([60, 30, 60, 30])
PLACE = ABOVE + np.radians([0, 3, -3, 0])
#: Sets of modes every this many samples (the same grid in both computations).
EVERY = 10


@functools.cache
def _robot(config: str):
    return cmrobot.load(config, payload=BOX)


def _legs(config: str) -> tuple[Trajectory, Trajectory]:
    """The traverse and the lower leg (Ruckig: zero acceleration at both ends, so that joining
    them samples the same motion), each on its uniform grid."""
    robot = _robot(config)
    travel = flex._uniform(point_to_point(robot, START, ABOVE, host=True, rate_hz=1000.0))
    lower = flex._uniform(point_to_point(robot, ABOVE, PLACE, host=True, rate_hz=1000.0))
    return travel, lower


def _joined(a: Trajectory, b: Trajectory) -> Trajectory:
    """``a`` then ``b`` as one move (b's first sample, the same pose at rest as a's last, dropped)."""
    dt = float(a.t_s[1] - a.t_s[0])
    parts = [np.concatenate([x, y[1:]]) for x, y in ((a.theta_rad, b.theta_rad), (a.theta_dot_rad_s, b.theta_dot_rad_s),
                                                      (a.theta_ddot_rad_s2, b.theta_ddot_rad_s2))]
    return Trajectory(a.config, dt * np.arange(parts[0].shape[0]), *parts)


def _grid(last: int) -> list[int]:
    return sorted({*range(0, last, EVERY), last})


@pytest.mark.parametrize("config", ["A", "D"])
def test_the_chained_legs_are_one_continuous_simulation(config):
    """Leg by leg with the traverse's vibration carried into the lower leg against the joined
    move in one run, on the same grid of modes (the junction a pose of both): the same
    equations but for the change of basis at the junction (the lower leg's first modes by
    Lanczos, the joined run's by a Ritz update: the same subspace to ~1e-8 on omega^2) --
    1e-4 of the peak. Started from rest instead (what the cycle did), the lower leg misses
    the traverse's ringing: ~45 % of its own peak off (measured), and its settle time with it
    (A: 0.86 s from rest, 2.74 s chained)."""
    robot = _robot(config)
    travel, lower = _legs(config)
    n0 = travel.n_samples - 1
    whole = response_on_poses(robot, _joined(travel, lower), _grid(n0) + [n0 + p for p in _grid(lower.n_samples - 1)[1:]])
    first = response_on_poses(robot, travel, _grid(n0))
    chained = response_on_poses(robot, lower, _grid(lower.n_samples - 1), initial=first.final_state)
    rest = response_on_poses(robot, lower, _grid(lower.n_samples - 1))
    peak = np.abs(whole.deflection_m).max()
    assert first.peak_residual_m > 3e-4  # the traverse rings: > 0.3 mm
    np.testing.assert_allclose(first.deflection_m[: n0 + 1], whole.deflection_m[: n0 + 1], rtol=0, atol=1e-4 * peak)
    after = whole.deflection_m[n0 : n0 + chained.t_s.size]
    np.testing.assert_allclose(chained.deflection_m[: after.shape[0]], after, rtol=0, atol=1e-4 * peak)
    np.testing.assert_allclose(chained.settle_s, whole.settle_s, rtol=0, atol=2e-3)  # two samples of the record (1 ms)
    gap = np.abs(rest.deflection_m[: after.shape[0]] - after).max()
    assert gap > 0.3 * np.abs(after).max()  # the gap the chain closes, against the lower leg's own peak


def test_a_carried_vibration_decays_through_a_dwell_as_a_held_pose_does():
    """The traverse's vibration carried through a 0.3 s dwell analytically (ModalState.decayed)
    against the same dwell simulated as a held pose (300 still samples) from it: the same
    exact propagator over one step or 300; what differs is each run's change of modes half-way
    to its last sample, the same pose's modes by a Ritz update (the highest modes' shapes to
    ~1e-7; measured 1.3e-7 of the peak): 1e-6."""
    robot = _robot("D")
    travel, _ = _legs("D")
    first = flex.flexible_response(robot, travel, residual_s=0.5)
    theta = travel.theta_rad[-1]
    t = np.arange(301) * 1e-3
    still = Trajectory("D", t, np.tile(theta, (t.size, 1)), np.zeros((t.size, 4)), np.zeros((t.size, 4)))
    held = flex.flexible_response(robot, still, residual_s=0.5, initial=first.final_state)
    then = flex.flexible_response(robot, still, residual_s=0.5, initial=first.final_state.decayed(0.3))
    peak = np.abs(held.deflection_m).max()
    assert peak > 1e-4
    np.testing.assert_allclose(then.deflection_m[:200], held.deflection_m[300:500], rtol=0, atol=1e-6 * peak)


def test_a_vibration_carried_to_another_pose_is_refused():
    robot = _robot("D")
    travel, lower = _legs("D")
    first = flex.flexible_response(robot, travel, residual_s=0.1)
    with pytest.raises(InputError, match="another pose"):
        flex.flexible_response(robot, travel, residual_s=0.1, initial=first.final_state)
    with pytest.raises(InputError, match="final_state"):
        flex.flexible_response(robot, lower, residual_s=0.1, initial="rest")


def test_a_recurring_leg_reuses_its_loads_and_modes_from_another_vibration():
    """A leg flown again from another vibration (a pallet cycle's lift and approach, every box)
    with ``reuse=`` its first response (from rest): the loads and sets of modes taken as they
    are, only the integration from the new start. Against the leg computed afresh from that
    vibration: the same equations on the same subspaces, but the afresh run's modes come from
    the traverse's end modes (its first set reused, the others Ritz updates from it) and the
    reused ones from a Lanczos start -- the Ritz bases' difference, ~1e-10 on the lowest
    omega^2 and ~5e-6 on the highest used (see test_flexible's Ritz test); measured 1.5e-9 of
    the peak (settling times 8e-11 s apart): 1e-6. Reused from a structure it cannot take the first modes of (the payload
    changed at the start: a fresh Lanczos both ways), the result is the afresh one exactly."""
    robot = _robot("D")
    travel, lower = _legs("D")
    state = flex.flexible_response(robot, travel, residual_s=0.1).final_state
    first = flex.flexible_response(robot, lower)
    afresh = flex.flexible_response(robot, lower, initial=state)
    again = flex.flexible_response(robot, lower, initial=state, reuse=first)
    assert again.settings["stage_poses"] == first.settings["stage_poses"] and again.loads is first.loads
    peak = np.abs(afresh.deflection_m).max()
    assert peak > 1e-4 and abs(afresh.settle_s - first.settle_s) > 0.1  # the vibration carried in matters
    n = min(afresh.t_s.size, again.t_s.size)
    np.testing.assert_allclose(again.deflection_m[:n], afresh.deflection_m[:n], rtol=0, atol=1e-6 * peak)
    np.testing.assert_allclose(again.settle_s, afresh.settle_s, rtol=0, atol=1e-6)  # the envelope's crossing, interpolated
    empty = cmrobot.load("D")  # the empty arm's vibration at the leg's start: its first modes by Lanczos either way
    empty_state = flex.flexible_response(empty, travel, residual_s=0.1).final_state
    exact = [flex.flexible_response(robot, lower, initial=empty_state, reuse=r) for r in (None, first)]
    np.testing.assert_array_equal(exact[1].deflection_m, exact[0].deflection_m)


def test_reuse_of_another_move_or_robot_is_refused():
    robot = _robot("D")
    travel, lower = _legs("D")
    first = flex.flexible_response(robot, lower, residual_s=0.1)
    with pytest.raises(InputError, match="another move"):
        flex.flexible_response(robot, travel, residual_s=0.1, reuse=first)
    with pytest.raises(InputError, match="another robot"):
        flex.flexible_response(cmrobot.load("D"), lower, residual_s=0.1, reuse=first)
    with pytest.raises(InputError, match="other settings"):
        flex.flexible_response(robot, lower, residual_s=0.1, n_modes=12, reuse=first)
    with pytest.raises(InputError, match="must be a FlexibleResponse"):
        flex.flexible_response(robot, lower, residual_s=0.1, reuse="first")
