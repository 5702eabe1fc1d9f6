"""Composite inertia: hand formulas, an independent yourdfpy recomputation, crba's M[0,0]."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import cmrobot
from cmrobot.inertia.composite import composite_inertia

ROD_URDF = """<robot name="rod_and_mass">
  <link name="base"/>
  <link name="rod">
    <inertial><origin xyz="0 {half} 0"/><mass value="{m}"/>
      <inertia ixx="{i}" ixy="0" ixz="0" iyy="0" iyz="0" izz="{i}"/></inertial>
  </link>
  <link name="tip"><inertial><origin xyz="0 0 0"/><mass value="{mp}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turn"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="turn"/>
  <joint name="pitch" type="revolute"><parent link="turn"/><child link="rod"/>
    <origin xyz="0 0 {h}"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tip_fixed" type="fixed"><parent link="rod"/><child link="tip"/><origin xyz="0 {L} 0"/></joint>
</robot>"""


@pytest.mark.parametrize("yaw, pitch", [(0.0, 0.0), (0.0, 0.7), (0.4, -0.3), (1.2, 1.1)])
def test_uniform_rod_and_point_mass_against_hand_formulas(tmp_path, yaw, pitch):
    m, L, h, mp = 3.0, 1.2, 0.8, 2.0
    path = tmp_path / "rod.urdf"
    path.write_text(ROD_URDF.format(m=m, L=L, half=L / 2, i=m * L**2 / 12, mp=mp, h=h))
    robot = cmrobot.load_urdf(path)
    pose = robot.solve([yaw, pitch], check_workspace=False)
    res = composite_inertia(robot, pose)
    # rod in the vertical plane of azimuth yaw, pitched up by `pitch` from the horizontal
    u = np.array([-np.sin(yaw) * np.cos(pitch), np.cos(yaw) * np.cos(pitch), np.sin(pitch)])
    pivot = np.array([0.0, 0.0, h])
    centre, tip = pivot + u * L / 2, pivot + u * L

    def about_axis(axis, point):  # parallel axis: own m L^2/12 sin^2 + m d^2
        d_c = centre - np.dot(centre, axis) * axis
        d_t = tip - np.dot(tip, axis) * axis
        own = m * L**2 / 12 * (1 - np.dot(u, axis) ** 2)
        return own + m * d_c @ d_c + mp * d_t @ d_t

    ex, ez = np.eye(3)[0], np.eye(3)[2]
    np.testing.assert_allclose(res.Jx_kgm2, about_axis(ex, 0), rtol=1e-12)
    np.testing.assert_allclose(res.Jz_kgm2, about_axis(ez, 0), rtol=1e-12)
    np.testing.assert_allclose(res.mass_kg, m + mp, rtol=1e-14)
    np.testing.assert_allclose(res.com_m, (m * centre + mp * tip) / (m + mp), atol=1e-14)
    # eq. (5): axes through another point -- x axis through D1 = (0, y1, z1)
    d1 = np.array([0.0, 0.3, 0.5])
    shifted = composite_inertia(robot, pose, about_point_m=d1)
    rel = lambda p: p - d1 - np.dot(p - d1, ex) * ex  # noqa: E731
    expected = m * L**2 / 12 * (1 - u[0] ** 2) + m * rel(centre) @ rel(centre) + mp * rel(tip) @ rel(tip)
    np.testing.assert_allclose(shifted.Jx_kgm2, expected, rtol=1e-12)
    assert res.is_physical() and shifted.is_physical()


def yourdfpy_inertia(urdf_text: str, tmp_path, joint_values: dict, point=(0.0, 0.0, 0.0)):
    """Sum of every link's inertia in the world frame, from yourdfpy's own kinematics."""
    path = tmp_path / "model.urdf"
    path.write_text(urdf_text)
    robot = yourdfpy.URDF.load(str(path), load_meshes=False)
    robot.update_cfg({k: v for k, v in joint_values.items() if k in robot.actuated_joint_names})
    total_m, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
    for name, link in robot.link_map.items():
        if link.inertial is None or link.inertial.mass == 0:
            continue
        world = robot.get_transform(name, robot.base_link)
        origin = world @ link.inertial.origin
        r, c = origin[:3, :3], origin[:3, 3] - point
        m = link.inertial.mass
        total_m += m
        first += m * c
        second += r @ link.inertial.inertia @ r.T + m * (c @ c * np.eye(3) - np.outer(c, c))
    return total_m, first / total_m + point, second


def test_pinocchio_inertia_equals_an_independent_yourdfpy_sum(any_robot, tmp_path):
    rng = np.random.default_rng(3)
    for _ in range(3):
        host = np.radians(rng.uniform([-170, -7, 19, -50], [170, 37, 69, 50]))
        pose = any_robot.solve(host, host=True)
        point = rng.uniform(-1, 1, 3)
        ours = composite_inertia(any_robot, pose, about_point_m=point)
        mass, com, tensor = yourdfpy_inertia(any_robot.urdf, tmp_path, any_robot.joint_values(pose), point)
        np.testing.assert_allclose(ours.mass_kg, mass, rtol=1e-12)
        np.testing.assert_allclose(ours.com_m, com, atol=1e-12)
        np.testing.assert_allclose(ours.inertia_tensor_kgm2, tensor, rtol=1e-9, atol=1e-9 * np.abs(tensor).max())


def test_crba_yaw_entry_is_Jz_of_the_moving_bodies(any_robot):
    """For the base yaw joint about z through the origin, M[0,0] = Jz of the bodies after it."""
    data = any_robot.model.createData()
    for host in np.radians([[0, -7.49, 18.03, 0], [30, 37.4, 70, 20], [-100, 12, 44, -40]]):
        pose = any_robot.solve(host, host=True)
        mass_matrix = pin.crba(any_robot.model, data, pose.q)
        yaw = any_robot.model.joints[any_robot.model.getJointId("J_yaw")].idx_v
        moving = composite_inertia(any_robot, pose, include_fixed=False)
        np.testing.assert_allclose(mass_matrix[yaw, yaw], moving.Jz_kgm2, rtol=1e-12)
        everything = composite_inertia(any_robot, pose)
        assert everything.Jz_kgm2 > moving.Jz_kgm2 and everything.mass_kg > moving.mass_kg


def test_moment_about_x_does_not_depend_on_the_point_along_x(any_robot):
    pose = any_robot.solve(np.radians([10, 20, 40, 0]), host=True)
    a = composite_inertia(any_robot, pose, about_point_m=(0.0, 0.2, 0.4))
    b = composite_inertia(any_robot, pose, about_point_m=(5.0, 0.2, 0.4))
    np.testing.assert_allclose(a.Jx_kgm2, b.Jx_kgm2, rtol=1e-12)


def test_bad_axis_point():
    robot = cmrobot.load("A")
    pose = robot.solve(np.radians([0, 10, 40, 0]), host=True)
    with pytest.raises(cmrobot.InputError, match="finite"):
        composite_inertia(robot, pose, about_point_m=(0.0, np.nan, 0.0))
