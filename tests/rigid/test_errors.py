"""Bad input gets the project's own errors, naming the value and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest

import cmrobot
import cmrobot.io
from cmrobot.io import write_text


def test_unknown_configuration():
    with pytest.raises(cmrobot.ModelError, match=r"'E'.*A, B, C, D"):
        cmrobot.load("E")


def test_unknown_parameter_lists_the_valid_names():
    with pytest.raises(cmrobot.ParameterError, match=r"\['big_arm_lenght_m'\].*big_arm_length_m"):
        cmrobot.load("A", big_arm_lenght_m=1.0)


@pytest.mark.parametrize("name, value", [("big_arm_length_m", 0.0), ("motor2_mass_kg", -1.0), ("forearm_length_m", float("nan"))])
def test_non_positive_or_non_finite_parameters(name, value):
    with pytest.raises(cmrobot.ParameterError, match=name):
        cmrobot.load("A", **{name: value})


def test_too_thick_wall():
    p = cmrobot.resolve_params()
    with pytest.raises(cmrobot.ParameterError, match="too thick"):
        cmrobot.load("A", big_arm_wall_m=0.5 * min(p["big_arm_b_m"], p["big_arm_h_m"]))  # no hollow left


def test_malformed_urdf_and_xacro(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(cmrobot.ModelError):
        cmrobot.load_urdf(bad)
    bad_xacro = tmp_path / "bad.urdf.xacro"
    bad_xacro.write_text("<robot xmlns:xacro='http://www.ros.org/wiki/xacro'><xacro:undefined_macro/></robot>")
    with pytest.raises(cmrobot.ModelError, match="cannot compile Xacro"):
        cmrobot.load_urdf(bad_xacro)
    with pytest.raises(cmrobot.ModelError, match="does not exist"):
        cmrobot.load_urdf(tmp_path / "missing.urdf")


def test_load_urdf_reads_the_declared_closures(tmp_path):
    robot = cmrobot.load("C")
    path = tmp_path / "c.urdf"
    path.write_text(robot.urdf)
    again = cmrobot.load_urdf(path)
    assert again.closures == robot.closures and again.actuated_joints == robot.actuated_joints
    with pytest.raises(cmrobot.ModelError, match="joints are"):
        cmrobot.load_urdf(path, actuated_joints=["J_nope"])
    with pytest.raises(cmrobot.ModelError, match="frames are"):
        cmrobot.load_urdf(path, closures=[("A7", "Z99", "point")])


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    class Boom(Exception):
        pass

    target = tmp_path / "out.txt"
    with pytest.raises(Boom):
        with cmrobot.io.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise Boom
    assert list(tmp_path.iterdir()) == []
    write_text(target, "whole")
    assert target.read_text() == "whole" and len(list(tmp_path.iterdir())) == 1
    with pytest.raises(cmrobot.InputError, match="does not exist"):
        write_text(tmp_path / "no" / "such" / "x.txt", "x")


def test_a_nan_solve_is_refused_and_does_not_poison_later_solves():
    robot = cmrobot.load("D")
    good = robot.solve([0.0, 0.2, 0.7, 0.0])
    with pytest.raises(cmrobot.InputError, match="finite"):
        robot.solve([0.0, np.nan, 0.7, 0.0], check_workspace=False)
    again = robot.solve([0.0, 0.2, 0.7, 0.0])
    assert np.isfinite(again.q).all() and again.is_closed()
    np.testing.assert_allclose(again.q, good.q, atol=1e-9)  # both closed to 1e-10 m on ~1 m links


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(theta_rad="abc"), cmrobot.WorkspaceError, "4 numbers"),
        (dict(theta_rad=[0.0, 0.2, 0.7, 0.0], guess=[1.0, 2.0]), cmrobot.InputError, "guess"),
        (dict(theta_rad=[0.0, 0.2, 0.7, 0.0], guess=[np.inf] * 17), cmrobot.InputError, "finite"),
    ],
)
def test_malformed_angles_and_guesses_are_clear_errors(kwargs, error, match):
    with pytest.raises(error, match=match):
        cmrobot.load("D").solve(**kwargs)


@pytest.mark.parametrize("tol", [-1.0, 0.0, float("nan"), 1.0])
def test_closure_tolerance_must_be_positive_and_small(tol):
    with pytest.raises(cmrobot.InputError, match="tol_m"):
        cmrobot.load("A", tol_m=tol)
