"""A parameter set without Xacro: the replayed model equals the model Xacro compiles.

The reference for every parameter set is the real thing: the Xacro file compiled with a
YAML file of those numbers, parsed by Pinocchio's URDF parser. The replayed URDF text must
be byte-identical to it (the same Python operations on the same floats), and the model
built by numbers equal to the parsed one to 1e-12 (absolute, in m, rad, kg, kg m^2: the
numbers are O(0.01-100) and the update composes a handful of placements, so round-off is
~1e-14; 1e-12 leaves room and would still catch any wrong formula, which is off by far more).
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pinocchio as pin
import pytest
import yaml

import cmrobot
from cmrobot.inertia.fit import FIT_BOUNDS
from cmrobot.rigid.params import resolve_params
from cmrobot.rigid.spec import parse_model_spec
from cmrobot.rigid.symbolic import TraceError
from cmrobot.rigid.xacro_compile import compile_xacro_file, trace_xacro_file

TOL = 1e-12

#: Derived sides left derived: ideal parallelograms while the lengths move.
IDEAL = {name: None for name in ("lev_rod1_length_m", "lev_rod2_length_m", "b_rod_length_m", "c_rod_length_m",
                                 "d_rod1_length_m", "d_rod2_length_m")}


def xacro_reference(config: str, params: dict, tmp_path) -> str:
    """The URDF Xacro compiles from a YAML file of ``params`` (the pre-template way)."""
    path = tmp_path / f"params_{config}.yaml"
    path.write_text(yaml.safe_dump(params), encoding="utf-8")
    with resources.as_file(resources.files("cmrobot.urdf") / "cm_robot.urdf.xacro") as xacro:
        return compile_xacro_file(xacro, {"config": config, "params": str(path)})


def parameter_sets(seed: int, count: int) -> list[dict]:
    """Random sets inside the fit bounds, then non-ideal loops and walls switched solid/hollow."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        overrides = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in FIT_BOUNDS.items()}
        out.append(resolve_params(dict(overrides, **IDEAL)))
    base = resolve_params()
    out.append(resolve_params({  # no loop is an ideal parallelogram any more
        "lev_rod1_length_m": base["big_arm_length_m"] + 0.03, "lev_rod2_length_m": base["forearm_length_m"] - 0.02,
        "b_pivot_offset_m": 0.04, "b_rod_length_m": base["big_arm_length_m"] + 0.06,
        "c_rod_length_m": base["c_pivot_drop_m"] + 0.01, "d_rod1_length_m": base["big_arm_length_m"] - 0.015,
        "d_rod2_length_m": base["forearm_length_m"] + 0.025, "d_bevel_ratio": 3.0, "d_idler_angle_deg": 22.0,
    }))
    walls = [n for n in base if n.endswith("_wall_m")]
    out.append(resolve_params({n: 0.0 for n in walls}))  # every section solid
    out.append(resolve_params({n: 0.003 for n in walls}))  # every section hollow (the crank is solid by default)
    return out


def assert_models_equal(got: pin.Model, ref: pin.Model) -> None:
    assert got.njoints == ref.njoints and got.nframes == ref.nframes and got.nq == ref.nq
    assert list(got.names) == list(ref.names) and list(got.parents) == list(ref.parents)
    for j in range(ref.njoints):
        assert got.joints[j].shortname() == ref.joints[j].shortname()
        np.testing.assert_allclose(got.jointPlacements[j].homogeneous, ref.jointPlacements[j].homogeneous, rtol=0, atol=TOL)
        np.testing.assert_allclose(got.inertias[j].matrix(), ref.inertias[j].matrix(), rtol=0, atol=TOL)
    for f in range(ref.nframes):
        a, b = got.frames[f], ref.frames[f]
        assert (a.name, a.type, a.parentJoint, a.parentFrame) == (b.name, b.type, b.parentJoint, b.parentFrame)
        np.testing.assert_allclose(a.placement.homogeneous, b.placement.homogeneous, rtol=0, atol=TOL)
        np.testing.assert_allclose(a.inertia.matrix(), b.inertia.matrix(), rtol=0, atol=TOL)
    np.testing.assert_array_equal(got.lowerPositionLimit, ref.lowerPositionLimit)
    np.testing.assert_array_equal(got.upperPositionLimit, ref.upperPositionLimit)


@pytest.mark.parametrize("config", ["A", "B", "C", "D"])
def test_replayed_model_equals_the_xacro_compiled_model(config, tmp_path):
    for params in parameter_sets(seed=8, count=5):
        reference = xacro_reference(config, params, tmp_path)
        robot = cmrobot.load(config, **params)
        assert robot.urdf == reference  # byte for byte: the same operations on the same floats
        assert_models_equal(robot.model, pin.buildModelFromXML(reference))
        spec = parse_model_spec(reference)
        assert robot.spec.actuators == spec.actuators
        assert robot.closures == spec.closures  # names, frames, coupling coefficients (e.g. d_bevel_ratio)
        np.testing.assert_allclose(robot.spec.host_map, spec.host_map, rtol=0, atol=TOL)
        assert robot.params == params


def test_bevel_ratio_reaches_the_coupling_and_the_host_map():
    robot = cmrobot.load("D", d_bevel_ratio=3.0)
    bevel = next(c for c in robot.closures if c.name == "chain_D_bevel")
    assert dict(bevel.terms) == {"J_gripper": 1.0, "J_d_crank3": -3.0, "J_wrist": 3.0}
    np.testing.assert_allclose(robot.spec.host_map[3, 3], 1 / 3.0, rtol=0, atol=1e-15)


def test_loading_never_runs_xacro(monkeypatch):
    """After the one symbolic run per configuration, no parameter set reaches Xacro."""
    for config in "ABCD":
        cmrobot.load(config)  # the symbolic trace (cached for the process)
    import xacrodoc

    def refuse(*args, **kwargs):
        raise AssertionError("Xacro was run for a parameter set")

    monkeypatch.setattr(xacrodoc.XacroDoc, "from_file", refuse)
    rng = np.random.default_rng(81)
    for config in "ABCD":
        for _ in range(3):
            overrides = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in FIT_BOUNDS.items()}
            robot = cmrobot.load(config, **overrides)
            assert "<cmrobot" in robot.urdf and "@@" not in robot.urdf
            assert "<cmrobot" in cmrobot.compile_urdf(config, overrides)


def test_each_load_is_a_new_robot_and_the_cached_model_is_untouched():
    first = cmrobot.load("B")
    before = [first.model.jointPlacements[j].homogeneous.copy() for j in range(first.model.njoints)]
    other = cmrobot.load("B", big_arm_length_m=0.9, motor3_mass_kg=7.0)
    assert other.model is not first.model
    for j, placement in enumerate(before):
        np.testing.assert_array_equal(first.model.jointPlacements[j].homogeneous, placement)
    again = cmrobot.load("B")
    assert_models_equal(again.model, first.model)
    mass = sum(i.mass for i in other.model.inertias) - sum(i.mass for i in first.model.inertias)
    assert mass != 0.0


def test_solid_wall_changes_the_inertia_not_the_tree():
    """A wall of 0 is a solid section: mass rho L b h (the formula of the other branch)."""
    hollow, solid = cmrobot.load("A"), cmrobot.load("A", big_arm_wall_m=0.0)
    assert [f.name for f in solid.model.frames] == [f.name for f in hollow.model.frames]
    p = solid.params
    frame = solid.model.frames[solid.model.getFrameId("big_arm")]
    expected = p["link_density_kgm3"] * p["big_arm_length_m"] * p["big_arm_b_m"] * p["big_arm_h_m"] + p["motor3_mass_kg"]
    np.testing.assert_allclose(solid.model.inertias[frame.parentJoint].mass, expected, rtol=1e-14)


def _trace(tmp_path, body: str):
    path = tmp_path / "model.urdf.xacro"
    path.write_text(
        '<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        "<xacro:property name=\"p\" value=\"${xacro.load_yaml('$(arg params)')}\"/>" + body + "</robot>"
    )
    return trace_xacro_file(path, {}, ["a_m", "b_deg"])


def test_trace_replays_arithmetic_and_math(tmp_path):
    text, tape = _trace(tmp_path, '<link name="l"><inertial><mass value="${p[\'a_m\']*2 + cos(radians(p[\'b_deg\']))}"/>'
                                  "</inertial></link>")
    from cmrobot.rigid.symbolic import TOKEN

    (node,) = [int(n) for n in TOKEN.findall(text)]
    (value,) = tape.program([node]).evaluate({"a_m": 0.3, "b_deg": 60.0})
    assert value == 0.3 * 2 + math.cos(math.radians(60.0))  # the same operations: the same float


@pytest.mark.parametrize("expression, what", [
    ("${1 if p['a_m'] > 0 else 2}", "a condition"),
    ("${floor(p['a_m'])}", "floor()"),
    ("${int(p['a_m'])}", "int()"),
])
def test_a_model_branching_on_a_parameter_is_a_clear_error(tmp_path, expression, what):
    with pytest.raises(TraceError, match=rf"p\['a_m'\].*{what.replace('(', '[(]').replace(')', '[)]')}"):
        _trace(tmp_path, f'<link name="l"><inertial><mass value="{expression}"/></inertial></link>')


def test_trace_restores_xacro_namespace(tmp_path):
    import xacro

    before = {name: xacro._global_symbols[name] for name in ("cos", "radians", "load_yaml")}
    with pytest.raises(TraceError):
        _trace(tmp_path, "<link name=\"${'x' if p['a_m'] else 'y'}\"/>")
    assert {name: xacro._global_symbols[name] for name in before} == before
    assert xacro._global_symbols["math"]["cos"] is math.cos
