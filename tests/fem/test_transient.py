"""Transient analysis: exactness, energy conservation, agreement between solvers.

Tolerances: where two methods are equal in exact arithmetic, they differ by round-off
of the eigen-solution (the dominant low modes are accurate to ~1e-11, see the
``eigen_rtol`` fixture) and of the step recurrences, whose amplification matrices have
spectral radius <= 1 (stable schemes), so that round-off grows at most linearly with the
number of steps N: N ε κ with κ the condition number of the factorised matrix
(κ(K_eff) ≈ 1.6e6 for the test frame at dt = 0.1 ms) — about 1e-10 × the response for
N = 1000. Discretisation errors are checked by their convergence rate instead.
"""

import math

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose
from scipy.integrate import trapezoid

from cmrobot import fem

MAT = fem.ALUMINIUM_6061_T6


def small_cantilever(n=4, L=0.4, sec=None, tip_mass=0.5):
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(L, 0.0, 0.1)
    f.add_member(a, b, n, MAT, sec or fem.rectangle(0.02, 0.03), ref_vector=(0, 0.3, 1))
    if tip_mass:
        f.add_mass(b, tip_mass, inertia_kgm2=(1e-4, 2e-4, 2e-4))
    f.fix(a)
    return f.assemble(), b


def expm_reference(system, F_full, g, dt, damping, outputs):
    """Exact response of the full first-order system for a piecewise-linear load f = F g(t).

    z = [q, qdot]; augmented with (g, gdot) and propagated by one matrix exponential per step
    (no modal decomposition involved).
    """
    K, M = system.stiffness_dense, system.mass_dense
    C = damping.matrix(M, K)
    n = K.shape[0]
    Minv = np.linalg.inv(M)
    b = Minv @ system.reduce(F_full)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ K
    A[n:2 * n, n:2 * n] = -Minv @ C
    A[n:2 * n, 2 * n] = b
    A[2 * n, 2 * n + 1] = 1.0
    X = sla.expm(A * dt)
    S = system.output_matrix(outputs)
    z = np.zeros(2 * n)
    Y = [S @ z[:n]]
    for j in range(g.size - 1):
        r = (g[j + 1] - g[j]) / dt
        z = X[:2 * n, :2 * n] @ z + X[:2 * n, 2 * n] * g[j] + X[:2 * n, 2 * n + 1] * r
        Y.append(S @ z[:n])
    return np.array(Y)


@pytest.mark.parametrize("history", [fem.HalfSinePulse(-50.0, 0.003),
                                     fem.RectangularPulse(-50.0, 0.002, start_s=0.001),
                                     fem.SampledHistory([0.0, 0.0011, 0.0023, 0.004], [0.0, 30.0, -10.0, 0.0])])
def test_modal_exact_equals_matrix_exponential_of_full_system(history):
    s, tip = small_cantilever()
    d = fem.RayleighDamping.from_ratios(30.0, 0.02, 2000.0, 0.03)
    dt, T = 1e-4, 0.02
    out = [(tip, "uy"), (tip, "uz"), (tip, "rx")]
    r = fem.simulate(s, duration_s=T, dt_s=dt, outputs=out, loads=[fem.NodalLoad(history, tip, "uy")],
                     damping=d, method="modal-exact")
    g = history.sample(r.t_s, dt)
    ref = expm_reference(s, s.force_vector(tip, "uy", 1.0), g, dt, d, out)
    scale = np.abs(ref).max(axis=0)
    # both exact for the piecewise-linear load: round-off of the 4 dominant modes (eigen_rtol
    # 1e-11) and of 200 steps of the propagators (|eig| <= 1): below 1e-9 of the peak
    assert np.all(np.abs(r.displacement - ref) <= 1e-9 * scale)


@pytest.mark.parametrize("method,solver", [("newmark", "dense"), ("newmark", "sparse"), ("newmark", "banded"),
                                           ("modal-newmark", None), ("modal-exact", None)])
def test_undamped_energy_conserved_after_load(make_frame, method, solver):
    frame, tip = make_frame()
    s = frame.assemble()
    kw = {"newmark_solver": solver} if solver else {}
    r = fem.simulate(s, duration_s=0.05, dt_s=1e-4, outputs=[(tip, "uy")], method=method,
                     loads=[fem.NodalLoad(fem.HalfSinePulse(-50.0, 0.004), tip, "uy")], record_energy=True, **kw)
    after = r.t_s >= r.load_end_s
    E = r.energy_j[after]
    assert E[0] > 0
    # conserved exactly by average acceleration (and by the exact modal map) once the load is zero:
    # only round-off over ~460 steps, N eps kappa(K_eff) = 460 x 2.2e-16 x 1.6e6 = 1.6e-7 at worst;
    # the energy is a quadratic form, so its relative round-off is of the same order -> 1e-7
    assert_allclose(E, E[0], rtol=1e-7)


def test_full_newmark_and_modal_newmark_agree_to_round_off(make_frame):
    frame, tip = make_frame(hinge=True)
    s = frame.assemble()
    d = fem.RayleighDamping.from_ratios(20.0, 0.01, 400.0, 0.02)
    loads = [fem.NodalLoad(fem.RectangularPulse(-50.0, 0.003), tip, "uy"),
             fem.NodalLoad(fem.HalfSinePulse(8.0, 0.002, 0.001), tip, "rz")]
    out = [(tip, "uy"), (tip, "uz"), (3, "rx")]
    kw = dict(duration_s=0.1, dt_s=1e-4, outputs=out, loads=loads, damping=d)
    full_d = fem.simulate(s, method="newmark", newmark_solver="dense", **kw).displacement
    full_s = fem.simulate(s, method="newmark", newmark_solver="sparse", **kw).displacement
    full_b = fem.simulate(s, method="newmark", newmark_solver="banded", **kw).displacement
    modal = fem.simulate(s, method="modal-newmark", **kw).displacement
    scale = np.abs(full_d).max(axis=0)
    # the same Newmark recurrence (modal, full dense; three-level form with SuperLU or banded
    # Cholesky): equal in exact arithmetic; 1000 steps of round-off, N eps kappa(K_eff) = 3.5e-7 at
    # worst, but the response is carried by the low modes whose recurrences are well conditioned
    # (kappa ~ omega_max^2/omega_1^2 enters only the high modes): 1e-9 of the peak
    assert np.all(np.abs(modal - full_d) <= 1e-9 * scale)
    assert np.all(np.abs(full_s - full_d) <= 1e-9 * scale)
    assert np.all(np.abs(full_b - full_d) <= 1e-9 * scale)
    # non-default Newmark parameters (numerically dissipative) agree as well
    kw2 = dict(kw, gamma=0.6, beta=0.3025)
    ref2 = fem.simulate(s, method="modal-newmark", **kw2).displacement
    for solver in ("dense", "banded", "sparse"):
        assert_allclose(fem.simulate(s, method="newmark", newmark_solver=solver, **kw2).displacement, ref2,
                        rtol=0, atol=1e-9 * scale.max())  # as above


def test_newmark_converges_to_exact_with_second_order(make_frame):
    frame, tip = make_frame()
    s = frame.assemble()
    m = fem.modal_analysis(s)
    loads = [fem.NodalLoad(fem.HalfSinePulse(-50.0, 0.01), tip, "uy")]
    errs = []
    for dt in (2e-4, 1e-4, 5e-5):
        kw = dict(duration_s=0.04, dt_s=dt, outputs=[(tip, "uy")], loads=loads, modal=m)
        exact = fem.simulate(s, method="modal-exact", n_modes=8, **kw).displacement
        nm = fem.simulate(s, method="modal-newmark", n_modes=8, **kw).displacement
        errs.append(np.abs(nm - exact).max() / np.abs(exact).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # Newmark average acceleration is second order; the ratio of successive errors carries the
    # next term of the expansion, O(omega dt)^2 = (2 pi 80 Hz x 2e-4 s)^2 = 1 % of the rate at the
    # coarsest step (8 modes, f8 ~ 80 Hz): 0.1 on the exponent is well above that
    assert_allclose(rates, 2.0, atol=0.1)


def test_free_decay_of_one_mode_matches_closed_form():
    s, tip = small_cantilever()
    m = fem.modal_analysis(s)
    d = fem.RayleighDamping.from_ratios(30.0, 0.02, 3000.0, 0.05)
    w = m.omega_rad_s[0]
    z = float(d.ratio(w))
    phi = m.modes_full[:, 0]
    out = [(tip, "uy"), (tip, "uz")]
    r = fem.simulate(s, duration_s=0.3, dt_s=2e-4, outputs=out, initial_displacement=phi, damping=d, modal=m)
    wd = w * math.sqrt(1 - z * z)
    t = r.t_s
    h = np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    ref = np.outer(h, phi[[6 * tip + 1, 6 * tip + 2]])
    # the exact modal map reproduces the closed form up to round-off of 1500 steps of a 2x2
    # propagator with |eig| < 1 (linear growth: 1500 x 2.2e-16 = 3e-13) and of the mode itself
    # (eigen_rtol of mode 1, 1e-11): 1e-10 of the amplitude
    assert_allclose(r.displacement, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def test_static_release_starts_from_static_deflection():
    L, P = 0.4, -50.0
    sec = fem.rectangle(0.02, 0.03)
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(L, 0, 0)
    f.add_member(a, b, 5, MAT, sec)
    f.fix(a)
    s = f.assemble()
    delta = P * (L**3 / (3 * MAT.E_pa * sec.iz_m4) + L / (MAT.G_pa * sec.shear_area_y_m2))
    r = fem.simulate(s, duration_s=0.02, dt_s=1e-4, outputs=[(b, "uy")],
                     release=fem.StaticRelease(node=b, dof="uy", force_n=P), record_energy=True)
    # u0 = K^-1 F: nodally exact element, LU round-off kappa(K) eps (kappa ~ 1e6) -> 1e-9
    assert_allclose(r.displacement[0, 0], delta, rtol=1e-9)
    # strain energy, then conserved (undamped): round-off of 200 steps on top -> 1e-8
    assert_allclose(r.energy_j, 0.5 * P * delta, rtol=1e-8)
    assert r.load_end_s == 0.0


def test_rectangular_pulse_on_free_body_gives_exact_momentum(make_frame):
    frame, tip = make_frame(clamp=False)
    s = frame.assemble(allow_free_modes=True)
    A, dur, dt = -50.0, 0.002, 1e-4
    out = [(n, dof) for n in range(s.n_nodes) for dof in fem.DOF_NAMES]
    r = fem.simulate(s, duration_s=0.01, dt_s=dt, outputs=out,
                     loads=[fem.NodalLoad(fem.RectangularPulse(A, dur), tip, "uy")])
    ry = np.zeros(s.n_full_dof); ry[1::6] = 1.0   # rigid translation along y
    Mf = s.mass_full
    m_tot = ry @ (Mf @ ry)
    x_cm = r.displacement @ (Mf @ ry) / m_tot
    late = r.t_s > dur + dt
    # piecewise-linear samples (A at t=0, A/2 at t=dur, 0 after): impulse A*dur, first moment A(dur^2/2 + dt^2/6)
    expected = A / m_tot * (dur * r.t_s[late] - dur**2 / 2 - dt**2 / 6)
    # the rigid modes integrate the piecewise-linear load exactly; their frequencies are zero only
    # to round-off (|omega^2| <= ~1e-8 omega_7^2, see test_frame), which bends x_cm(t) by
    # ~ omega^2 t^2 / 2 <= 1e-8 relative over the 10 ms record -> 1e-8
    assert_allclose(x_cm[late], expected, rtol=1e-8)


def test_rectangular_pulse_samples_have_exact_impulse():
    dt = 1e-4
    t = dt * np.arange(200)
    for p in (fem.RectangularPulse(-50.0, 0.005), fem.RectangularPulse(-50.0, 0.005, start_s=0.002)):
        g = p.sample(t, dt)
        assert_allclose(trapezoid(g, t), -50.0 * 0.005, rtol=1e-12)  # a sum of ~50 equal terms


def test_modal_truncation_error_is_the_static_part_of_the_omitted_modes(make_frame):
    """Modes whose period is short against the pulse respond quasi-statically, so dropping them
    costs their static deflection under the peak load: the residual flexibility
    S (K^-1 - sum_{i<=k} phi_i phi_i^T / omega_i^2) F, computed here independently of simulate."""
    frame, tip = make_frame()
    s = frame.assemble()
    m = fem.modal_analysis(s)
    peak, pulse = -50.0, 0.005
    loads = [fem.NodalLoad(fem.HalfSinePulse(peak, pulse), tip, "uy")]
    kw = dict(duration_s=0.05, dt_s=1e-4, outputs=[(tip, "uy")], loads=loads)
    full = fem.simulate(s, **kw).displacement[:, 0]
    F = s.reduce(s.force_vector(tip, "uy", 1.0))
    S = s.output_matrix([(tip, "uy")])[0]
    static = np.linalg.solve(s.stiffness_dense, F)
    errors = []
    for k in (4, 12, 30):
        error = np.abs(fem.simulate(s, n_modes=k, **kw).displacement[:, 0] - full).max()
        P = m.modes_reduced[:, :k]
        residual = abs(peak * S @ (static - P @ (P.T @ F / m.eigenvalues_rad2_s2[:k])))
        errors.append(error)
        if k > 4:  # periods of the omitted modes <= 0.9 ms, against a 5 ms pulse
            # quasi-static response of the omitted modes: dynamic factor 1/(1 - (T/2 t_d)^2) <= 1.01 for
            # T/t_d <= 0.18, plus their response to the kinks of the piecewise-linear sampled load,
            # (omega dt)-dependent and a few per cent at most: within 10 % of the residual flexibility
            assert_allclose(error, residual, rtol=0.1)
    assert errors[0] > errors[1] > errors[2]


def test_result_accessor_and_parameters():
    s, tip = small_cantilever()
    load = [fem.NodalLoad(fem.RectangularPulse(1.0, 0.002), tip, "uz")]
    r = fem.simulate(s, duration_s=0.0105, dt_s=1e-3, outputs=[(tip, "uy"), (tip, "uz")], loads=load)
    # floor(0.0105 / 0.001) = 10 steps: t = 0, 1, ..., 10 ms
    assert_allclose(r.t_s, np.arange(11) * 1e-3, rtol=0, atol=0)
    assert r.dt_s == 1e-3 and r.method == "modal-exact" and r.load_end_s == 0.002 and r.n_modes == s.n_dof
    # the accessor picks the requested column: compare with a run that records uz alone
    alone = fem.simulate(s, duration_s=0.0105, dt_s=1e-3, outputs=[(tip, "uz")], loads=load)
    alone_y = fem.simulate(s, duration_s=0.0105, dt_s=1e-3, outputs=[(tip, "uy")], loads=load)
    # the same modal sums, but BLAS may order them differently for 1 and 2 output rows: 10 eps
    for dof, ref in (("uz", alone), ("uy", alone_y)):
        assert_allclose(r.series(tip, dof), ref.displacement[:, 0], rtol=10 * np.finfo(float).eps,
                        atol=10 * np.finfo(float).eps * np.abs(ref.displacement).max())
    with pytest.raises(fem.FEMInputError, match=r"output \(1, 'rx'\) was not requested"):
        r.series(tip, "rx")


@pytest.mark.parametrize("dt", [0.0, -1e-4, float("nan")])
def test_bad_time_step(dt):
    s, tip = small_cantilever()
    with pytest.raises(fem.FEMInputError, match=str(dt)):
        fem.simulate(s, duration_s=0.1, dt_s=dt, outputs=[(tip, "uy")])


def test_duration_shorter_than_one_step():
    s, tip = small_cantilever()
    with pytest.raises(fem.FEMInputError, match="5e-05"):
        fem.simulate(s, duration_s=5e-5, dt_s=1e-4, outputs=[(tip, "uy")])


def test_nan_loads_rejected():
    with pytest.raises(fem.FEMInputError, match="nan"):
        fem.RectangularPulse(float("nan"), 0.01)
    with pytest.raises(fem.FEMInputError, match="nan"):
        fem.SampledHistory([0.0, 0.1, 0.2], [0.0, float("nan"), 1.0])
    with pytest.raises(fem.FEMInputError, match="inf"):
        fem.StaticRelease(node=0, dof="uy", force_n=float("inf"))
    with pytest.raises(fem.FEMInputError, match="nan"):
        fem.VectorLoad(fem.HalfSinePulse(1.0, 0.01), [0.0, float("nan")])


def test_other_bad_transient_input():
    s, tip = small_cantilever()
    with pytest.raises(fem.FEMInputError, match="rk4"):
        fem.simulate(s, duration_s=0.1, dt_s=1e-4, outputs=[(tip, "uy")], method="rk4")
    with pytest.raises(fem.FEMInputError, match="outputs"):
        fem.simulate(s, duration_s=0.1, dt_s=1e-4, outputs=[])
    with pytest.raises(fem.FEMInputError, match="99"):
        fem.simulate(s, duration_s=0.1, dt_s=1e-4, outputs=[(99, "uy")])
    with pytest.raises(fem.FEMInputError, match="length 3"):
        fem.simulate(s, duration_s=0.1, dt_s=1e-4, outputs=[(tip, "uy")],
                     loads=[fem.VectorLoad(fem.HalfSinePulse(1.0, 0.01), [1.0, 0.0, 0.0])])
    with pytest.raises(fem.FEMInputError, match="decreasing|increasing"):
        fem.SampledHistory([0.0, 0.2, 0.1], [0.0, 1.0, 0.0])
    with pytest.raises(fem.FEMInputError, match="-0.1"):
        fem.simulate(s, duration_s=0.1, dt_s=1e-4, outputs=[(tip, "uy")], beta=-0.1)
    with pytest.raises(fem.FEMInputError, match="supports"):
        u0 = np.zeros(s.n_full_dof); u0[0] = 1e-3  # displaces the clamped node
        fem.simulate(s, duration_s=0.1, dt_s=1e-4, outputs=[(tip, "uy")], initial_displacement=u0)


def test_modal_step_matrices_match_scipy_expm_all_damping_regimes():
    from cmrobot.fem.modal_integration import modal_step_matrices
    dt = 1e-4
    w = np.array([0.0, 0.0, 3.0, 60.0, 800.0, 5e3, 2e4, 1e5, 1e6])   # rad/s; omega*dt up to 100
    for zeta in (0.0, 0.02, 1.0, 3.0):
        c = np.where(w > 0, 2 * zeta * w, 0.7)  # rigid modes: mass-proportional damping only
        E, G0, G1 = modal_step_matrices(w**2, c, dt)
        for i in range(w.size):
            A = np.zeros((4, 4))
            A[0, 1], A[1, 0], A[1, 1], A[1, 2], A[2, 3] = 1.0, -w[i] ** 2, -c[i], 1.0, 1.0
            X = sla.expm(A * dt)
            g1 = X[:2, 3] / dt
            for got, ref in ((E[i], X[:2, :2]), (G1[i], g1), (G0[i], X[:2, 2] - g1)):
                # two exponentials of the same 4x4 matrix (degree-18 Taylor with balancing against
                # scipy's Pade): each accurate to ~ (omega dt) eps per squaring, omega dt <= 100
                # -> ~1e-13; 1e-10 of the largest entry
                assert_allclose(got, ref, rtol=0, atol=1e-10 * np.abs(ref).max() + 1e-300)


def test_lfilter_evaluation_equals_direct_recursion():
    from cmrobot.fem.modal_integration import _modal_histories, modal_step_matrices
    rng = np.random.default_rng(5)
    k = np.array([0.0, 4.0e2, 3.0e5, 2.0e9])
    c = np.array([0.5, 1.0, 30.0, 9.0e4])
    for kind in ("exact", "newmark"):
        E, G0, G1 = modal_step_matrices(k, c, 1e-4, kind)
        x0 = rng.normal(size=(4, 2))
        P = rng.normal(size=300)
        for i in range(4):
            x = x0[i].copy()
            ref = [x.copy()]
            for j in range(P.size - 1):
                x = E[i] @ x + G0[i] * P[j] + G1[i] * P[j + 1]
                ref.append(x.copy())
            ref = np.array(ref)
            for comp in (0, 1):
                got = _modal_histories(E, G0, G1, x0, P, comp, i)
                # an IIR filter and the explicit recursion: the same linear recurrence evaluated in
                # two orders; 300 steps of round-off with |eig| <= 1 -> 300 x eps x (condition of the
                # 2x2 step, <= 1e2 for the stiffest mode) = 7e-12; 1e-11 of the largest value
                assert_allclose(got, ref[:, comp], rtol=0, atol=1e-11 * np.abs(ref[:, comp]).max())


def _underdamped_reference(w: float, zeta: float, dt: float):
    """The exact one-step maps of an underdamped unit oscillator from the real textbook formulas
    (step and ramp responses, E from cos/sin), in extended precision (x87: eps ~1e-19)."""
    L = np.longdouble
    w, zeta, h = L(w), L(zeta), L(dt)
    k, c = w * w, 2 * zeta * w
    s = c / 2
    wd = np.sqrt(k - s * s)
    e, C, S = np.exp(-s * h), np.cos(wd * h), np.sin(wd * h)
    E = np.array([[e * (C + s / wd * S), e * S / wd], [-k * e * S / wd, e * (C - s / wd * S)]])
    ramp = np.array([(1 - c * (1 - E[0, 0]) / (k * h) - E[0, 1] / h) / k, (1 - E[1, 1] + E[1, 0] * c / k) / (k * h)])
    step = np.array([(1 - E[0, 0]) / k, -E[1, 0] / k])
    return E.astype(float), (step - ramp).astype(float), ramp.astype(float)


def test_closed_form_step_maps_match_extended_precision_and_the_augmented_exponential():
    from cmrobot.fem import modal_integration as mi
    w = np.geomspace(3.0, 2e4, 60)  # rad/s
    for dt in (1e-4, 1e-3, 0.05, 3.0):  # a 10 kHz / 1 kHz step and dwells
        for zeta in (0.0, 0.02, 0.3, 0.99):
            k, c = w**2, 2 * zeta * w
            closed = (np.sqrt(1 - zeta**2) * w * dt >= mi.CLOSED_FORM_MIN_PHASE)
            got = mi.modal_step_matrices(k, c, dt)
            taylor = mi._augmented_maps(k, c, dt)
            # modes not decayed by 30 orders within the step (below that the entries' phase, ~eps (omega / omega_d)^2
            # omega_d dt, is the only error and the map is nil)
            for i in np.flatnonzero(closed & (w * dt >= 0.03) & (zeta * w * dt < 69)):
                # the reference's own cancellation ~eps_x87 / (omega dt)^2 <= 1e-16 from omega dt >= 0.03;
                # the closed form's ~eps / (omega_d dt) + eps omega dt (the phase): 1e-12 of the largest entry
                for g, r in zip((got[0][i], got[1][i], got[2][i]), _underdamped_reference(w[i], zeta, dt)):
                    assert_allclose(g, r, rtol=0, atol=1e-12 * np.abs(r).max() * max(1.0, w[i] * dt / 100) + 1e-300)
            for i in np.flatnonzero(w * dt <= 20):
                # against the augmented 4 x 4 exponential (degree-18 Taylor, squarings: ~eps omega dt each,
                # 5e-13 at omega dt = 19): 2e-12 of the largest entry, the engine's range (omega dt <= 20)
                for g, r in zip((got[0][i], got[1][i], got[2][i]), (taylor[0][i], taylor[1][i], taylor[2][i])):
                    assert_allclose(g, r, rtol=0, atol=2e-12 * np.abs(r).max() + 1e-300)
            assert closed.any()
