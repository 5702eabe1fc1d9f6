"""Natural frequencies vs the analytic Timoshenko clamped–free solution; convergence rates."""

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
    assert_allclose(analytic(timoshenko_cf, L, sec), eb_omegas(L, sec), rtol=2e-5)


def test_stocky_timoshenko_beam_first_three_frequencies(timoshenko_cf):
    L, sec = 0.5, fem.rectangle(0.02, 0.1)  # L/h = 5
    w_t = analytic(timoshenko_cf, L, sec)
    # shear and rotary inertia matter: 3 %, 17 %, 29 % below Euler-Bernoulli
    assert np.all(w_t / eb_omegas(L, sec) < [0.975, 0.84, 0.72])
    m = planar_cantilever(40, L, sec, "timoshenko")
    # achieved: 3.2e-6, 8.8e-5, 4.9e-4
    assert_allclose(m.omega_rad_s[:3], w_t, rtol=1e-3)
    assert_allclose(m.omega_rad_s[0], w_t[0], rtol=1e-5)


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
        assert np.min(np.abs(fr / w - 1)) < 1e-5


def test_paper_element_converges_quadratically(timoshenko_cf):
    L, sec = 0.5, fem.rectangle(0.02, 0.1)
    w = analytic(timoshenko_cf, L, sec, 1)[0]
    ns = np.array([4, 8, 16, 32, 64])
    err = np.array([planar_cantilever(n, L, sec, "paper").omega_rad_s[0] / w - 1 for n in ns])
    assert np.all(err > 0)  # too stiff, as derived
    slope = np.polyfit(np.log(L / ns), np.log(err), 1)[0]
    assert abs(slope - 2.0) < 0.3  # achieved 1.98
    # ~4 elements per span give ~1 % on the first bending frequency (achieved 0.69 %)
    assert 0.003 < err[0] < 0.015


def test_timoshenko_element_converges_and_is_more_accurate_than_paper(timoshenko_cf):
    L, sec = 0.5, fem.rectangle(0.02, 0.1)
    w = analytic(timoshenko_cf, L, sec, 1)[0]
    e_t = planar_cantilever(4, L, sec, "timoshenko").omega_rad_s[0] / w - 1
    e_p = planar_cantilever(4, L, sec, "paper").omega_rad_s[0] / w - 1
    assert 0 < e_t < e_p / 10


@pytest.mark.parametrize("form", ["paper", "timoshenko"])
def test_slender_limit_approaches_euler_bernoulli(form):
    L, sec = 1.0, fem.rectangle(0.02, 0.01)  # L/h = 100
    m = planar_cantilever(64, L, sec, form)
    assert_allclose(m.omega_rad_s[0], eb_omegas(L, sec)[0], rtol=2e-4)


def test_euler_bernoulli_element_converges_to_eb_theory():
    L, sec = 1.0, fem.rectangle(0.02, 0.01)
    m = planar_cantilever(32, L, sec, "euler-bernoulli")
    # EB element has no rotary inertia effect only if rotary_inertia=False; with it the error is O((h/L)^2)
    assert_allclose(m.omega_rad_s[:3], eb_omegas(L, sec), rtol=2e-3)
