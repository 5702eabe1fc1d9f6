"""Static cantilever deflections against closed-form beam theory.

Tolerances: the Timoshenko and Euler–Bernoulli elements are nodally exact for a
prismatic cantilever with a tip load and the paper element's n-element deflection has
the closed form used below, so the only error is the round-off of the sparse LU solve,
bounded by κ(K)·ε; κ(K) ≤ 1.7e6 for these models (1 to 8 elements, measured with
numpy.linalg.cond), i.e. ≤ 3.7e-10 — hence rtol = 1e-9, and for components that vanish
in theory an atol of 1e-9 times the largest component of the same vector.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cmrobot import fem

MAT = fem.Material(E_pa=70e9, G_pa=26e9, rho_kgm3=2700.0)
# Iy != Iz and unequal shear areas (as a thin box has), so that each bending plane must
# use its own shear area: plane x-z (Iy) the shear area along z, plane x-y (Iz) along y
_RECT = fem.rectangle(0.03, 0.05)
SEC = fem.Section(area_m2=_RECT.area_m2, iy_m4=_RECT.iy_m4, iz_m4=_RECT.iz_m4, j_m4=_RECT.j_m4,
                  shear_area_y_m2=0.3 * _RECT.area_m2, shear_area_z_m2=0.7 * _RECT.area_m2)
L, P = 0.4, 120.0
E, G, A = MAT.E_pa, MAT.G_pa, SEC.area_m2
SHEAR_AREA = {SEC.iz_m4: SEC.shear_area_y_m2, SEC.iy_m4: SEC.shear_area_z_m2}


def flex(I, shear=True):
    """Tip flexibility (m/N) of a cantilever under a tip load bending about the axis of I."""
    return L**3 / (3 * E * I) + (L / (G * SHEAR_AREA[I]) if shear else 0.0)


def cantilever(n, form="timoshenko", axis=(1.0, 0.0, 0.0), **kw):
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    b = f.add_node(*(L * np.asarray(axis) / np.linalg.norm(axis)))
    f.add_member(a, b, n, MAT, SEC, formulation=form, **kw)
    f.fix(a)
    return f.assemble(), b


@pytest.mark.parametrize("n", [1, 3, 8])
def test_timoshenko_tip_deflection_exact_both_planes(n):
    s, tip = cantilever(n)
    uy = s.solve_static(s.force_vector(tip, "uy", P))
    uz = s.solve_static(s.force_vector(tip, "uz", P))
    assert_allclose(uy[6 * tip + 1], P * flex(SEC.iz_m4), rtol=1e-9)
    assert_allclose(uz[6 * tip + 2], P * flex(SEC.iy_m4), rtol=1e-9)
    # tip rotations: P L^2 / (2 E I), theta_z = +v', theta_y = -w'
    assert_allclose(uy[6 * tip + 5], P * L**2 / (2 * E * SEC.iz_m4), rtol=1e-9)
    assert_allclose(uz[6 * tip + 4], -P * L**2 / (2 * E * SEC.iy_m4), rtol=1e-9)


@pytest.mark.parametrize("n", [1, 4])
def test_euler_bernoulli_tip_deflection(n):
    s, tip = cantilever(n, "euler-bernoulli")
    u = s.solve_static(s.force_vector(tip, "uy", P))
    assert_allclose(u[6 * tip + 1], P * flex(SEC.iz_m4, shear=False), rtol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_paper_element_tip_deflection_closed_form(n):
    # Linear reduced-integration element: PL^3/(3EI) (1 - 1/(4 n^2)) + P L/(G A_s), exact for n elements.
    s, tip = cantilever(n, "paper")
    u = s.solve_static(s.force_vector(tip, "uz", P))
    expected = P * (L**3 / (3 * E * SEC.iy_m4) * (1 - 1 / (4 * n * n)) + L / (G * SEC.shear_area_z_m2))
    assert_allclose(u[6 * tip + 2], expected, rtol=1e-9)


@pytest.mark.parametrize("alpha", [0.4, -1.1, 2.5])
def test_rolled_section_couples_planes_as_theory(alpha):
    s, tip = cantilever(3, roll_rad=alpha)
    u = s.solve_static(s.force_vector(tip, "uy", P))
    c, si = math.cos(alpha), math.sin(alpha)
    fz, fy = flex(SEC.iz_m4), flex(SEC.iy_m4)
    # local y' = (0, c, s), z' = (0, -s, c): global y = c^2 f_Iz + s^2 f_Iy, global z = c s (f_Iz - f_Iy)
    assert_allclose(u[6 * tip + 1], P * (c * c * fz + si * si * fy), rtol=1e-9)
    assert_allclose(u[6 * tip + 2], P * c * si * (fz - fy), rtol=1e-9, atol=1e-9 * P * fz)


def test_oblique_member_with_reference_vector():
    axis = np.array([0.3, -0.5, 0.8])
    axis /= np.linalg.norm(axis)
    ref = np.array([1.0, 1.0, 0.0])
    s, tip = cantilever(4, axis=axis, ref_vector=ref)
    ez = ref - (ref @ axis) * axis
    ez /= np.linalg.norm(ez)
    ey = np.cross(ez, axis)
    for d, I in ((ey, SEC.iz_m4), (ez, SEC.iy_m4)):
        f = np.zeros(s.n_full_dof)
        f[6 * tip: 6 * tip + 3] = P * d
        u = s.solve_static(f)[6 * tip: 6 * tip + 3]
        assert_allclose(u, P * flex(I) * d, rtol=1e-9, atol=1e-9 * P * flex(I))
    f = np.zeros(s.n_full_dof)
    f[6 * tip: 6 * tip + 3] = P * axis
    assert_allclose(s.solve_static(f)[6 * tip: 6 * tip + 3], P * L / (E * A) * axis, rtol=1e-9,
                    atol=1e-9 * P * L / (E * A))
    f = np.zeros(s.n_full_dof)
    f[6 * tip + 3: 6 * tip + 6] = P * axis  # torque
    assert_allclose(s.solve_static(f)[6 * tip + 3: 6 * tip + 6], P * L / (G * SEC.j_m4) * axis, rtol=1e-9,
                    atol=1e-9 * P * L / (G * SEC.j_m4))
