"""The payload: validation, the Pinocchio model (mass, centre of mass, composite inertia by
hand), the rated-payload check, the CLI options and the first in-plane frequency."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

import cmrobot
from cmrobot.cli.main import main
from cmrobot.dynamics.vibration import natural_frequencies
from cmrobot.errors import InputError
from cmrobot.inertia.composite import composite_inertia
from cmrobot.rigid.payload import PAYLOAD_FRAME, Payload

HOST = np.radians([0.0, 10.0, 40.0, 0.0])
#: A yawed pose with the gripper turned: the box's offset and inertia turn with theta4.
YAWED = np.radians([35.0, 20.0, 50.0, 25.0])


@functools.cache
def _robot(config: str, payload: Payload | None = None):
    return cmrobot.load(config, payload=payload, allow_overload=True)


@pytest.mark.parametrize(("kwargs", "named"), [
    ({"mass_kg": float("nan")}, "mass_kg = nan"),
    ({"mass_kg": -1.0}, "mass_kg = -1.0"),
    ({"mass_kg": 0.0}, "(0, 1000] kg"),
    ({"mass_kg": "ten"}, "'ten'"),
    ({"mass_kg": 5.0, "box_m": (0.4, 0.0, 0.2)}, "box_m = [0.4, 0.0, 0.2]"),
    ({"mass_kg": 5.0, "box_m": (0.4, 0.2)}, "three finite numbers"),
    ({"mass_kg": 5.0, "offset_m": (0.0, 0.0, -9.0)}, "[-5, 5] m"),
    ({"mass_kg": 5.0, "box_m": (0.1, 0.1, 0.1), "inertia_kgm2": np.eye(3)}, "not both"),
    ({"mass_kg": 5.0, "inertia_kgm2": np.diag([1.0, 1.0, 3.0])}, "triangle inequality"),
    ({"mass_kg": 5.0, "inertia_kgm2": [[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]]}, "symmetric"),
])
def test_bad_payloads_are_refused_naming_the_value_and_range(kwargs, named):
    with pytest.raises(InputError) as info:
        Payload(**kwargs)
    assert named in str(info.value)


def test_a_box_has_the_uniform_solid_inertia_and_hangs_under_the_plate():
    box = Payload(12.0, box_m=(0.4, 0.3, 0.2))
    # m/12 (b^2 + c^2) for each axis, typed from the textbook formula
    np.testing.assert_allclose(np.diag(box.inertia_com_kgm2()), [12 / 12 * (0.09 + 0.04), 12 / 12 * (0.16 + 0.04), 12 / 12 * (0.16 + 0.09)],
                               rtol=1e-15)
    params = {"gripper_h_m": 0.03}
    # plate underside 1.5 * 0.03 below A13, box centre half its height further down
    np.testing.assert_allclose(box.com_offset_m(params), [0.0, 0.0, -(0.045 + 0.1)], rtol=1e-15)


@pytest.mark.parametrize("config", list(cmrobot.CONFIGURATIONS))
@pytest.mark.parametrize("host", [HOST, YAWED], ids=["pose-VI", "yawed"])
def test_a_point_payload_adds_its_mass_and_m_d2_to_the_composite_inertia(config, host):
    """Composite inertia with a point mass m at p equals the empty robot's plus
    m (|p|^2 I - p p^T); total mass and centre of mass follow by hand.

    Tolerance: both sides are sums of ~1e2 kg m^2 from Pinocchio's composite-rigid-body
    recursion; round-off only, 1e-12 relative to the largest entry.
    """
    m, offset = 9.5, (0.03, -0.02, -0.05)
    empty, loaded = _robot(config), _robot(config, Payload(m, offset_m=offset))
    pose0, pose1 = empty.solve(host, host=True), loaded.solve(host, host=True)
    np.testing.assert_allclose(pose1.q, pose0.q, atol=1e-12)  # the payload changes no kinematics
    gripper = empty.frame_placement(pose0, "gripper")
    p = gripper.rotation @ np.array(offset) + gripper.translation
    i0, i1 = composite_inertia(empty, pose0), composite_inertia(loaded, pose1)
    np.testing.assert_allclose(i1.mass_kg, i0.mass_kg + m, rtol=1e-14)
    np.testing.assert_allclose(i1.com_m, (i0.mass_kg * i0.com_m + m * p) / (i0.mass_kg + m), rtol=1e-12, atol=1e-14)
    added = m * (p @ p * np.eye(3) - np.outer(p, p))
    np.testing.assert_allclose(i1.inertia_tensor_kgm2, i0.inertia_tensor_kgm2 + added, rtol=0,
                               atol=1e-12 * np.abs(i1.inertia_tensor_kgm2).max())
    # the paper's axes: Jz grows by m (px^2 + py^2), Jx by m (py^2 + pz^2)
    np.testing.assert_allclose(i1.Jz_kgm2 - i0.Jz_kgm2, m * (p[0] ** 2 + p[1] ** 2), rtol=1e-10)
    np.testing.assert_allclose(i1.Jx_kgm2 - i0.Jx_kgm2, m * (p[1] ** 2 + p[2] ** 2), rtol=1e-10)


def test_a_box_turns_with_the_gripper():
    """A long box's own inertia about world z does not change with theta4 (z is its axis),
    but its x-y inertia products do: the box is fixed to the gripper, not the end member."""
    box = Payload(20.0, box_m=(0.6, 0.2, 0.2), offset_m=(0.0, 0.0, -0.1))
    robot = _robot("A", box)
    a = composite_inertia(robot, robot.solve(np.radians([0, 10, 40, 0]), host=True))
    b = composite_inertia(robot, robot.solve(np.radians([0, 10, 40, 45]), host=True))
    empty = _robot("A")
    a0 = composite_inertia(empty, empty.solve(np.radians([0, 10, 40, 0]), host=True))
    b0 = composite_inertia(empty, empty.solve(np.radians([0, 10, 40, 45]), host=True))
    # the box's own tensor, turned by the gripper's 45 deg yaw about its z axis, in world axes
    i_box = box.inertia_com_kgm2()
    r = np.array([[np.cos(np.pi / 4), -np.sin(np.pi / 4), 0], [np.sin(np.pi / 4), np.cos(np.pi / 4), 0], [0, 0, 1]])
    gripper = empty.frame_placement(empty.solve(np.radians([0, 10, 40, 0]), host=True), "gripper").rotation
    expected_xy_change = (gripper @ r @ i_box @ r.T @ gripper.T - gripper @ i_box @ gripper.T)[0, 1]
    # tolerance: round-off of the composite sums (~1e2 kg m^2)
    np.testing.assert_allclose((b.inertia_tensor_kgm2 - b0.inertia_tensor_kgm2 - a.inertia_tensor_kgm2 + a0.inertia_tensor_kgm2)[0, 1],
                               expected_xy_change, atol=1e-10)
    assert abs(expected_xy_change) > 0.1  # the check is not vacuous: 20 kg (0.36 - 0.04)/12 / 2 = 0.27 kg m^2


def test_the_rated_payload_is_declared_and_enforced():
    params = cmrobot.default_params()
    assert 0 < params["rated_payload_kg"] <= 100
    assert "ISO 11228-1" in cmrobot.PARAMETERS["rated_payload_kg"].doc  # where the number comes from
    with pytest.raises(InputError, match=r"exceeds the rated payload rated_payload_kg = 20 kg \(allowed \(0, 20\] kg\)"):
        cmrobot.load("D", payload=Payload(25.0))
    robot = cmrobot.load("D", payload=Payload(25.0), allow_overload=True)
    assert robot.copy().payload == robot.payload
    assert robot.model.existFrame(PAYLOAD_FRAME)


def test_the_first_in_plane_frequency_falls_with_the_payload():
    """D's first in-plane frequency at the pose of Section VI with 0 / 3.2 / 9.5 / 19.1 kg at
    A13 (a point mass on A13): the issue's independent script measured 17.30, 15.40, 12.89,
    10.69 Hz on the same beam model. Tolerance 2 %: that script's payload modelling (point
    or box, where) is not known; ours gives 17.30, 15.38, 12.84, 10.58 Hz.
    """
    independent = [17.30, 15.40, 12.89, 10.69]
    ours = []
    for m in (None, 3.2, 9.5, 19.1):
        robot = _robot("D", None if m is None else Payload(m, offset_m=(0.0, 0.0, 0.0)))
        ours.append(natural_frequencies(robot, robot.solve(HOST, host=True), n_modes=6).first_in_plane_hz())
    np.testing.assert_allclose(ours, independent, rtol=0.02)
    assert np.all(np.diff(ours) < -0.1)  # each heavier box lowers it by far more than the solver's round-off


def test_cli_payload_options_change_the_inertia_and_the_modes(capsys):
    base = ["--config", "D", "--host", "--theta", "0,10,40,0", "--json"]
    assert main(["inertia", *base]) == 0
    empty = json.loads(capsys.readouterr().out)
    assert main(["inertia", *base, "--payload-kg", "10", "--payload-box-m", "0.4,0.3,0.2", "--payload-offset-m", "0,0,-0.2"]) == 0
    loaded = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(loaded["mass_kg"], empty["mass_kg"] + 10.0, rtol=1e-14)
    assert loaded["payload"]["box_m"] == [0.4, 0.3, 0.2] and empty["payload"] is None
    assert main(["modes", *base, "--n", "4", "--payload-kg", "10"]) == 0
    assert json.loads(capsys.readouterr().out)["payload"]["mass_kg"] == 10.0
    assert main(["inertia", *base, "--payload-kg", "30"]) == 2
    assert "rated_payload_kg = 20 kg" in capsys.readouterr().err
    assert main(["inertia", *base, "--payload-box-m", "0.4,0.3,0.2"]) == 2
    assert "need --payload-kg" in capsys.readouterr().err
    assert main(["inertia", *base, "--payload-kg", "5", "--payload-offset-m", "0,0"]) == 2
    assert "give three" in capsys.readouterr().err
