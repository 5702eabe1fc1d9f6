"""A parameter file holds numbers, however they are spelled: the shipped default and a full
file written by :func:`format_params_yaml` read back as the same floats (PyYAML's YAML 1.1
resolver alone reads ``3e-05`` as a string, and ``--params`` of such a file failed)."""

from __future__ import annotations

import json

from cmrobot.cli.main import main
from cmrobot.rigid.cache import params_digest
from cmrobot.rigid.params import default_params, format_params_yaml, load_params_file


def test_the_shipped_default_is_numbers_only():
    values = default_params()
    assert values["motor4_rotor_inertia_kgm2"] == 3e-05  # spelled 3e-05 in the file
    assert all(v is None or isinstance(v, (int, float)) for v in values.values()), values


def test_a_full_parameter_file_reads_back_as_written(tmp_path):
    written = {name: (None if value is None else float(value)) for name, value in default_params().items()}
    path = tmp_path / "full.yaml"
    path.write_text(format_params_yaml(written), encoding="utf-8")
    assert load_params_file(path) == written  # every float bit for bit (repr round trip)
    assert params_digest(load_params_file(path)) == params_digest(written)


def test_exponent_spellings_are_numbers(tmp_path):
    path = tmp_path / "some.yaml"
    path.write_text("motor4_rotor_inertia_kgm2: 3E-5\nmotor4_mass_kg: 2.5e0\nforearm_length_m: 1.0e+0\n", encoding="utf-8")
    assert load_params_file(path) == {"motor4_rotor_inertia_kgm2": 3e-05, "motor4_mass_kg": 2.5, "forearm_length_m": 1.0}


def test_params_of_a_full_file_give_the_default_pose(tmp_path, capsys):
    path = tmp_path / "full.yaml"
    path.write_text(format_params_yaml(default_params()), encoding="utf-8")
    assert main(["pose", "--config", "D", "--json"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert main(["pose", "--config", "D", "--params", str(path), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again == default  # the same parameters: the same pose, bit for bit (JSON floats round-trip exactly)
