"""The compiled models: hierarchy, named points, motors, and a second parser (yourdfpy)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import yourdfpy

import cmrobot

POINTS = {
    "A": [f"A{i}" for i in range(1, 14) if i != 5],
    "B": [f"A{i}" for i in range(1, 14) if i != 5] + ["B1", "B2", "B3"],
    "C": [f"A{i}" for i in range(1, 14)] + ["B1", "B2", "B3", "C1", "C2"],
    "D": [f"A{i}" for i in range(1, 14)] + ["B1", "B2", "B3", "C1", "C2", "D1", "D2", "D3", "D4", "H", "I", "J"],
}
MOTOR_AT = {
    "A": {"motor1": "A1", "motor2": "A2", "motor3": "A4", "motor4": "A13"},
    "B": {"motor1": "A1", "motor2": "A2", "motor3": "B2", "motor4": "A13"},
    "C": {"motor1": "A1", "motor2": "C1", "motor3": "B2", "motor4": "A13"},
    "D": {"motor1": "A1", "motor2": "C1", "motor3": "B2", "motor4": "D1"},
}


def test_named_points_are_frames(any_robot):
    assert set(POINTS[any_robot.config]) <= set(any_robot.point_names())
    assert set(any_robot.point_names()) <= set(POINTS["D"])


def test_hierarchy_each_configuration_contains_the_previous(robots):
    links = {c: {f.name for f in r.model.frames if f.type == pin.FrameType.BODY} for c, r in robots.items()}
    joints = {c: set(r.model.names) for c, r in robots.items()}
    for smaller, larger in zip("ABC", "BCD"):
        assert links[smaller] < links[larger]
        assert joints[smaller] < joints[larger]
        assert len(robots[smaller].closures) < len(robots[larger].closures)


def test_motors_sit_where_the_paper_puts_them(any_robot):
    pose = any_robot.solve(np.radians([20.0, 12.0, 33.0, 10.0]), host=True)
    motors = any_robot.motor_positions(pose)
    points = any_robot.frame_positions(pose)
    for motor, point in MOTOR_AT[any_robot.config].items():
        np.testing.assert_allclose(motors[motor], points[point], atol=1e-12)
    assert [a.at for a in any_robot.spec.actuators] == [MOTOR_AT[any_robot.config][f"motor{i}"] for i in range(1, 5)]


def test_yourdfpy_sees_the_same_links_joints_and_mass(any_robot, tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(any_robot.urdf)
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    model = any_robot.model
    pin_links = {f.name for f in model.frames if f.type == pin.FrameType.BODY} | {"base_link"}
    assert set(urdf.link_map) == pin_links
    movable = {n for n, j in urdf.joint_map.items() if j.type != "fixed"}
    assert movable == set(model.names[1:])
    fixed = {n for n, j in urdf.joint_map.items() if j.type == "fixed"}
    assert fixed == {f.name for f in model.frames if f.type == pin.FrameType.FIXED_JOINT} - {"universe"}
    mass_yourdfpy = sum(link.inertial.mass for link in urdf.link_map.values() if link.inertial is not None)
    mass_pin = sum(inertia.mass for inertia in model.inertias)
    np.testing.assert_allclose(mass_pin, mass_yourdfpy, rtol=1e-12)


def test_link_inertials_follow_the_geometry():
    """A member's mass is density x length x tube area, from the parameters."""
    robot = cmrobot.load("A")
    p = robot.params
    b, h, t = p["big_arm_b_m"], p["big_arm_h_m"], p["big_arm_wall_m"]
    expected = p["link_density_kgm3"] * p["big_arm_length_m"] * (b * h - (b - 2 * t) * (h - 2 * t))
    frame = robot.model.frames[robot.model.getFrameId("big_arm")]
    inertia = robot.model.inertias[frame.parentJoint]
    # the big arm body also carries motor 3 (A) -- subtract it
    np.testing.assert_allclose(inertia.mass - p["motor3_mass_kg"], expected, rtol=1e-12)


def test_changing_a_parameter_changes_the_model():
    short = cmrobot.load("A", big_arm_length_m=0.9)
    pose = short.solve(np.radians([0.0, 0.0, 30.0, 0.0]))
    points = short.frame_positions(pose)
    np.testing.assert_allclose(np.linalg.norm(points["A9"] - points["A6"]), 0.9, rtol=1e-12)
