"""Bad input gets the project's own errors, naming the value and what is allowed."""

from __future__ import annotations

import pytest

import cmrobot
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
    with pytest.raises(cmrobot.ParameterError, match="too thick"):
        cmrobot.load("A", big_arm_wall_m=0.06)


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
