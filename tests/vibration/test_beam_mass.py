"""The beam model carries every mass of the rigid model (cross-layer invariants).

Pinocchio merges a link on a fixed joint into its parent body; the first release read
the motors' and the gripper's mass from the (empty) link frames and left ~36 kg out of
the beam model. These tests compare the two layers at several poses of every
configuration: total mass, the rigid-body moments of inertia about world z and x, and
the sign of every motor mass's effect on the first in-plane frequency.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import cmrobot
from cmrobot.bridge.beam_model import build_beam_model
from cmrobot.dynamics.vibration import natural_frequencies
from cmrobot.inertia.composite import composite_inertia
from cmrobot.rigid.payload import Payload

#: Host poses [deg]: the pose of the paper's Section VI, workspace corners, a yawed pose.
POSES_DEG = [(0, 10, 40, 0), (0, -7.49, 18.03, 0), (0, 37.4, 70, 0), (35, 20, 50, 25)]


def _beam_mass_kg(frame) -> float:
    """Element rho A L plus the lumped bodies."""
    elements = sum(e.properties.rho_kgm3 * e.properties.area_m2 * e.length_m for e in frame.elements)
    return elements + sum(m.mass_kg for m in frame.masses)


def _rigid_rotation(frame, axis) -> np.ndarray:
    """Full-DOF field of a unit rigid rotation about ``axis`` through the world origin."""
    axis = np.asarray(axis, float)
    u = np.zeros(6 * frame.n_nodes)
    for node in frame.nodes:
        u[6 * node.index : 6 * node.index + 3] = np.cross(axis, node.xyz_m)
        u[6 * node.index + 3 : 6 * node.index + 6] = axis
    return u


@pytest.mark.parametrize("host_deg", POSES_DEG)
def test_beam_model_weighs_what_the_pinocchio_bodies_above_the_clamp_weigh(any_robot, host_deg):
    pose = any_robot.solve(np.radians(host_deg), host=True)
    beam = build_beam_model(any_robot, pose)
    model = any_robot.model
    moving_kg = sum(model.inertias[j].mass for j in range(1, model.njoints))  # joint 0: the fixed base
    # both sides sum the same rho*A*L and motor masses in another order: round-off only
    np.testing.assert_allclose(_beam_mass_kg(beam.frame), moving_kg, rtol=1e-9)


@pytest.mark.parametrize("host_deg", POSES_DEG)
def test_beam_mass_matrix_reproduces_the_composite_inertia_about_world_z_and_x(any_robot, host_deg):
    """r^T M r for a rigid rotation r equals Jz (Jx) of the moving bodies.

    Tolerance: the consistent Timoshenko mass matrix with rotary (rho I) and polar
    torsional (rho Ip) inertia integrates a straight prism's rigid-body kinetic energy
    exactly, and eccentric bodies carry their offset, so the line idealisation of the
    links loses nothing for rigid motion; what is left is round-off on ~1e2 kg m^2 sums
    of ~1e3 terms, 1e-10 relative.
    """
    pose = any_robot.solve(np.radians(host_deg), host=True)
    beam = build_beam_model(any_robot, pose)
    system = beam.frame.assemble(check=False)
    inertia = composite_inertia(any_robot, pose, include_fixed=False)
    for axis, expected in (((0, 0, 1), inertia.Jz_kgm2), ((1, 0, 0), inertia.Jx_kgm2)):
        u = _rigid_rotation(beam.frame, axis)
        np.testing.assert_allclose(u @ (system.mass_full @ u), expected, rtol=1e-10)


#: A box with an off-centre centre of mass (the beam model must carry its offset and its own
#: rotary inertia, not a point mass on A13).
BOX = Payload(15.0, box_m=(0.40, 0.30, 0.25), offset_m=(0.05, -0.03, -0.20))


@functools.cache
def _loaded(config: str):
    return cmrobot.load(config, payload=BOX)


@pytest.mark.parametrize("config", list(cmrobot.CONFIGURATIONS))
@pytest.mark.parametrize("host_deg", POSES_DEG)
def test_with_a_payload_the_beam_model_carries_the_mass_and_inertia_pinocchio_has(config, host_deg):
    """The payload is a lumped body on A13's node with its offset: total mass, and r^T M r
    for rigid rotations about world z and x, equal Pinocchio's composite inertia of the
    loaded robot (same tolerances and reasons as the empty robot's tests above)."""
    robot = _loaded(config)
    pose = robot.solve(np.radians(host_deg), host=True)
    beam = build_beam_model(robot, pose)
    assert beam.point_nodes["payload"] == beam.end_node  # lumped on A13
    model = robot.model
    moving_kg = sum(model.inertias[j].mass for j in range(1, model.njoints))
    np.testing.assert_allclose(_beam_mass_kg(beam.frame), moving_kg, rtol=1e-9)
    empty = _robot_empty(config)
    np.testing.assert_allclose(moving_kg, sum(empty.model.inertias[j].mass for j in range(1, empty.model.njoints)) + BOX.mass_kg,
                               rtol=1e-14)
    system = beam.frame.assemble(check=False)
    inertia = composite_inertia(robot, pose, include_fixed=False)
    for axis, expected in (((0, 0, 1), inertia.Jz_kgm2), ((1, 0, 0), inertia.Jx_kgm2), ((0, 1, 0), inertia.Jy_kgm2)):
        u = _rigid_rotation(beam.frame, axis)
        np.testing.assert_allclose(u @ (system.mass_full @ u), expected, rtol=1e-10)


@functools.cache
def _robot_empty(config: str):
    return cmrobot.load(config)


@pytest.mark.parametrize("config", list(cmrobot.CONFIGURATIONS))
def test_a_heavier_moving_motor_lowers_the_first_in_plane_frequency(config):
    host = np.radians([0, 10, 40, 0])
    base = cmrobot.load(config)
    f0 = natural_frequencies(base, base.solve(host, host=True), n_modes=6).first_in_plane_hz()
    for motor in ("motor2", "motor3", "motor4"):  # motor 1 sits on the fixed base
        heavy = cmrobot.load(config, **{f"{motor}_mass_kg": base.params[f"{motor}_mass_kg"] + 10.0})
        f1 = natural_frequencies(heavy, heavy.solve(host, host=True), n_modes=6).first_in_plane_hz()
        # 10 kg more on a 60-80 kg arm moves the frequency by far more than the
        # eigen-solver's 1e-9 relative: a strict decrease is required
        assert f1 < f0 * (1 - 1e-6), f"{config}: +10 kg on {motor}: {f0:.6f} -> {f1:.6f} Hz"
