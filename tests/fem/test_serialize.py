"""Model export/import round trip."""

import copy
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cmrobot import fem


def test_round_trip_rebuilds_identical_matrices(make_frame):
    frame, tip = make_frame(hinge=True)
    frame.fix(tip, ("uz",))
    d = fem.frame_to_dict(frame)
    text = json.dumps(d)  # JSON-able
    back = fem.frame_from_dict(json.loads(text))
    s0, s1 = frame.assemble(), back.assemble()
    for a, b in ((s0.stiffness, s1.stiffness), (s0.mass, s1.mass), (s0.transform, s1.transform)):
        assert (a != b).nnz == 0  # bit-identical rebuild
    assert_allclose(fem.modal_analysis(s1).frequencies_hz, fem.modal_analysis(s0).frequencies_hz, rtol=0, atol=0)
    assert back.supports == frame.supports
    assert [h.name for h in back.hinges] == ["elbow joint"]


def test_schema_holds_the_input_values(make_frame):
    frame, _ = make_frame()
    d = fem.frame_to_dict(frame)
    assert d["schema"] == "fem-frame/2" and d["units"]["length"] == "m"
    # element 0: first sub-element of the vertical column, Al 6061-T6, box 0.08 x 0.06 x 0.005 m,
    # ref_vector (1, 0.3, 0): golden values from the inputs, not from the code under test
    e = d["elements"][0]
    assert e["nodes"] == [0, 5]  # base -> first intermediate node (5 nodes were added first)
    assert (e["E_pa"], e["G_pa"], e["rho_kgm3"]) == (68.9e9, 26.0e9, 2700.0)
    # box: A = b h - (b - 2t)(h - 2t) = 0.0048 - 0.0035 = 0.0013 m^2 (rounding of the products: 1e-15)
    assert_allclose(e["area_m2"], 0.08 * 0.06 - 0.07 * 0.05, rtol=1e-15)
    assert_allclose(e["iy_m4"], (0.08 * 0.06**3 - 0.07 * 0.05**3) / 12.0, rtol=1e-15)
    assert_allclose([e["shear_area_y_m2"], e["shear_area_z_m2"]], [0.0013 / 1.2] * 2, rtol=1e-14)
    assert e["formulation"] == "timoshenko" and e["torsional_inertia"] == "polar" and e["rotary_inertia"] is True
    # the column is vertical: local x = +Z, local z = ref_vector normalised (it is already normal to Z)
    ref = np.array([1.0, 0.3, 0.0]) / np.hypot(1.0, 0.3)
    assert_allclose(e["local_axes"][0], [0.0, 0.0, 1.0], atol=1e-15)
    assert_allclose(e["ref_vector_z"], ref, rtol=0, atol=1e-15)  # 1 ulp of a unit vector
    assert_allclose(e["local_axes"][1], np.cross(ref, [0.0, 0.0, 1.0]), atol=1e-15)  # y = z x x
    m = d["masses"][0]
    assert (m["node"], m["mass_kg"], m["name"]) == (1, 1.8, "motor 1")
    assert d["supports"] == [{"node": 0, "dofs": list(fem.DOF_NAMES)}]


def test_import_with_reference_vector_only(make_frame, eigen_rtol):
    frame, _ = make_frame()
    d = fem.frame_to_dict(frame)
    for e in d["elements"]:
        del e["local_axes"]
    back = fem.frame_from_dict(d)
    rebuilt = fem.modal_analysis(back.assemble(), 10)
    # the section axes are rebuilt from local z (a few roundings per element): the same model up to
    # rounding, so equal frequencies within the eigen-solver's round-off
    assert_allclose(rebuilt.frequencies_hz, fem.modal_analysis(frame.assemble(), 10).frequencies_hz,
                    rtol=eigen_rtol(rebuilt, 10))


def test_bad_schema_rejected():
    with pytest.raises(fem.FEMInputError, match="fem-frame/0"):
        fem.frame_from_dict({"schema": "fem-frame/0"})
    with pytest.raises(fem.FEMInputError, match="model is missing the key\\(s\\) 'nodes', 'elements'"):
        fem.frame_from_dict({"schema": "fem-frame/2"})
    with pytest.raises(fem.FEMInputError, match="expected a dict with schema 'fem-frame/2', got 'list'"):
        fem.frame_from_dict([])


def small_document():
    """Document of a 4-element cantilever with a tip mass and a hinge-free clamp."""
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(0.4, 0, 0.1, name="tip")
    f.add_member(a, b, 4, fem.ALUMINIUM_6061_T6, fem.rectangle(0.02, 0.03))
    f.add_mass(b, 0.5, inertia_kgm2=(1e-4, 1e-4, 1e-4))
    f.fix(a)
    return fem.frame_to_dict(f)


def edited(change):
    doc = copy.deepcopy(small_document())
    change(doc)
    return doc


# Each edit gave a raw TypeError/KeyError or was silently ignored (a default used) before.
@pytest.mark.parametrize("change,message", [
    (lambda d: d.update(nodes=None), r"^nodes must be a list, got None \(NoneType\)"),
    (lambda d: d["nodes"][1].update(xyz_m=[0.4, 0.0]),
     r"^nodes\[1\]\.xyz_m must have shape \(3,\) \(m\), got shape \(2,\)"),
    (lambda d: d["nodes"][2].update(xyz_m=[0.1, None, 0.0]), r"^nodes\[2\]\.xyz_m must be an array of real numbers"),
    (lambda d: d["nodes"][0].update(index=3), r"^nodes\[0\]\.index is 3; nodes must be listed in index order"),
    (lambda d: d["nodes"][0].update(label="base"), r"^nodes\[0\] has unknown key\(s\) 'label'; allowed keys are 'index', 'name' \(optional\), 'xyz_m'"),
    (lambda d: d["elements"][3].update(shear_area_y=1e-4),
     r"^elements\[3\] has unknown key\(s\) 'shear_area_y'; allowed keys are .*'shear_area_y_m2'"),
    (lambda d: d["elements"][3].update(formulaton="paper"), r"^elements\[3\] has unknown key\(s\) 'formulaton'"),
    (lambda d: d["elements"][3].pop("shear_area_y_m2"), r"^elements\[3\] is missing the key\(s\) 'shear_area_y_m2'"),
    (lambda d: d["elements"][3].update(shear_area_y_m2=-1e-4),
     r"^elements\[3\]\.shear_area_y_m2 must be a finite number > 0 m² \(within \[1e-100, 1e\+100\]\), got -0\.0001"),
    (lambda d: d["elements"][0].update(E_pa="68.9e9"), r"^elements\[0\]\.E_pa must be .* got '68\.9e9' \(str\)"),
    (lambda d: d["elements"][0].update(E_pa=1e300), r"^elements\[0\]\.E_pa must be .* got 1e\+300"),
    (lambda d: d["elements"][0].update(nodes=[0, 99]), r"^elements\[0\]\.nodes\[1\] = 99 is not a node of the document \(it has nodes 0\.\.4\)"),
    (lambda d: d["elements"][0].update(nodes=[0]), r"^elements\[0\]\.nodes must be a list \[i, j\] of two node indices"),
    (lambda d: d["elements"][0].update(nodes=[0, 0]), r"^elements\[0\]: element 0 connects node 0 to itself"),
    (lambda d: d["elements"][0].update(rotary_inertia="yes"), r"^elements\[0\]\.rotary_inertia must be True or False, got 'yes'"),
    (lambda d: d["elements"][0].update(formulation="cubic"), r"^elements\[0\]\.formulation must be one of .* got 'cubic'"),
    (lambda d: d["elements"][0].update(index=2), r"^elements\[0\]\.index is 2; elements must be listed in index order"),
    (lambda d: d["elements"][0].update(ref_vector_z=[0.0, 1.0, 0.0]), r"^elements\[0\]\.ref_vector_z .* disagrees with local_axes\[2\]"),
    (lambda d: d["elements"][0].update(local_axes=[[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
     r"^elements\[0\]: element 0: local_axes must be a right-handed orthonormal 3x3 matrix whose first row is the member axis"),
    (lambda d: d["masses"][0].update(mass_kg=True), r"^masses\[0\]\.mass_kg must be a finite number >= 0 kg .* got True \(bool\)"),
    (lambda d: d["masses"][0].update(node=12), r"^masses\[0\]\.node = 12 is not a node of the document"),
    (lambda d: d["masses"][0].update(inertia_kgm2=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]), r"^masses\[0\]: nodal inertia_kgm2 must be symmetric"),
    (lambda d: d["masses"][0].update(offset=[0, 0, 0.1]), r"^masses\[0\] has unknown key\(s\) 'offset'; allowed keys are .*'offset_m' \(optional\)"),
    (lambda d: d["supports"][0].update(dofs="ux"), r"^supports\[0\]\.dofs must be a list of DOF names"),
    (lambda d: d["supports"][0].update(dofs=["ux", "phi"]), r"^supports\[0\]\.dofs: unknown DOF 'phi'"),
    (lambda d: d.update(hinges=[{"master": 0, "slave": 9, "axis": [0, 0, 1], "stifness_nm_per_rad": 5.0}]),
     r"^hinges\[0\] has unknown key\(s\) 'stifness_nm_per_rad'"),
    (lambda d: d.update(hinges=[{"master": 0, "slave": 1, "axis": [0, 0, 1]}]), r"^hinges\[0\]: hinge 0: node 0 .* apart; hinge nodes must coincide"),
    (lambda d: d.update(hinge=[]), r"^model has an unknown key 'hinge' .* Did you mean 'hinges'\?"),
    (lambda d: d.update(extra=[1, 2]), r"^model has an unknown key 'extra' holding \[1, 2\] \(list\)"),
    (lambda d: d["units"].update(length="mm"), r"^units must be \{'length': 'm'.* got \{'length': 'mm'"),
    (lambda d: d.update(dof_order=["uy", "ux", "uz", "rx", "ry", "rz"]), r"^dof_order must be \['ux', 'uy'"),
])
def test_malformed_document_names_the_path_value_and_what_is_allowed(change, message):
    with pytest.raises(fem.FEMInputError, match=message):
        fem.frame_from_dict(edited(change))


def test_application_metadata_is_carried_but_not_read():
    doc = edited(lambda d: d.update(provenance={"tool": "test", "pose_rad": [0.1, 0.2]}))
    rebuilt, plain = fem.frame_from_dict(doc), fem.frame_from_dict(small_document())
    s0, s1 = plain.assemble(), rebuilt.assemble()
    assert (s0.stiffness != s1.stiffness).nnz == 0 and (s0.mass != s1.mass).nnz == 0
