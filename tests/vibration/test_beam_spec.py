"""The bridge reads the beam model from the model's <cmrobot><beam> declarations, the
Pinocchio model and the parameters -- not from URDF text or names in the code -- and
every declaration that does not fit the model is a ModelError naming it."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

import cmrobot
from cmrobot import fem
from cmrobot.bridge.beam_model import build_beam_model
from cmrobot.rigid.spec import BeamSpec, LumpedSpec, MemberSpec, parse_model_spec

HOST = np.radians([0.0, 10.0, 40.0, 0.0])


def _with_beam(robot, **changes):
    """A shallow copy of ``robot`` whose <beam> declaration is changed."""
    other = copy.copy(robot)
    other.spec = replace(robot.spec, beam=replace(robot.spec.beam, **changes))
    return other


def test_the_spec_declares_members_clamp_lumped_bodies_and_end_point(robots):
    beam = robots["D"].spec.beam
    assert isinstance(beam, BeamSpec) and beam.clamp == "A1" and beam.end_point == "A13"
    assert beam.member("big_arm") == MemberSpec("big_arm", "big_arm", 5, "A4")
    assert LumpedSpec("motor4", "D1") in beam.lumped and LumpedSpec("gripper_plate", "A13") in beam.lumped
    # D has 58 elements in all (the paper: about 60); A lacks chains B-D
    assert sum(m.elements for m in beam.members) == 58
    assert {m.link for m in robots["A"].spec.beam.members}.isdisjoint({"b_rod", "c_rod", "d_rod1"})
    assert LumpedSpec("motor4", "A13") in robots["A"].spec.beam.lumped


@pytest.mark.parametrize("beam, message", [
    ('<beam end_point="A13"/>', "clamp"),
    ('<beam clamp="A1" end_point="A13"><member link="x" section="rod" end="y" elements="0"/></beam>', "elements=0"),
    ('<beam clamp="A1" end_point="A13"><member link="x" section="rod" end="y" elements="two"/></beam>', "not an integer"),
    ('<beam clamp="A1" end_point="A13"><member link="x" end="y"/></beam>', "section"),
    ('<beam clamp="A1" end_point="A13"><lumped link="m" at="a"/><lumped link="m" at="b"/></beam>', "more than once"),
    ('<beam clamp="A1" end_point="A13"><member link="m" section="s" end="e"/><lumped link="m" at="a"/></beam>', "both"),
])
def test_malformed_beam_declarations_are_model_errors(beam, message):
    urdf = f'<robot name="r"><link name="a"/><cmrobot config="X">{beam}</cmrobot></robot>'
    with pytest.raises(cmrobot.ModelError, match=message):
        parse_model_spec(urdf)


def test_the_bridge_does_not_read_the_urdf_text(robots):
    robot = robots["C"]
    pose = robot.solve(HOST, host=True)
    blind = copy.copy(robot)

    def refuse():
        raise AssertionError("the bridge asked for the URDF text")

    blind._urdf = refuse  # the lazily filled URDF text: reading it would raise
    ours = fem.modal_analysis(build_beam_model(blind, pose).frame.assemble(), 8).frequencies_hz
    np.testing.assert_allclose(ours, fem.modal_analysis(build_beam_model(robot, pose).frame.assemble(), 8).frequencies_hz, rtol=1e-12)


def test_section_sizes_follow_the_parameters_under_the_declared_prefix():
    robot = cmrobot.load("A", rod_h_m=0.06)
    beam = build_beam_model(robot, robot.solve(HOST, host=True), section_method="hand")
    rod = beam.frame.elements[beam.member_elements["lev_rod1"][0]].properties
    p = robot.params
    inner = (p["rod_b_m"] - 2 * p["rod_wall_m"]) * (0.06 - 2 * p["rod_wall_m"])
    np.testing.assert_allclose(rod.area_m2, p["rod_b_m"] * 0.06 - inner, rtol=1e-12)


@pytest.mark.parametrize("change, message", [
    (lambda b: {"members": b.members + (MemberSpec("no_such_link", "rod", 1, "A4"),)}, "no_such_link"),
    (lambda b: {"members": tuple(replace(m, end="A12") if m.link == "big_arm" else m for m in b.members)}, "A12.*another body|not on the member"),
    (lambda b: {"members": tuple(replace(m, end="A10") if m.link == "lev_rod1" else m for m in b.members)}, "lev_rod1"),
    (lambda b: {"members": tuple(replace(m, section="beam") if m.link == "forearm" else m for m in b.members)}, "beam_b_m"),
    (lambda b: {"lumped": tuple(x for x in b.lumped if x.link != "motor3")}, "motor3.*neither"),
    (lambda b: {"lumped": tuple(replace(x, at="A12") if x.link == "motor3" else x for x in b.lumped)}, "motor3"),
    (lambda b: {"members": tuple(m for m in b.members if m.link != "elbow_plate")}, "elbow_plate|J_elbow_plate|J_lev_rod2"),
    (lambda b: {"clamp": "nowhere"}, "nowhere"),
    (lambda b: {"end_point": "gripper"}, "end_point.*gripper.*no beam node"),
])
def test_declarations_that_do_not_fit_the_model_are_named(robots, change, message):
    robot = robots["A"]
    pose = robot.solve(HOST, host=True)
    with pytest.raises(cmrobot.ModelError, match=message):
        build_beam_model(_with_beam(robot, **change(robot.spec.beam)), pose)


def test_a_pin_without_a_beam_node_is_named_not_skipped():
    """With chain B's pivot moved off the shoulder (a valid rigid model), no turntable member
    ends at B2: the first release skipped the pin silently and left a mechanism."""
    robot = cmrobot.load("B", b_pivot_offset_m=0.05)
    with pytest.raises(cmrobot.ModelError, match="J_b_crank.*no beam node"):
        build_beam_model(robot, robot.solve(HOST, host=True))


def test_geometry_at_another_pose_is_the_model_built_there(any_robot):
    """The body-local description moves every node, section, pin and body with its rigid
    body: rebuilding at the other pose agrees to round-off (1e-12 m, 1e-12 on unit vectors
    and relative inertia; placements composed in another order)."""
    robot = any_robot
    first = build_beam_model(robot, robot.solve(HOST, host=True))
    for host in np.radians([[0, -7.49, 18.03, 0], [40, 37.4, 70, -30]]):
        pose = robot.solve(host, host=True)
        there = build_beam_model(robot, pose).frame.geometry()
        moved = first.geometry_at(pose.q)
        for name in ("node_xyz_m", "element_rotations", "hinge_axes", "mass_offsets_m"):
            np.testing.assert_allclose(getattr(moved, name), getattr(there, name), atol=1e-12, err_msg=name)
        np.testing.assert_allclose(moved.mass_inertias_kgm2, there.mass_inertias_kgm2, atol=1e-12 * np.abs(there.mass_inertias_kgm2).max())


def test_unknown_joint_types_are_refused(robots):
    from cmrobot.bridge import beam_model

    robot = robots["A"]

    class Prismatic:
        def shortname(self):
            return "JointModelPX"

    class Model:
        joints = [Prismatic()]
        names = ["J_slide"]

    with pytest.raises(cmrobot.ModelError, match="J_slide.*JointModelPX"):
        beam_model._joint_axis(Model(), 0)
    assert robot.model.joints[1].shortname() in beam_model._REVOLUTE_AXES
