"""Workspace bounds, host <-> motor angles, grids, FK/IK."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot

rng = np.random.default_rng(7)


def test_motor_box_is_the_papers_section_VB(robots):
    for config, robot in robots.items():
        lower, upper = robot.workspace.motor_box_rad()
        expected3 = [18.03, 70.0] if config == "A" else [10.54, 107.40]
        np.testing.assert_allclose(np.degrees([lower[1], upper[1]]), [-7.49, 37.40], atol=1e-12)
        np.testing.assert_allclose(np.degrees([lower[2], upper[2]]), expected3, atol=1e-12)


def test_host_motor_round_trip(robots):
    host = np.radians(rng.uniform([-180, -7.49, 18.03, -60], [180, 37.4, 70, 60], (50, 4)))
    for config, robot in robots.items():
        theta = robot.workspace.from_host(host)
        np.testing.assert_allclose(robot.workspace.to_host(theta), host, atol=1e-14)
        if config in "BCD":
            np.testing.assert_allclose(theta[:, 2], host[:, 1] + host[:, 2], atol=1e-14)
        if config == "D":
            np.testing.assert_allclose(theta[:, 3], host[:, 3] / robot.params["d_bevel_ratio"], atol=1e-14)


def test_the_sheared_set_is_not_the_whole_box():
    ws = cmrobot.load("D").workspace
    inside_box_but_not_reachable = np.radians([0.0, 37.40, 10.54, 0.0])  # thetaA3 = -26.86 deg
    assert not ws.contains(inside_box_but_not_reachable)
    assert ws.contains(np.radians([0.0, 37.40, 37.40 + 18.03, 0.0]))
    grid = ws.grid(41, kind="motor")
    host = grid.host_theta_rad
    expected = (host[..., 2] >= np.radians(18.03) - 1e-12) & (host[..., 2] <= np.radians(70.0) + 1e-12)
    np.testing.assert_array_equal(grid.inside, expected)
    assert 0.3 < grid.inside.mean() < 0.7


def test_host_grid_is_all_inside_and_serpentine_walks_neighbours():
    ws = cmrobot.load("B").workspace
    grid = ws.grid(11, 7)
    assert grid.inside.all() and grid.shape == (11, 7)
    order = grid.serpentine()
    assert len(order) == 77
    steps = np.abs(np.diff(np.array(order), axis=0)).sum(axis=1)
    assert steps.max() == 1


@pytest.mark.parametrize("theta_deg", [[0, 40, 40, 0], [0, 10, 17, 0], [0, 10, 71, 0], [200, 10, 40, 0], [0, 10, 40, 61]])
def test_outside_raises_workspace_error_naming_the_limits(theta_deg):
    robot = cmrobot.load("A")
    with pytest.raises(cmrobot.WorkspaceError, match=r"not in \["):
        robot.solve(np.radians(theta_deg))


def test_nan_angles_raise():
    robot = cmrobot.load("A")
    with pytest.raises(cmrobot.WorkspaceError, match="finite"):
        robot.solve([0.0, np.nan, 0.5, 0.0])
    with pytest.raises(cmrobot.WorkspaceError, match="expected 4"):
        robot.solve([0.0, 0.1])


def test_bad_grid_sizes():
    ws = cmrobot.load("A").workspace
    with pytest.raises(cmrobot.InputError, match=">= 2"):
        ws.grid(1)
    with pytest.raises(cmrobot.InputError, match="GB"):
        ws.grid(100001)


def test_inverse_kinematics_recovers_the_angles(robots):
    for robot in robots.values():
        for _ in range(3):
            host = np.radians(rng.uniform([-90, -5, 20, -50], [90, 35, 68, 50]))
            end = cmrobot.forward_kinematics(robot, host, host=True)
            pose = cmrobot.inverse_kinematics(robot, end.position_m, end.yaw_rad)
            again = cmrobot.forward_kinematics(robot, pose.theta_rad)
            np.testing.assert_allclose(again.position_m, end.position_m, atol=1e-8)
            np.testing.assert_allclose(np.angle(np.exp(1j * (again.yaw_rad - end.yaw_rad))), 0.0, atol=1e-8)
            guided = cmrobot.inverse_kinematics(robot, end.position_m, end.yaw_rad, host_guess_rad=host + 0.05)
            np.testing.assert_allclose(guided.host_theta_rad, host, atol=1e-7)


def test_unreachable_target_raises_with_the_nearest_point():
    robot = cmrobot.load("C")
    with pytest.raises(cmrobot.KinematicsError, match="nearest reachable point"):
        cmrobot.inverse_kinematics(robot, [0.0, 6.0, 1.0])
    with pytest.raises(cmrobot.KinematicsError, match="finite"):
        cmrobot.inverse_kinematics(robot, [0.0, np.inf, 1.0])


def test_A13_reach_decreases_as_the_host_angles_grow():
    """The paper: decreasing theta2 and theta3 take the end effector farthest."""
    robot = cmrobot.load("A")
    far = cmrobot.forward_kinematics(robot, np.radians([0, -7.49, 18.03, 0])).position_m
    near = cmrobot.forward_kinematics(robot, np.radians([0, 37.40, 70.0, 0])).position_m
    arm_m = robot.params["big_arm_length_m"] + robot.params["forearm_length_m"]
    assert far[1] > near[1] + 0.3 * arm_m  # the corners of the workspace: a large part of the arm's length apart
