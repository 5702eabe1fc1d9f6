"""Frame assembly: rigid-body modes, invariance, hinges, mechanism detection, checks."""

import math

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from cmrobot import fem

MAT = fem.ALUMINIUM_6061_T6
EPS = float(np.finfo(float).eps)


def random_rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def rigid_body_vectors(xyz, ndof_full):
    """6 rigid motions (translations, rotations about the origin) in full DOFs."""
    R = np.zeros((ndof_full, 6))
    for i, x in enumerate(xyz):
        for d in range(3):
            R[6 * i + d, d] = 1.0
            e = np.zeros(3); e[d] = 1.0
            R[6 * i: 6 * i + 3, 3 + d] = np.cross(e, x)
            R[6 * i + 3 + d, 3 + d] = 1.0
    return R


def test_free_free_frame_has_exactly_six_rigid_body_modes(make_frame, eigen_rtol):
    frame, _ = make_frame(clamp=False, hinge=True, hinge_spring=5e3)
    with pytest.raises(fem.MechanismError):
        frame.assemble()
    s = frame.assemble(allow_free_modes=True)
    assert s.n_zero_stiffness_modes() == 6
    m = fem.modal_analysis(s)
    lam = m.eigenvalues_rad2_s2
    n = s.n_dof
    # the zero modes come out as sigma + 1/mu with sigma = -omega_7^2; their error is the solver's
    # round-off bound at omega^2 = 0 (eigen_rtol's formula: (0 - sigma)^2 dmu), a tiny fraction of omega_7^2
    K, M = s.stiffness_dense, s.mass_dense
    dmu = 10 * n * EPS * np.linalg.norm(M, 2) / np.linalg.eigvalsh(K + lam[6] * M).min()
    assert np.all(np.abs(lam[:6]) <= lam[6] ** 2 * dmu) and lam[6] ** 2 * dmu < 1e-6 * lam[6]
    # the elastic modes against an independent dense solve of the pencil (K, M) itself: its errors
    # are bounded by 10 n eps |K| |M^-1| (absolute), ours by eigen_rtol
    direct = sla.eigvalsh(K, M)
    bound = 10 * n * EPS * np.linalg.norm(K, 2) / np.linalg.eigvalsh(M).min() + eigen_rtol(m) * direct[6:]
    assert np.all(np.abs(lam[6:] - direct[6:]) <= bound)
    # the six zero modes span exactly the analytic rigid-body motions: the zero-mode subspace is
    # separated from mode 7 by a gap of omega_7^2 (half the inverted spectrum), so its round-off
    # is ~ n eps; 1e-10 flags any rigid motion missing from it
    Rb = rigid_body_vectors(s.node_xyz_m, s.n_full_dof)
    Phi6 = m.modes_full[:, :6]
    Mf = s.mass_full.toarray()
    proj = Phi6 @ (Phi6.T @ (Mf @ Rb))
    assert np.abs(proj - Rb).max() < 1e-10 * np.abs(Rb).max()
    # Cholesky re-orthonormalisation in the mass inner product: residual ~ n eps
    assert m.orthonormality_residual() < 10 * n * EPS


def test_rigid_rotation_and_translation_leave_frequencies_unchanged(make_frame, eigen_rtol):
    frame, _ = make_frame(hinge=True)
    f0 = fem.modal_analysis(frame.assemble(), 20).frequencies_hz
    for seed in (1, 2, 3):
        moved = frame.transformed(random_rotation(seed), translation_m=(1.5, -2.0, 0.7))
        m1 = fem.modal_analysis(moved.assemble(), 20)
        # the same eigenproblem in rotated coordinates: equal within the solver's round-off
        assert_allclose(m1.frequencies_hz, f0, rtol=eigen_rtol(m1, 20))


def test_modal_self_checks_and_sparse_dense_agree(make_frame, eigen_rtol):
    frame, _ = make_frame(n_per_member=6)
    s = frame.assemble()
    d = fem.modal_analysis(s, 10, method="dense")
    sp = fem.modal_analysis(s, 10, method="sparse")
    n = s.n_dof
    # ARPACK (shift-invert, tol = machine precision) and LAPACK solve the same problem: both
    # within the dense solver's round-off bound of the 10 lowest modes
    assert_allclose(sp.frequencies_hz, d.frequencies_hz, rtol=eigen_rtol(d, 10))
    assert d.orthonormality_residual() < 10 * n * EPS and sp.orthonormality_residual() < 10 * n * EPS
    # residual |K phi - w^2 M phi| / |K phi| of a mode accurate to eigen_rtol: the same bound
    assert d.eigen_residual() < eigen_rtol(d, 10)
    assert np.all(np.diff(d.frequencies_hz) >= 0)


def two_segment_cantilever(section, axis=(0.0, 0.0, 1.0), **hinge_kw):
    """Clamped beam along x, L1 = 0.3 m, hinge, L2 = 0.2 m."""
    f = fem.Frame()
    a = f.add_node(0, 0, 0, name="root")
    h1 = f.add_node(0.3, 0, 0, name="hinge master")
    h2 = f.add_node(0.3, 0, 0, name="hinge slave")
    tip = f.add_node(0.5, 0, 0, name="tip")
    f.add_member(a, h1, 3, MAT, section)
    f.add_member(h2, tip, 2, MAT, section)
    f.add_hinge(h1, h2, axis, **hinge_kw)
    f.fix(a)
    return f, tip, h2


def test_free_hinge_makes_mechanism_naming_the_hinge_node():
    f, tip, slave = two_segment_cantilever(fem.rectangle(0.02, 0.03))
    with pytest.raises(fem.MechanismError, match=r"hinge 0") as exc:
        f.assemble()
    assert exc.value.hinge == 0 and exc.value.node == slave and exc.value.n_modes == 1
    assert "node 2" in str(exc.value)  # slave node named
    assert "about [0.0, 0.0, 1.0];" in str(exc.value)  # the axis as plain numbers (not numpy's np.float64(...) reprs)


def test_hinge_releases_exactly_one_rotation_about_its_axis():
    axis = np.array([0.0, 0.6, 0.8])
    f, tip, slave = two_segment_cantilever(fem.circle(0.02), axis=axis)
    s = f.assemble(allow_free_modes=True)
    assert s.n_zero_stiffness_modes() == 1
    # free DOF count: 6 per node - 6 (clamp) - 6 (slave) + 1 (phi)
    assert s.n_dof == 6 * s.n_nodes - 6 - 6 + 1
    w, V = np.linalg.eigh(s.stiffness_dense)
    u = s.expand(V[:, 0])
    rel = u[6 * slave + 3: 6 * slave + 6] - u[6 * 1 + 3: 6 * 1 + 6]
    assert_allclose(u[6 * slave: 6 * slave + 3], u[6: 9], rtol=0, atol=0)  # T copies the master's rows
    # the slave's rotation is the master's plus phi a: their difference is along a up to the
    # rounding of the subtraction (a few eps of the rotations' size)
    assert np.linalg.norm(np.cross(rel, axis)) < 10 * EPS * np.abs(u[6 * slave + 3: 6 * slave + 6]).max()


@pytest.mark.parametrize("axis", [(0.0, 0.0, 1.0), (0.0, 0.6, 0.8)])
def test_hinge_spring_static_moments_closed_form(axis):
    k_rot, M0 = 750.0, 12.0
    sec = fem.circle(0.02)  # Iy = Iz so any transverse pin axis is a principal axis
    f, tip, slave = two_segment_cantilever(sec, axis=axis, stiffness_nm_per_rad=k_rot)
    s = f.assemble()
    a = np.array(axis) / np.linalg.norm(axis)
    EI, GJ, L = MAT.E_pa * sec.iz_m4, MAT.G_pa * sec.j_m4, 0.5
    # the elements are exact under end moments, so only LU round-off remains: kappa(K) eps with
    # kappa(K) = 4.4e6 for this model (numpy.linalg.cond) -> 1e-9; zero components to 1e-9 of the largest
    tol = 1e-9
    fv = np.zeros(s.n_full_dof); fv[6 * tip + 3: 6 * tip + 6] = M0 * a     # moment about the pin axis
    th = s.solve_static(fv)[6 * tip + 3: 6 * tip + 6]
    ref = M0 * (L / EI + 1.0 / k_rot) * a
    assert_allclose(th, ref, rtol=tol, atol=tol * np.abs(ref).max())
    b = np.cross(a, [1.0, 0.0, 0.0]); b /= np.linalg.norm(b)           # perpendicular bending: transmitted
    fv = np.zeros(s.n_full_dof); fv[6 * tip + 3: 6 * tip + 6] = M0 * b
    ref = M0 * L / EI * b
    assert_allclose(s.solve_static(fv)[6 * tip + 3: 6 * tip + 6], ref, rtol=tol, atol=tol * np.abs(ref).max())
    fv = np.zeros(s.n_full_dof); fv[6 * tip + 3] = M0                   # torsion: transmitted
    assert_allclose(s.solve_static(fv)[6 * tip + 3], M0 * L / GJ, rtol=tol)


def test_locked_hinge_equals_continuous_beam(eigen_rtol):
    sec = fem.rectangle(0.02, 0.03)
    f, _, _ = two_segment_cantilever(sec, locked=True)
    g = fem.Frame()
    a, b, c = g.add_node(0, 0, 0), g.add_node(0.3, 0, 0), g.add_node(0.5, 0, 0)
    g.add_member(a, b, 3, MAT, sec)
    g.add_member(b, c, 2, MAT, sec)
    g.fix(a)
    locked, continuous = fem.modal_analysis(f.assemble()), fem.modal_analysis(g.assemble())
    # a locked hinge eliminates the slave exactly: the same K and M up to rounding
    assert_allclose(locked.frequencies_hz, continuous.frequencies_hz, rtol=eigen_rtol(continuous))


def test_bar_on_torsional_spring_frequency_hand_formula():
    # Clamped root, hinge about z at the root, stiff light bar of length L with a tip point mass m.
    # Massless-bar hand formula: 1/k_tip = L^2/k_rot + L^3/(3EI) + L k/(GA); omega^2 = k_tip/m.
    k_rot, m_tip, L = 400.0, 2.0, 0.4
    light = fem.Material(E_pa=70e9, G_pa=26e9, rho_kgm3=1e-6)  # bar mass 1e-12 of the tip mass
    sec = fem.rectangle(0.02, 0.03)
    f = fem.Frame()
    root = f.add_node(0, 0, 0); s_ = f.add_node(0, 0, 0); tip = f.add_node(L, 0, 0)
    f.fix(root)
    f.add_hinge(root, s_, (0, 0, 1), stiffness_nm_per_rad=k_rot)
    f.add_member(s_, tip, 4, light, sec)
    f.add_mass(tip, m_tip)
    m = fem.modal_analysis(f.assemble(), 1)
    EI = light.E_pa * sec.iz_m4
    k_tip = 1.0 / (L**2 / k_rot + L**3 / (3 * EI) + L / (light.G_pa * sec.shear_area_y_m2))
    # the hand formula neglects the bar's own inertia, 1e-12 of the tip mass (relative frequency
    # shift ~ 1e-12), and the tip mass's rotary inertia (none given): rtol 1e-9 is round-off-limited
    assert_allclose(m.omega_rad_s[0], math.sqrt(k_tip / m_tip), rtol=1e-9)


def test_pinned_beam_torsion_mechanism_names_node_and_dof():
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1.0, 0, 0)
    f.add_member(a, b, 4, MAT, fem.rectangle(0.02, 0.03))
    f.fix(a, ("ux", "uy", "uz", "ry", "rz"))
    f.fix(b, ("uy", "uz"))
    with pytest.raises(fem.MechanismError, match=r"node \d+ rx") as exc:
        f.assemble()
    assert exc.value.dof == "rx" and exc.value.n_modes == 1


def test_unconnected_node_is_named():
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1.0, 0, 0)
    f.add_node(2.0, 0, 0, name="orphan")
    f.add_element(a, b, MAT, fem.rectangle(0.02, 0.03))
    f.fix(a)
    with pytest.raises(fem.MechanismError, match="orphan"):
        f.assemble()


def test_singular_mass_is_reported_with_the_dof():
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1.0, 0, 0)
    f.add_member(a, b, 2, MAT, fem.rectangle(0.02, 0.03), formulation="paper", rotary_inertia=False)
    f.fix(a)
    with pytest.raises(fem.FEMError, match=r"mass matrix .* r[yz]"):
        f.assemble()
    f.add_mass(b, 0.0, inertia_kgm2=(1e-4, 1e-4, 1e-4))
    f.add_mass(2, 0.0, inertia_kgm2=(1e-4, 1e-4, 1e-4))  # the mid node
    assert f.assemble().n_dof == 12


def test_assembled_matrices_symmetric_and_definite(make_frame):
    frame, _ = make_frame(hinge=True)
    s = frame.assemble()
    K, M = s.stiffness_dense, s.mass_dense
    assert np.abs(K - K.T).max() == 0.0  # symmetrised exactly by the assembly, (K + Kᵀ)/2
    assert np.linalg.eigvalsh(M).min() > 0
    assert np.linalg.eigvalsh(K).min() > 0  # supported -> positive definite


def test_nodal_inertia_tensor_is_assembled_in_world_axes():
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(0.5, 0, 0)
    f.add_element(a, b, MAT, fem.circle(0.01))
    J = np.array([[2.0, 0.3, 0.1], [0.3, 1.5, 0.2], [0.1, 0.2, 1.0]]) * 1e-3
    f.add_mass(b, 3.0, inertia_kgm2=J)
    s = f.assemble(allow_free_modes=True, check=False)
    base = fem.Frame(); a2, b2 = base.add_node(0, 0, 0), base.add_node(0.5, 0, 0)
    base.add_element(a2, b2, MAT, fem.circle(0.01))
    s0 = base.assemble(check=False)
    dM = (s.mass_full - s0.mass_full).toarray()[6:, 6:]
    # the difference of two assembled sums: rounding of entries of size <= 3 kg, i.e. ~ 3 eps
    assert_allclose(dM[:3, :3], 3.0 * np.eye(3), atol=10 * 3.0 * EPS)
    assert_allclose(dM[3:, 3:], J, atol=10 * 3.0 * EPS)


def test_chained_hinges_about_two_axes():
    # root (clamped) -> hinge z (k1) -> node b -> hinge y (k2) -> node c -> beam to tip
    k1, k2, M0, L = 300.0, 800.0, 5.0, 0.3
    sec = fem.circle(0.02)
    f = fem.Frame()
    root, b, c = f.add_node(0, 0, 0), f.add_node(0, 0, 0), f.add_node(0, 0, 0)
    tip = f.add_node(L, 0, 0)
    f.fix(root)
    f.add_hinge(root, b, (0, 0, 1), stiffness_nm_per_rad=k1)
    f.add_hinge(b, c, (0, 1, 0), stiffness_nm_per_rad=k2)
    f.add_member(c, tip, 3, MAT, sec)
    f.add_mass(b, 0.0, inertia_kgm2=(1e-5, 1e-5, 1e-5))
    s = f.assemble()
    EI = MAT.E_pa * sec.iz_m4
    for d, k in ((5, k1), (4, k2)):
        fv = s.force_vector(tip, d, M0)
        # exact under an end moment; LU round-off kappa(K) eps (kappa ~ 1e6 here) -> 1e-9
        assert_allclose(s.solve_static(fv)[6 * tip + d], M0 * (1 / k + L / EI), rtol=1e-9)


def test_mechanism_check_sparse_path(monkeypatch):
    import cmrobot.fem.system as system
    monkeypatch.setattr(system, "DENSE_CHECK_LIMIT", 5)
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1.0, 0, 0)
    f.add_member(a, b, 4, MAT, fem.rectangle(0.02, 0.03))
    f.fix(a, ("ux", "uy", "uz", "ry", "rz"))
    f.fix(b, ("uy", "uz"))
    with pytest.raises(fem.MechanismError, match="rx"):
        f.assemble()
    f.fix(b, ("rx",))
    assert f.assemble().n_dof == 5 * 6 - 5 - 3


def test_eccentric_mass_has_the_exact_rigid_body_kinetic_energy():
    """A body offset by d from its node: for any rigid motion (v, w) of the node,
    u^T M u equals twice the body's kinetic energy, m |v + w x d|^2 + w^T I_c w."""
    rng = np.random.default_rng(7)
    f = fem.Frame()
    a = f.add_node(0.0, 0.0, 0.0)
    d = np.array([0.12, -0.05, 0.3])
    tensor = np.array([[2e-2, 1e-3, 0.0], [1e-3, 3e-2, -2e-3], [0.0, -2e-3, 1e-2]])
    f.add_mass(a, 3.5, inertia_kgm2=tensor, offset_m=d)
    block = f.masses[0].block()
    for _ in range(5):
        v, w = rng.normal(size=3), rng.normal(size=3)
        expected = 3.5 * np.sum((v + np.cross(w, d)) ** 2) + w @ tensor @ w
        # a 6x6 quadratic form against the same energy summed otherwise: ~ 36 roundings
        np.testing.assert_allclose(np.r_[v, w] @ block @ np.r_[v, w], expected, rtol=100 * EPS)


def test_eccentric_mass_offset_must_be_finite():
    f = fem.Frame()
    a = f.add_node(0.0, 0.0, 0.0)
    with pytest.raises(fem.FEMInputError, match="offset_m"):
        f.add_mass(a, 1.0, offset_m=(0.0, np.nan, 0.0))
