"""Section and material properties against closed-form/tabulated values.

Tolerances: closed forms evaluated two ways differ by a few roundings (1e-15 for the same
formula, 1e-14 where the test groups the terms differently); tabulated values by half a
unit of their last digit.
"""

import math

import pytest
from numpy.testing import assert_allclose
from scipy.special import zeta

from cmrobot import fem
from cmrobot.fem.sections import rectangle_torsion_constant


def test_rectangle_area_and_moments_exact():
    s = fem.rectangle(0.02, 0.05)
    assert_allclose([s.area_m2, s.iy_m4, s.iz_m4, s.ip_m4],
                    [1e-3, 0.02 * 0.05**3 / 12, 0.05 * 0.02**3 / 12, 0.02 * 0.05**3 / 12 + 0.05 * 0.02**3 / 12],
                    rtol=1e-15)
    assert_allclose(s.shear_factors, (1.2, 1.2), rtol=1e-15)


@pytest.mark.parametrize("ratio,beta", [(1.0, 0.141), (1.5, 0.196), (2.0, 0.229), (3.0, 0.263),
                                        (5.0, 0.291), (10.0, 0.312)])
def test_rectangle_torsion_matches_timoshenko_goodier_table(ratio, beta):
    # J = beta a b^3 with a >= b; the table is rounded to 3 decimals -> half a unit in the last digit.
    b = 0.01
    J = fem.rectangle(ratio * b, b).j_m4
    assert_allclose(J / (ratio * b * b**3), beta, rtol=0, atol=5e-4)


def test_rectangle_torsion_thin_strip_asymptote_exact():
    # For a/b large, tanh(n pi a / 2b) = 1 and the series sums to (31/32) zeta(5):
    # J = a b^3/3 (1 - 192/pi^5 * 31/32 * zeta(5) * b/a)  (independent of the code's series loop).
    a, b = 1.0, 0.01
    expected = a * b**3 / 3 * (1 - 192 / math.pi**5 * (31 / 32) * zeta(5) * b / a)
    # the series' truncation after 2000 odd terms is ~1/(4 x 4000^4) = 1e-15 relative; the sum of
    # 2000 terms adds ~2000 eps of its first term times b/a = 1e-2: 1e-12
    assert_allclose(rectangle_torsion_constant(a, b, n_terms=2000), expected, rtol=1e-12)


def test_hollow_rectangle_square_bredt_and_exact_moments():
    b, t = 0.06, 0.004
    s = fem.hollow_rectangle(b, b, t)
    bi = b - 2 * t
    assert_allclose(s.area_m2, b * b - bi * bi, rtol=1e-14)
    assert_allclose(s.iy_m4, (b**4 - bi**4) / 12, rtol=1e-14)
    # Bredt for a square box: 4 A_m^2 t / s = t (b - t)^3
    assert_allclose(s.j_m4, t * (b - t) ** 3, rtol=1e-14)


def test_circle_and_tube_exact():
    d = 0.03
    c = fem.circle(d)
    assert_allclose([c.area_m2, c.iy_m4, c.j_m4], [math.pi * d**2 / 4, math.pi * d**4 / 64, math.pi * d**4 / 32],
                    rtol=1e-15)
    D, t = 0.05, 0.003
    tb = fem.tube(D, t)
    assert_allclose(tb.j_m4, math.pi * (D**4 - (D - 2 * t) ** 4) / 32, rtol=1e-14)
    assert_allclose(tb.ip_m4, tb.j_m4, rtol=1e-15)


def test_scaled_section_fitting_factors():
    s = fem.rectangle(0.02, 0.05)
    z = s.scaled(fA=0.9, fIy=1.1, fIz=0.8, fJ=0.7)
    assert_allclose([z.area_m2, z.iy_m4, z.iz_m4, z.j_m4, z.ip_m4],
                    [0.9 * s.area_m2, 1.1 * s.iy_m4, 0.8 * s.iz_m4, 0.7 * s.j_m4, 1.1 * s.iy_m4 + 0.8 * s.iz_m4],
                    rtol=1e-15)


def test_material_from_poisson_and_presets():
    m = fem.Material.from_poisson(200e9, 0.3, 7800.0)
    assert_allclose(m.G_pa, 200e9 / 2.6, rtol=1e-15)
    assert_allclose(m.poisson_ratio, 0.3, rtol=1e-14)  # E/(2G) - 1: cancellation of 1.3 - 1 -> 4 eps
    assert_allclose(fem.ALUMINIUM_6061_T6.E_pa, 68.9e9, rtol=0)
    assert_allclose(fem.BEARING_STEEL_52100.rho_kgm3, 7810.0, rtol=0)


@pytest.mark.parametrize("kwargs,bad", [
    (dict(E_pa=-1.0, G_pa=1e9, rho_kgm3=1.0), r"E_pa .* got -1\.0"),
    (dict(E_pa=1e9, G_pa=0.0, rho_kgm3=1.0), r"G_pa .* got 0\.0"),
    (dict(E_pa=1e9, G_pa=1e9, rho_kgm3=-2700.0), r"rho_kgm3 .* got -2700\.0"),
    (dict(E_pa=float("nan"), G_pa=1e9, rho_kgm3=1.0), r"E_pa .* got nan"),
])
def test_material_rejects_non_positive(kwargs, bad):
    with pytest.raises(fem.FEMInputError, match=bad):
        fem.Material(**kwargs)


def test_poisson_out_of_range():
    with pytest.raises(fem.FEMInputError, match=r"nu must lie in \(-1, 0\.5\), got 0\.6"):
        fem.Material.from_poisson(1e9, 0.6, 1.0)


@pytest.mark.parametrize("factory,args,bad", [
    (fem.rectangle, (0.0, 0.05), r"rectangle width_y_m .* got 0\.0"),
    (fem.rectangle, (0.02, -0.05), r"rectangle height_z_m .* got -0\.05"),
    (fem.rectangle, (float("nan"), 0.05), r"rectangle width_y_m .* got nan"),
    (fem.circle, (-0.01,), r"circle diameter_m .* got -0\.01"),
    (fem.tube, (0.05, 0.025), r"tube wall_m = 0\.025 m must be smaller than half the outer diameter"),
    (fem.tube, (0.05, 0.0), r"tube wall_m .* got 0\.0"),
    (fem.hollow_rectangle, (0.06, 0.04, 0.02), r"wall_m = 0\.02 m must be smaller than half"),
    (fem.hollow_rectangle, (0.06, 0.04, 0.03), r"wall_m = 0\.03 m must be smaller than half"),
])
def test_sections_reject_bad_dimensions(factory, args, bad):
    with pytest.raises(fem.FEMInputError, match=bad):
        factory(*args)


def test_section_rejects_nan_property_and_bad_fitting_factor():
    with pytest.raises(fem.FEMInputError, match=r"Section iy_m4 .* got nan"):
        fem.Section(area_m2=1e-3, iy_m4=float("nan"), iz_m4=1e-8, j_m4=1e-8)
    with pytest.raises(fem.FEMInputError, match=r"fitting factor fA .* got -0\.5"):
        fem.rectangle(0.02, 0.05).scaled(fA=-0.5)
