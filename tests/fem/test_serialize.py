"""Model export/import round trip."""

import json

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


def test_schema_documents_properties(make_frame):
    frame, _ = make_frame()
    d = fem.frame_to_dict(frame)
    assert d["schema"] == "fem-frame/2" and d["units"]["length"] == "m"
    e = d["elements"][0]
    for key in ("E_pa", "G_pa", "rho_kgm3", "area_m2", "iy_m4", "iz_m4", "j_m4", "ip_m4", "shear_area_y_m2", "shear_area_z_m2",
                "formulation", "local_axes", "ref_vector_z", "torsional_inertia"):
        assert key in e
    el = frame.elements[0]
    assert_allclose(e["ref_vector_z"], el.rotation[2], rtol=0, atol=0)


def test_import_with_reference_vector_only(make_frame):
    frame, _ = make_frame()
    d = fem.frame_to_dict(frame)
    for e in d["elements"]:
        del e["local_axes"]
    back = fem.frame_from_dict(d)
    assert_allclose(fem.modal_analysis(back.assemble(), 10).frequencies_hz,
                    fem.modal_analysis(frame.assemble(), 10).frequencies_hz, rtol=1e-12)


def test_bad_schema_rejected():
    with pytest.raises(fem.FEMInputError, match="fem-frame/0"):
        fem.frame_from_dict({"schema": "fem-frame/0"})
    with pytest.raises(fem.FEMInputError, match="nodes"):
        fem.frame_from_dict({"schema": "fem-frame/2"})
