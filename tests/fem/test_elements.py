"""Element matrices: rigid-body modes, independent re-derivation by quadrature.

Tolerances: every check is exact in exact arithmetic (closed forms, or 8-point Gauss
quadrature, exact for the polynomials of degree <= 6 integrated here), so they bound the
round-off of sums of at most a few dozen terms: ~1e-14 relative; 1e-12 is used where a
sum involves entries of very different size (Φ = O(1), L = 0.12 m), relative to the
largest entry.
"""


import numpy as np
import pytest
from numpy.testing import assert_allclose

from cmrobot import fem
from cmrobot.fem.elements import BeamProperties, local_mass, local_stiffness

MAT = fem.Material(E_pa=70e9, G_pa=26e9, rho_kgm3=2700.0)
_RECT = fem.rectangle(0.03, 0.05)
# unequal shear areas (as a thin box has): each bending plane must use its own
SEC = fem.Section(area_m2=_RECT.area_m2, iy_m4=_RECT.iy_m4, iz_m4=_RECT.iz_m4, j_m4=_RECT.j_m4,
                  shear_area_y_m2=0.35 * _RECT.area_m2, shear_area_z_m2=0.75 * _RECT.area_m2)
PROPS = BeamProperties.from_material_section(MAT, SEC)
L = 0.12  # stocky element: Phi is O(1)
XY = [1, 5, 7, 11]
XZ = [2, 4, 8, 10]


def local_rigid_modes(L):
    """Columns: 3 translations and 3 rotations (about node 1) in local DOFs."""
    R = np.zeros((12, 6))
    for d in range(3):
        R[d, d] = R[6 + d, d] = 1.0
    R[3, 3] = R[9, 3] = 1.0              # rotation about x
    R[4, 4] = R[10, 4] = 1.0; R[8, 4] = -L  # about y: w = -x theta
    R[5, 5] = R[11, 5] = 1.0; R[7, 5] = L   # about z: v = +x theta
    return R


@pytest.mark.parametrize("form", fem.FORMULATIONS)
def test_rigid_body_modes_give_zero_force(form):
    K = local_stiffness(PROPS, L, form)
    R = local_rigid_modes(L)
    assert np.abs(K @ R).max() <= 1e-12 * np.abs(K).max() * L  # sums of 12 products, |R| <= L
    w = np.linalg.eigvalsh(K)
    # zero eigenvalues come out at ~ 12 eps max(w) = 3e-15 max(w); the smallest elastic one is
    # 7e-5 max(w) for this stocky element: 1e-10 separates them by orders of magnitude both ways
    assert (np.abs(w) < 1e-10 * w.max()).sum() == 6  # exactly six zero-energy modes
    assert_allclose(K, K.T, rtol=0, atol=0)


@pytest.mark.parametrize("form", fem.FORMULATIONS)
def test_global_rigid_motion_zero_force_any_orientation(form):
    rng = np.random.default_rng(1)
    for _ in range(20):
        xi, xj = rng.normal(size=3), rng.normal(size=3)
        em = fem.element_matrices(xi, xj, MAT, SEC, form, roll_rad=rng.uniform(-3, 3))
        w, x0 = rng.normal(size=3), rng.normal(size=3)
        v = rng.normal(size=3)
        u = np.r_[v + np.cross(w, xi - x0), w, v + np.cross(w, xj - x0), w]
        # R^T K R u with |x| ~ 3: three products of 12 terms and coordinates up to ~3 (random
        # normal points): ~1e-14 of |K||u|; 1e-11 leaves room for the cancellation of K's
        # large translational and small rotational parts
        assert np.abs(em.stiffness @ u).max() <= 1e-11 * np.abs(em.stiffness).max() * np.abs(u).max()


def timoshenko_shape_functions(xi, L, phi):
    """Friedman & Kosmatka (1993) interdependent interpolation (v, theta) for DOFs (v1, t1, v2, t2)."""
    c = 1.0 / (1.0 + phi)
    N = c * np.array([2 * xi**3 - 3 * xi**2 - phi * xi + 1 + phi,
                      L * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
                      -(2 * xi**3 - 3 * xi**2 - phi * xi),
                      L * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi)])
    dN = c * np.array([6 * xi**2 - 6 * xi - phi,
                       L * (3 * xi**2 - (4 + phi) * xi + (1 + phi / 2)),
                       -(6 * xi**2 - 6 * xi - phi),
                       L * (3 * xi**2 - (2 - phi) * xi - phi / 2)]) / L
    T = c * np.array([6 * (xi**2 - xi) / L, 3 * xi**2 - (4 + phi) * xi + 1 + phi,
                      -6 * (xi**2 - xi) / L, 3 * xi**2 - (2 - phi) * xi])
    dT = c * np.array([6 * (2 * xi - 1) / L, 6 * xi - (4 + phi), -6 * (2 * xi - 1) / L, 6 * xi - (2 - phi)]) / L
    return N, dN, T, dT


def quadrature_bending(EI, GAk, rhoA, rhoI, L, phi):
    x, w = np.polynomial.legendre.leggauss(8)
    xi = 0.5 * (x + 1.0)
    K = np.zeros((4, 4)); M = np.zeros((4, 4))
    for s, wt in zip(xi, 0.5 * w * L):
        N, dN, T, dT = timoshenko_shape_functions(s, L, phi)
        g = dN - T
        K += wt * (EI * np.outer(dT, dT) + GAk * np.outer(g, g))
        M += wt * (rhoA * np.outer(N, N) + rhoI * np.outer(T, T))
    return K, M


def test_timoshenko_element_equals_energy_quadrature_of_shape_functions():
    K = local_stiffness(PROPS, L, "timoshenko")
    M = local_mass(PROPS, L, "timoshenko")
    phi_y, phi_z = PROPS.phi(L)
    assert phi_y > 0.1 and phi_z > 0.1  # shear really matters here
    Kq, Mq = quadrature_bending(MAT.E_pa * SEC.iz_m4, MAT.G_pa * SEC.shear_area_y_m2, MAT.rho_kgm3 * SEC.area_m2,
                                MAT.rho_kgm3 * SEC.iz_m4, L, phi_y)
    assert_allclose(K[np.ix_(XY, XY)], Kq, rtol=1e-12, atol=1e-12 * np.abs(Kq).max())
    assert_allclose(M[np.ix_(XY, XY)], Mq, rtol=1e-12, atol=1e-12 * np.abs(Mq).max())
    S = np.diag([1.0, -1.0, 1.0, -1.0])  # theta_y = -w'
    Kq, Mq = quadrature_bending(MAT.E_pa * SEC.iy_m4, MAT.G_pa * SEC.shear_area_z_m2, MAT.rho_kgm3 * SEC.area_m2,
                                MAT.rho_kgm3 * SEC.iy_m4, L, phi_z)
    assert_allclose(K[np.ix_(XZ, XZ)], S @ Kq @ S, rtol=1e-12, atol=1e-12 * np.abs(Kq).max())
    assert_allclose(M[np.ix_(XZ, XZ)], S @ Mq @ S, rtol=1e-12, atol=1e-12 * np.abs(Mq).max())


def test_euler_bernoulli_mass_is_textbook_420_matrix():
    M = local_mass(PROPS, L, "euler-bernoulli", rotary_inertia=False)
    m = MAT.rho_kgm3 * SEC.area_m2 * L / 420.0
    ref = m * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                        [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])
    assert_allclose(M[np.ix_(XY, XY)], ref, rtol=1e-14, atol=1e-16 * np.abs(ref).max())  # a few roundings


def test_paper_element_equals_one_point_shear_integration():
    K = local_stiffness(PROPS, L, "paper")
    EI, GAk = MAT.E_pa * SEC.iz_m4, MAT.G_pa * SEC.shear_area_y_m2
    # linear v, theta: bending B_b = [0, -1/l, 0, 1/l]; shear at mid-point B_s = [-1/l, -1/2, 1/l, -1/2]
    Bb = np.array([0, -1 / L, 0, 1 / L])
    Bs = np.array([-1 / L, -0.5, 1 / L, -0.5])
    ref = EI * L * np.outer(Bb, Bb) + GAk * L * np.outer(Bs, Bs)
    assert_allclose(K[np.ix_(XY, XY)], ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    assert_allclose(K[0, 0], MAT.E_pa * SEC.area_m2 / L, rtol=1e-15)  # 2 roundings
    assert_allclose(K[3, 3], MAT.G_pa * SEC.j_m4 / L, rtol=1e-15)


def test_paper_element_is_przemieniecki_with_phi_minus_one():
    # Derived relation (module docstring): reduced-integration linear element == exact element with Phi-1.
    K = local_stiffness(PROPS, L, "paper")
    EI = MAT.E_pa * SEC.iz_m4
    phi = PROPS.phi(L)[0] - 1.0
    c = EI / ((1 + phi) * L**3)
    ref = c * np.array([[12, 6 * L, -12, 6 * L], [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
                        [-12, -6 * L, 12, -6 * L], [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2]])
    assert_allclose(K[np.ix_(XY, XY)], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("form", fem.FORMULATIONS)
def test_mass_rigid_body_kinetic_energy_exact(form):
    M = local_mass(PROPS, L, form)
    R = local_rigid_modes(L)
    rho, A = MAT.rho_kgm3, SEC.area_m2
    # quadratic forms of 12 x 12 entries (~150 roundings, all of one sign for translations): 1e-13
    assert_allclose(np.diag(R.T @ M @ R)[:3], rho * A * L, rtol=1e-13)
    assert_allclose(R[:, 3] @ M @ R[:, 3], rho * SEC.ip_m4 * L, rtol=1e-13)  # polar moment, not J
    # rotation about z through node 1: rho A L^3/3 + rotary inertia rho Iz L
    assert_allclose(R[:, 5] @ M @ R[:, 5], rho * A * L**3 / 3 + rho * SEC.iz_m4 * L, rtol=1e-13)
    assert_allclose(R[:, 4] @ M @ R[:, 4], rho * A * L**3 / 3 + rho * SEC.iy_m4 * L, rtol=1e-13)
    assert np.linalg.eigvalsh(M).min() > 0


def test_torsional_inertia_conventions_differ_by_ip_over_j():
    Mp = local_mass(PROPS, L, "timoshenko", torsional_inertia="polar")
    Mj = local_mass(PROPS, L, "timoshenko", torsional_inertia="torsion_constant")
    assert_allclose(Mj[3, 3] / Mp[3, 3], SEC.j_m4 / SEC.ip_m4, rtol=1e-14)  # the same products
    # 2:1 rectangle: J = 0.229 a b^3 (table), Ip = (a b^3 + b a^3)/12 -> J/Ip = 0.229*2/(10/12) = 0.5496,
    # i.e. rho*J underestimates the torsional mass moment of inertia by 45 %. The table's 0.229 is
    # rounded to +-5e-4, i.e. +-5e-4 x 2/(10/12) = +-1.2e-3 on the ratio
    s = fem.rectangle(0.02, 0.04)
    assert s.j_m4 / s.ip_m4 == pytest.approx(0.229 * 2 / (10 / 12), abs=1.2e-3)


def test_paper_without_rotary_inertia_has_zero_bending_rotation_mass():
    M = local_mass(PROPS, L, "paper", rotary_inertia=False)
    assert_allclose(M[np.ix_([4, 5, 10, 11], [4, 5, 10, 11])], 0.0, atol=0)


def test_unknown_formulation_rejected():
    with pytest.raises(fem.FEMInputError, match="bogus"):
        local_stiffness(PROPS, L, "bogus")
    with pytest.raises(fem.FEMInputError, match="-0.1"):
        local_mass(PROPS, -0.1)
