"""Natural frequencies vs the analytic Timoshenko clamped–free solution; convergence rates.

Tolerances are discretisation errors of the element (from its convergence rate) or of
the analytic limit being compared with, stated beside each check; the analytic roots are
found by brentq to 1e-14 relative.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cmrobot import fem

MAT = fem.ALUMINIUM_6061_T6
EB_ROOTS = np.array([1.8751040687, 4.6940911330, 7.8547574382])  # beta_n L of a clamped-free EB beam


def planar_cantilever(n, L, sec, form):
    """Cantilever along x restricted to x-z bending (uz, ry free) -> uses Iy."""
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    b = f.add_node(L, 0, 0)
    mem = f.add_member(a, b, n, MAT, sec, formulation=form)
    f.fix(a)
    for nd in mem.nodes[1:]:
        f.fix(nd, ("ux", "uy", "rx", "rz"))
    return fem.modal_analysis(f.assemble())


def eb_omegas(L, sec):
    return EB_ROOTS**2 * math.sqrt(MAT.E_pa * sec.iy_m4 / (MAT.rho_kgm3 * sec.area_m2 * L**4))


def analytic(tcf, L, sec, n=3):
    return tcf(MAT.E_pa, MAT.G_pa, MAT.rho_kgm3, sec.area_m2, sec.iy_m4, sec.shear_factors[1], L, n)


def test_analytic_solution_reduces_to_euler_bernoulli(timoshenko_cf):
    L, sec = 2.0, fem.rectangle(0.02, 0.002)  # L/h = 1000
    # shear and rotary inertia lower the n-th frequency by ~ (beta_n r)^2 (1 + E/(k G)) / 2 with
    # r^2 = I/(A L^2) = (h/L)^2/12 = 8.3e-8: for n = 3, 61.7 x 8.3e-8 x 4.2 / 2 = 1.1e-5 -> 2e-5
    assert_allclose(analytic(timoshenko_cf, L, sec), eb_omegas(L, sec), rtol=2e-5)


def test_stocky_timoshenko_beam_first_three_frequencies(timoshenko_cf):
    L, sec = 0.5, fem.rectangle(0.02, 0.1)  # L/h = 5
    w_t = analytic(timoshenko_cf, L, sec)
    # shear and rotary inertia matter: 3 %, 17 %, 29 % below Euler-Bernoulli
    assert np.all(w_t / eb_omegas(L, sec) < [0.975, 0.84, 0.72])
    e20, e40 = (planar_cantilever(n, L, sec, "timoshenko").omega_rad_s[:3] / w_t - 1 for n in (20, 40))
    # a consistent mass gives upper bounds (Rayleigh-Ritz), converging at second order in the
    # frequencies of this stocky beam (the shear/rotary-inertia part of the mass): the error halves
    # twice per mesh halving; 0.05 on the exponent covers the next term, O((beta_3 h_e)^2) = 4 %
    assert np.all(e40 > 0)
    assert_allclose(np.log2(e20 / e40), 2.0, atol=0.05)
    # hence 40 elements resolve the three modes to e20 / 4: < 0.1 % (mode 3), < 1e-5 (mode 1)
    assert np.all(e40 < 1e-3) and e40[0] < 1e-5


def test_timoshenko_frequencies_in_3d_both_planes(timoshenko_cf):
    # unrestrained 3-D cantilever: the bending frequencies of both planes appear
    L, sec = 0.5, fem.rectangle(0.05, 0.1)
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(L, 0, 0)
    f.add_member(a, b, 40, MAT, sec)
    f.fix(a)
    fr = fem.modal_analysis(f.assemble(), 12).omega_rad_s
    wz = timoshenko_cf(MAT.E_pa, MAT.G_pa, MAT.rho_kgm3, sec.area_m2, sec.iy_m4, 1.2, L, 1)[0]
    wy = timoshenko_cf(MAT.E_pa, MAT.G_pa, MAT.rho_kgm3, sec.area_m2, sec.iz_m4, 1.2, L, 1)[0]
    for w in (wy, wz):
        # first mode of each plane with 40 elements: below 1e-5 as in the planar case above (3e-6 at
        # L/h = 5; here L/h = 5 and 10, the slenderer plane converging faster)
        assert np.min(np.abs(fr / w - 1)) < 1e-5


def test_paper_element_converges_quadratically(timoshenko_cf):
    L, sec = 0.5, fem.rectangle(0.02, 0.1)
    w = analytic(timoshenko_cf, L, sec, 1)[0]
    ns = np.array([4, 8, 16, 32, 64])
    err = np.array([planar_cantilever(n, L, sec, "paper").omega_rad_s[0] / w - 1 for n in ns])
    assert np.all(err > 0)  # too stiff, as derived
    slope = np.polyfit(np.log(L / ns), np.log(err), 1)[0]
    # the element is the exact one with Phi -> Phi - 1 (too stiff by O(h^2)): second order; the
    # fit over 4..64 elements includes the pre-asymptotic coarse end, hence +-0.3 on the slope
    assert abs(slope - 2.0) < 0.3
    # design note (mechanism.md): ~4 elements per span give ~1 % on the first bending frequency;
    # the O(h^2) error constant puts 4 elements between 0.3 % and 1.5 %
    assert 0.003 < err[0] < 0.015


def test_timoshenko_element_converges_and_is_more_accurate_than_paper(timoshenko_cf):
    L, sec = 0.5, fem.rectangle(0.02, 0.1)
    w = analytic(timoshenko_cf, L, sec, 1)[0]
    e_t = planar_cantilever(4, L, sec, "timoshenko").omega_rad_s[0] / w - 1
    e_p = planar_cantilever(4, L, sec, "paper").omega_rad_s[0] / w - 1
    # fourth against second order: at 4 elements the exact element is > 10x more accurate
    assert 0 < e_t < e_p / 10


@pytest.mark.parametrize("form", ["paper", "timoshenko"])
def test_slender_limit_approaches_euler_bernoulli(form):
    L, sec = 1.0, fem.rectangle(0.02, 0.01)  # L/h = 100
    m = planar_cantilever(64, L, sec, form)
    # the Timoshenko correction at L/h = 100 is (beta_1 r)^2 (1 + E/(k G))/2 with r^2 = (h/L)^2/12:
    # 3.5 x 8.3e-6 x 4.2 / 2 = 6e-5 (the limit itself); the paper element adds its O(h^2) error,
    # 0.69 % at 4 elements (test above) / (64/4)^2 = 2.7e-5: 2e-4
    assert_allclose(m.omega_rad_s[0], eb_omegas(L, sec)[0], rtol=2e-4)


def test_euler_bernoulli_element_converges_to_eb_theory():
    L, sec = 1.0, fem.rectangle(0.02, 0.01)
    m = planar_cantilever(32, L, sec, "euler-bernoulli")
    # with rotary inertia (the default) the n-th frequency drops by ~ (beta_n r)^2 / 2 against
    # Euler-Bernoulli theory: r^2 = (h/L)^2/12 = 8.3e-6, n = 3: 61.7 x 8.3e-6 / 2 = 2.6e-4; the
    # cubic element adds (7.85/32)^4 = 3.6e-3 x a small constant: 2e-3
    assert_allclose(m.omega_rad_s[:3], eb_omegas(L, sec), rtol=2e-3)
