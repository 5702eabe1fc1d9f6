"""Warping-function section properties (sectionproperties) against exact and hand results."""

from __future__ import annotations

import pytest
from numpy.testing import assert_allclose

from cmrobot import fem
from cmrobot.fem.sections import rectangle_torsion_constant

pytest.importorskip("sectionproperties", reason="the warping-function solver needs sectionproperties")

from cmrobot.fem.section_solver import warping_rectangle  # noqa: E402


def cowper_thin_box_k(*, depth: float, width: float, nu: float = 0.0) -> float:
    """Cowper's shear coefficient A_s/A of a thin-walled box of uniform wall, shear along ``depth``."""
    m = n = width / depth
    num = 10 * (1 + nu) * (1 + 3 * m) ** 2
    den = (12 + 72 * m + 150 * m**2 + 90 * m**3) + nu * (11 + 66 * m + 135 * m**2 + 90 * m**3) \
        + 10 * n**2 * ((3 + nu) * m + 3 * m**2)
    return num / den


def test_solid_rectangle_limits_are_exact():
    b, h = 0.05, 0.08
    s = warping_rectangle(b, h)
    # polygon integrals: exact up to round-off
    assert_allclose([s.area_m2, s.iy_m4, s.iz_m4], [b * h, b * h**3 / 12, h * b**3 / 12], rtol=1e-12)
    # J against the Saint-Venant series; shear areas with nu = 0 against 5/6 A (k = 6/5): both carry
    # the discretisation error of the default mesh; for a solid section (smooth warping function,
    # quadratic triangles) it is far below the 1e-3 a thin box needs (test below): 1e-4
    assert_allclose(s.j_m4, rectangle_torsion_constant(b, h), rtol=1e-4)
    assert_allclose([s.shear_area_y_m2, s.shear_area_z_m2], [b * h / 1.2] * 2, rtol=1e-4)


def test_thin_box_differs_from_the_hand_formulas_as_the_theory_says():
    b, h, t = 0.10, 0.16, 0.002  # the big arm: b along the pin, h in the arm plane
    s = warping_rectangle(b, h, t)
    hand = fem.hollow_rectangle(b, h, t)
    assert_allclose([s.area_m2, s.iy_m4, s.iz_m4], [hand.area_m2, hand.iy_m4, hand.iz_m4], rtol=1e-12)
    # Bredt's thin-wall J is an approximation good to a few per cent for t << b, h
    assert_allclose(s.j_m4, hand.j_m4, rtol=0.02)
    # Cowper's (1966) thin-walled closed-form shear coefficients (an independent theory; it
    # neglects the O(t/b) wall thickness at the corners: within 2 %)
    assert_allclose(s.shear_area_z_m2, cowper_thin_box_k(depth=h, width=b) * s.area_m2, rtol=0.02)
    assert_allclose(s.shear_area_y_m2, cowper_thin_box_k(depth=b, width=h) * s.area_m2, rtol=0.02)
    assert s.shear_area_z_m2 < hand.shear_area_z_m2 / 1.4 and s.shear_area_y_m2 < hand.shear_area_y_m2 / 2.8


def test_mesh_convergence_below_a_tenth_of_a_percent():
    coarse = warping_rectangle(0.02, 0.05, 0.0015)
    fine = warping_rectangle(0.02, 0.05, 0.0015, elements_per_area=1600)
    # the documented accuracy of the default mesh (< 0.1 %): the 4x finer mesh halves the element
    # size, so for a converging method the default mesh's error is of the order of this difference
    assert_allclose([coarse.j_m4, coarse.shear_area_y_m2, coarse.shear_area_z_m2],
                    [fine.j_m4, fine.shear_area_y_m2, fine.shear_area_z_m2], rtol=1e-3)


def test_poissons_ratio_moves_solid_but_not_thin_shear_areas():
    solid0, solid3 = warping_rectangle(0.05, 0.08), warping_rectangle(0.05, 0.08, poissons_ratio=0.33)
    assert solid3.shear_area_y_m2 < 0.98 * solid0.shear_area_y_m2  # Pilkey's energy definition
    box0, box3 = warping_rectangle(0.1, 0.16, 0.002), warping_rectangle(0.1, 0.16, 0.002, poissons_ratio=0.33)
    # the module's claim (docstring of warping_rectangle): nu changes a thin box's shear areas by
    # ~1e-5 relative, checked here to 1e-4, while it moves the solid section's by > 2 % (above)
    assert_allclose(box3.shear_area_y_m2, box0.shear_area_y_m2, rtol=1e-4)


@pytest.mark.parametrize("kwargs", [dict(wall_m=0.05), dict(wall_m=-1.0), dict(poissons_ratio=0.6),
                                    dict(elements_per_area=5)])
def test_bad_section_input(kwargs):
    with pytest.raises(fem.FEMInputError):
        warping_rectangle(0.1, 0.1, **kwargs)


def test_section_mesh_sets_the_default_mesh_inside_its_block_only():
    from cmrobot.fem import section_solver as ss

    assert ss.current_section_mesh() == ss.DEFAULT_ELEMENTS_PER_AREA
    with ss.section_mesh(100) as n:
        assert n == 100 and ss.current_section_mesh() == 100
        inside = ss.warping_rectangle(0.02, 0.05, 0.0015)
        assert inside == ss.warping_rectangle(0.02, 0.05, 0.0015, elements_per_area=100)
        assert inside.j_m4 != ss.warping_rectangle(0.02, 0.05, 0.0015, elements_per_area=400).j_m4  # another mesh
    assert ss.current_section_mesh() == ss.DEFAULT_ELEMENTS_PER_AREA
    assert ss.warping_rectangle(0.02, 0.05, 0.0015) == ss.warping_rectangle(0.02, 0.05, 0.0015, elements_per_area=400)
    with pytest.raises(ValueError, match="elements_per_area"), ss.section_mesh(5):
        pass
    with pytest.raises(RuntimeError), ss.section_mesh(50):  # left on an exception too
        raise RuntimeError
    assert ss.current_section_mesh() == ss.DEFAULT_ELEMENTS_PER_AREA
