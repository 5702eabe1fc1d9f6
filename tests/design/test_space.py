"""Design spaces: the shipped example, and bad spaces refused before any evaluation runs."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import numpy as np
import pytest

from cmrobot.design import SHIPPED_SPACES, load_space, space_from_dict
from cmrobot.errors import InputError

HERE = Path(__file__).parent

GOOD = {"name": "t", "config": "D", "free": {"big_arm_h_m": [0.08, 0.16], "forearm_wall_m": [0.002, 0.01]},
        "objectives": ["moving_mass_kg", "grid_min_first_frequency_hz"], "constraints": ["payload"]}


def _with(**changes) -> dict:
    data = copy.deepcopy(GOOD)
    data.update(changes)
    return data


def test_the_shipped_space_has_six_parameters_in_their_units():
    space = load_space("d_sections_reducers")
    assert "d_sections_reducers" in SHIPPED_SPACES
    assert space.n_var == 6 and space.configs == ("D",)
    units = {p.name: p.unit for p in space.free}
    assert units["big_arm_h_m"] == "m" and units["reducer_stiffness_nm_per_rad"] == "N m/rad" and units["motor3_reducer_ratio"] == "1"
    # the YAML's 3.0e+4 is a number (PyYAML reads 3.0e4 as text): the bound is the float
    assert {p.name: (p.lower, p.upper) for p in space.free}["reducer_stiffness_nm_per_rad"] == (3.0e4, 1.0e6)


def test_decode_puts_the_vector_into_the_named_parameters():
    space = space_from_dict(_with(config=["A", "D"], fixed={"motor4_mass_kg": 3.0}))
    assert space.variable_names == ["big_arm_h_m", "forearm_wall_m", "config"]
    np.testing.assert_array_equal(space.upper, [0.16, 0.01, 2.0])
    config, params = space.decode([0.1, 0.005, 1.999])
    assert config == "D" and params == {"motor4_mass_kg": 3.0, "big_arm_h_m": 0.1, "forearm_wall_m": 0.005}
    assert space.decode([0.1, 0.005, 0.0])[0] == "A"
    assert space.decode([0.1, 0.005, 2.0])[0] == "D"  # the upper bound belongs to the last configuration


@pytest.mark.parametrize(("data", "words"), [
    (_with(free={"big_arm_hight_m": [0.08, 0.16]}), ["unknown parameter 'big_arm_hight_m'", "big_arm_h_m"]),
    (_with(free={"big_arm_h_m": [0.0, 0.16]}), ["lower bound 0 m", "physical range", "> 0"]),
    (_with(free={"big_arm_h_m": [0.08, 20.0]}), ["upper bound 20 m", "[0, 10] m"]),
    (_with(free={"big_arm_zero_deg": [-400.0, 0.0]}), ["lower bound -400 deg", "[-360, 360] deg"]),
    (_with(free={"big_arm_h_m": {"lower": 80, "upper": 160, "unit": "mm"}}), ["given in 'mm'", "its unit is 'm'"]),
    (_with(free={}), ["is empty", "at least one parameter"]),
    (_with(free={"big_arm_h_m": [0.16, 0.08]}), ["lower bound 0.16 must be < upper bound 0.08"]),
    (_with(free={"big_arm_h_m": [0.1, 0.1]}), ["must be < upper bound", "put it in 'fixed'"]),
    (_with(fixed={"big_arm_h_m": 0.1}), ["contradictory", "both fixed and free"]),
    (_with(free={"big_arm_wall_m": [0.07, 0.09]}), ["contradictory", "centre", "big_arm_wall_m"]),
    (_with(objectives=["moving_mass_kg"]), ["at least 2"]),
    (_with(objectives=["moving_mass_kg", "moving_mass_kg"]), ["names one twice"]),
    (_with(objectives=["moving_mass_kg", "speed"]), ["unknown name(s) ['speed']", "extreme_cycles_per_hour"]),
    (_with(constraints=["reach", "budget"]), ["unknown name(s) ['budget']"]),
    (_with(config="E"), ["unknown configuration(s) ['E']"]),
    (_with(evaluation={"frequency_grid": 1}), ["frequency_grid", "[2, 21]"]),
    (_with(colour="red"), ["unknown key(s) ['colour']"]),
])
def test_bad_spaces_are_refused_naming_the_value(data, words):
    with pytest.raises(InputError) as info:
        space_from_dict(data, source="s.yaml")
    for word in words:
        assert word in str(info.value)


def test_a_bad_space_stops_the_command_before_any_evaluation(tmp_path, capsys):
    from cmrobot.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("config: D\nfree: {big_arm_hight_m: [0.08, 0.16]}\nobjectives: [moving_mass_kg, extreme_cycles_per_hour]\n")
    status = main(["design", "--space", str(bad), "--pattern", "pallet_4x3x4", "--evaluations", "10", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "unknown parameter 'big_arm_hight_m'" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.state").exists()  # no evaluation ran, nothing written


def test_the_help_explains_the_units(capsys):
    from cmrobot.cli import main

    with pytest.raises(SystemExit):
        main(["design", "--help"])
    out = capsys.readouterr().out
    for word in ("_m metres", "_kg kilograms", "_deg degrees", "N m/rad", "[Hz]", "--evaluations", "--algorithm"):
        assert word in out


@pytest.mark.parametrize(("evaluation", "words"), [
    ({"shaper": "zvdd"}, "evaluation setting 'shaper' = 'zvdd'"),
    ({"shaper_grid": 1}, "evaluation setting 'shaper_grid' = 1 must be an integer in [2, 41]"),
    ({"section_elements_per_area": 5}, "evaluation setting 'section_elements_per_area' = 5 must be an integer in [10, 20000]"),
    ({"section_elements_per_area": 100.5}, "evaluation setting 'section_elements_per_area' = 100.5 must be an integer"),
])
def test_bad_shaper_and_mesh_settings_are_refused(evaluation, words):
    with pytest.raises(InputError, match=re.escape(words)):
        space_from_dict(_with(evaluation=evaluation))
