"""Bad model input raises FEMInputError naming the offending value."""

import pytest

from cmrobot import fem

MAT = fem.ALUMINIUM_6061_T6
SEC = fem.rectangle(0.02, 0.03)


def test_zero_length_element_names_element_and_nodes():
    f = fem.Frame()
    a = f.add_node(0.1, 0.2, 0.3, name="A")
    b = f.add_node(0.1, 0.2, 0.3, name="B")
    with pytest.raises(fem.FEMInputError, match=r"element 0 .*zero length.*node 0 \('A'\).*node 1 \('B'\)"):
        f.add_element(a, b, MAT, SEC)


def test_element_connecting_a_node_to_itself():
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match="element 0 connects node 0 to itself"):
        f.add_element(a, a, MAT, SEC)


def test_unknown_node_and_nan_coordinate():
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match="node 7"):
        f.add_element(a, 7, MAT, SEC)
    with pytest.raises(fem.FEMInputError, match="nan"):
        f.add_node(0.0, float("nan"), 1.0)


@pytest.mark.parametrize("mass,bad", [(-1.5, "-1.5"), (float("nan"), "nan")])
def test_bad_nodal_mass(mass, bad):
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match=bad):
        f.add_mass(a, mass)


def test_bad_inertia_tensor():
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match="-0.002"):
        f.add_mass(a, 1.0, inertia_kgm2=(1e-3, -2e-3, 1e-3))
    with pytest.raises(fem.FEMInputError, match="symmetric"):
        f.add_mass(a, 1.0, inertia_kgm2=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])


def test_bad_material_and_section_values():
    with pytest.raises(fem.FEMInputError, match="-70000000000.0"):
        fem.Material(E_pa=-7e10, G_pa=2.6e10, rho_kgm3=2700.0)
    with pytest.raises(fem.FEMInputError, match="0.0"):
        fem.Material(E_pa=7e10, G_pa=0.0, rho_kgm3=2700.0)
    with pytest.raises(fem.FEMInputError, match="-1.0"):
        fem.Material(E_pa=7e10, G_pa=2.6e10, rho_kgm3=-1.0)
    with pytest.raises(fem.FEMInputError, match="-0.02"):
        fem.rectangle(-0.02, 0.03)


def test_bad_hinge_input():
    f = fem.Frame()
    a, b, c = f.add_node(0, 0, 0), f.add_node(0, 0, 0), f.add_node(1, 0, 0)
    with pytest.raises(fem.FEMInputError, match="apart"):
        f.add_hinge(a, c, (0, 0, 1))
    with pytest.raises(fem.FEMInputError, match="-5.0"):
        f.add_hinge(a, b, (0, 0, 1), stiffness_nm_per_rad=-5.0)
    with pytest.raises(fem.FEMInputError, match="non-zero"):
        f.add_hinge(a, b, (0, 0, 0))


def test_bad_orientation_and_options():
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(0, 0, 1)
    with pytest.raises(fem.FEMInputError, match="parallel"):
        f.add_element(a, b, MAT, SEC, ref_vector=(0, 0, 5))
    with pytest.raises(fem.FEMInputError, match="at most one"):
        f.add_element(a, b, MAT, SEC, ref_vector=(1, 0, 0), roll_rad=0.1)
    with pytest.raises(fem.FEMInputError, match="'cubic'"):
        f.add_element(a, b, MAT, SEC, formulation="cubic")
    with pytest.raises(fem.FEMInputError, match="'qz'"):
        f.fix(a, ("qz",))


def test_support_on_hinge_slave_rejected():
    f = fem.Frame()
    a, b, c = f.add_node(0, 0, 0), f.add_node(0, 0, 0), f.add_node(1, 0, 0)
    f.add_element(b, c, MAT, SEC)
    f.add_hinge(a, b, (0, 0, 1), stiffness_nm_per_rad=10.0)
    f.fix(a)
    f.fix(b, ("ux",))
    with pytest.raises(fem.FEMInputError, match="slave"):
        f.assemble()
