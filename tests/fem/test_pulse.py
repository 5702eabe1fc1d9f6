"""Exact modal response to a rectangular pulse: analytic single-DOF cases, the transient
solver on a frame, and the mode-truncation bound against the all-mode solution."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cmrobot import fem

K_ROT = 2.0e3  # N m/rad
J_ROT = 0.05  # kg m^2: omega = 200 rad/s
F = -3.0  # N m
T = 0.01  # s


def _oscillator(alpha: float, beta: float) -> tuple[fem.ModalResult, fem.RayleighDamping]:
    """A one-DOF system: a clamped node, a pin with a torsional spring, a flywheel on it."""
    f = fem.Frame()
    a = f.add_node(0.0, 0.0, 0.0)
    b = f.add_node(0.0, 0.0, 0.0)
    f.add_hinge(a, b, (1.0, 0.0, 0.0), stiffness_nm_per_rad=K_ROT)
    f.add_mass(b, 1.0, inertia_kgm2=(J_ROT, 1.0, 1.0))
    f.fix(a)
    system = f.assemble()
    assert system.n_dof == 1
    return fem.modal_analysis(system), fem.RayleighDamping(alpha, beta)


def _step(t, omega, sigma):
    """Unit-load step response of q'' + 2 sigma q' + omega^2 q = 1 from rest (closed form)."""
    t = np.asarray(t, float)
    d = omega**2 - sigma**2
    if d > 0:
        w = math.sqrt(d)
        y = np.exp(-sigma * t) * (np.cos(w * t) + sigma / w * np.sin(w * t))
    elif d < 0:
        r1, r2 = -sigma + math.sqrt(-d), -sigma - math.sqrt(-d)
        y = (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)
    else:
        y = np.exp(-sigma * t) * (1 + sigma * t)
    return (1 - y) / omega**2


def _exact(t, alpha, beta):
    """Rotation [rad] of the flywheel under the pulse: step(t) - step(t - T), times F/J."""
    omega = math.sqrt(K_ROT / J_ROT)
    sigma = 0.5 * (alpha + beta * omega**2)
    t = np.asarray(t, float)
    x = _step(t, omega, sigma)
    return F / J_ROT * np.where(t < T, x, x - _step(np.maximum(t - T, 0), omega, sigma))


@pytest.mark.parametrize("alpha, beta", [(0.0, 0.0), (6.0, 0.0), (0.0, 1e-4), (400.0, 0.0), (300.0, 5e-3)])
def test_single_mode_history_is_the_closed_form(alpha, beta):
    """Under-, critically (alpha = 2 omega = 400) and over-damped: the closed form of the step
    response, evaluated independently; round-off only (1e-12 of the static rotation)."""
    modal, damping = _oscillator(alpha, beta)
    response = fem.rectangular_pulse_response(modal, load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping, outputs=[(1, "rx")])
    t = np.linspace(0.0, 0.2, 4001)
    np.testing.assert_allclose(response.displacement(t)[:, 0], _exact(t, alpha, beta), rtol=0, atol=1e-12 * abs(F / K_ROT))
    assert response.residual_flexibility[0] == pytest.approx(0.0, abs=1e-15)  # one mode: nothing omitted


def test_single_mode_metrics_against_a_dense_sampling():
    """Peak, damped period and attenuation time of a damped oscillator. Independent check:
    the closed form sampled every 1 us (peak within omega^2 dt^2/8 ~ 5e-9 relative, the
    attenuation crossing within one sample)."""
    alpha = 6.0
    modal, damping = _oscillator(alpha, 0.0)
    response = fem.rectangular_pulse_response(modal, load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping, outputs=[(1, "rx")])
    metrics = response.metrics(0, threshold_ratio=0.05)
    dt = 1e-6
    t = T + dt * np.arange(int(1.5 / dt))
    x = np.abs(_exact(t, alpha, 0.0))
    np.testing.assert_allclose(metrics.max_amplitude_m, x.max(), rtol=1e-8)
    np.testing.assert_allclose(metrics.time_of_max_s, t[np.argmax(x)], atol=2 * dt)
    omega, sigma = math.sqrt(K_ROT / J_ROT), alpha / 2
    np.testing.assert_allclose(metrics.period_s, 2 * math.pi / math.sqrt(omega**2 - sigma**2), rtol=1e-14)
    last = np.flatnonzero(x >= 0.05 * x.max())[-1]
    np.testing.assert_allclose(metrics.attenuation_time_s, t[last] - T, atol=2 * dt)
    assert metrics.peak_bound_m < 1e-9 * metrics.max_amplitude_m


@pytest.mark.parametrize("threshold", [{"threshold_ratio": 0.05}, {"threshold_m": 1e-4}])
def test_attenuation_is_the_settling_rule_on_an_unbounded_record(threshold):
    """The analytic attenuation time is fem.settling_time's rule (|x| within the threshold
    for the rest of the record, the record two periods longer) applied to the response
    sampled every 10 us over 1.5 s after the pulse (the envelope reaches 5 % at ~1 s, so the
    record runs > 15 periods past it): the same time to one sample, relative and absolute."""
    modal, damping = _oscillator(6.0, 0.0)
    response = fem.rectangular_pulse_response(modal, load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping, outputs=[(1, "rx")])
    metrics = response.metrics(0, **threshold)
    dt = 1e-5
    tau = dt * np.arange(int(1.5 / dt) + 1)
    settling = fem.settling_time(tau, response.residual(tau)[:, 0], tolerance_m=metrics.threshold_m, period_s=metrics.period_s)
    assert settling.settled and metrics.threshold_kind == ("absolute" if "threshold_m" in threshold else "relative")
    np.testing.assert_allclose(metrics.attenuation_time_s, settling.settling_time_s, atol=dt, rtol=0)  # one sample


def _counted(monkeypatch, name: str) -> list:
    """Calls of PulseResponse's method ``name`` from now on (one entry per call)."""
    calls: list = []
    method = getattr(fem.PulseResponse, name)

    def counted(self, *args, **kwargs):
        calls.append(args)
        return method(self, *args, **kwargs)

    monkeypatch.setattr(fem.PulseResponse, name, counted)
    return calls


def test_roots_start_from_the_secant_point(monkeypatch):
    """Speed without other numbers: a root of x' bracketed by a sampling interval is found from the
    secant point of x' at its ends in fewer evaluations than from the midpoint (the same root to
    1e-12 of the interval, the Newton tolerance)."""
    from cmrobot.fem import pulse, pulse_search

    modal, damping = _oscillator(6.0, 0.0)
    response = fem.rectangular_pulse_response(modal, load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping, outputs=[(1, "rx")])
    lanes, lane = pulse._lanes([response], 0), np.zeros(1, dtype=np.intp)
    h = float(pulse_search.step(lanes, lane, np.zeros(1))[0])
    x1 = response.residual(h * np.arange(400), order=1)[:, 0]
    i = int(np.flatnonzero(x1[:-1] * x1[1:] < 0)[0])  # an interval holding a root of x'
    lo, hi = np.array([h * i]), np.array([h * (i + 1)])
    calls = []
    values = pulse_search.values
    monkeypatch.setattr(pulse_search, "values", lambda *args: calls.append(1) or values(*args))
    midpoint = pulse_search.roots(lanes, lane, 1, lo, hi, np.array([x1[i]]), np.array([x1[i]]))  # equal ends: no secant point
    from_midpoint = len(calls)
    calls.clear()
    secant = pulse_search.roots(lanes, lane, 1, lo, hi, np.array([x1[i]]), np.array([x1[i + 1]]))
    assert len(calls) < from_midpoint  # at least one Newton step fewer
    assert abs(secant[0] - midpoint[0]) <= 2e-12 * h
    assert abs(response.residual(secant, order=1)[0, 0]) <= 1e-9 * np.abs(x1).max()


def test_many_responses_searched_at_once_give_each_ones_metrics():
    """fem.pulse_metrics over responses of other modes, damping (over-damped modes among them)
    and thresholds gives each response's metrics searched alone: the lanes' searches are
    independent (padded modes add exact zeros), to round-off of the lanes' stacked products."""
    responses = []
    for alpha, beta in ((6.0, 0.0), (2.0, 1e-4), (40.0, 2e-2), (0.5, 0.0)):
        modal, damping = _oscillator(alpha, beta)
        responses.append(fem.rectangular_pulse_response(modal, load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping,
                                                        outputs=[(1, "rx")]))
    f = fem.Frame()
    base, tip = f.add_node(0.0, 0.0, 0.0), f.add_node(0.0, 0.0, 0.5)
    f.add_member(base, tip, 4, fem.ALUMINIUM_6061_T6, fem.hollow_rectangle(0.04, 0.06, 0.003), ref_vector=(1.0, 0.0, 0.0))
    f.add_mass(tip, 2.0, inertia_kgm2=(0.01, 0.01, 0.01))
    f.fix(base)
    system = f.assemble()
    for n_modes in (3, 6):  # lanes of other mode counts: padded
        responses.append(fem.rectangular_pulse_response(fem.modal_analysis(system, n_modes), load=(tip, "uy"), amplitude_n=-5.0,
                                                        duration_s=0.01, damping=fem.RayleighDamping(1.0, 1e-5), outputs=[(tip, "uy")]))
    assert (responses[2].d_rad2_s2 < 0).any()  # an over-damped mode
    for kwargs in ({"threshold_ratio": 0.05}, {"threshold_m": 1e-6}):
        together = fem.pulse_metrics(responses, 0, **kwargs)
        for response, metrics in zip(responses, together):
            alone = response.metrics(0, **kwargs)
            for name in ("max_amplitude_m", "time_of_max_s", "peak_bound_m", "period_s", "attenuation_time_s", "threshold_m"):
                np.testing.assert_allclose(getattr(metrics, name), getattr(alone, name), rtol=1e-12, atol=0, err_msg=name)
    np.testing.assert_allclose(fem.pulse_peaks(responses, 0), [r.peak(0) for r in responses], rtol=1e-12, atol=0)


def test_undamped_single_mode_amplitude_is_the_textbook_one():
    """After a rectangular pulse an undamped oscillator swings with 2 F/k |sin(omega T / 2)|."""
    modal, damping = _oscillator(0.0, 0.0)
    response = fem.rectangular_pulse_response(modal, load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping, outputs=[(1, "rx")])
    omega = math.sqrt(K_ROT / J_ROT)
    tau = np.linspace(0, 2 * math.pi / omega, 20001)
    np.testing.assert_allclose(np.abs(response.residual(tau)[:, 0]).max(), 2 * abs(F) / K_ROT * abs(math.sin(omega * T / 2)), rtol=1e-8)
    with pytest.raises(fem.FEMInputError, match="damping"):
        response.metrics(0)


@pytest.fixture(scope="module")
def frame_system():
    """A cantilever space frame with a tip body and a bent branch (modes in both planes)."""
    f = fem.Frame()
    base = f.add_node(0.0, 0.0, 0.0)
    knee = f.add_node(0.0, 0.0, 0.6)
    tip = f.add_node(0.0, 0.5, 0.8)
    f.add_member(base, knee, 6, fem.ALUMINIUM_6061_T6, fem.hollow_rectangle(0.05, 0.08, 0.003), ref_vector=(1.0, 0.0, 0.0))
    f.add_member(knee, tip, 6, fem.ALUMINIUM_6061_T6, fem.hollow_rectangle(0.04, 0.06, 0.003), ref_vector=(0.0, 0.0, 1.0))
    f.add_mass(tip, 3.0, inertia_kgm2=(0.01, 0.01, 0.01), offset_m=(0.0, 0.05, -0.03))
    f.fix(base)
    return f.assemble(), tip


def test_frame_response_agrees_with_the_transient_solver(frame_system):
    """All modes, 2 % Rayleigh damping: fem.simulate's modal-exact integrates the sampled
    pulse (edges on samples, linear in between) exactly; it differs from the exact step by
    the ramp of one dt at each edge, a second-order effect: at dt = 2e-6 s, < 1e-5 of the
    peak for the modes that carry the response."""
    system, tip = frame_system
    modal = fem.modal_analysis(system)
    damping = fem.RayleighDamping.from_ratios(10.0, 0.02, 200.0, 0.02)
    outputs = [(tip, "ux"), (tip, "uy"), (tip, "uz")]
    response = fem.rectangular_pulse_response(modal, load=(tip, "uz"), amplitude_n=-50.0, duration_s=T, damping=damping, outputs=outputs)
    dt = 2e-6
    run = fem.simulate(system, duration_s=0.15, dt_s=dt, outputs=outputs, damping=damping, modal=modal,
                       loads=[fem.NodalLoad(fem.RectangularPulse(-50.0, T), tip, "uz")])
    ours = response.displacement(run.t_s)
    scale = np.abs(run.displacement).max(axis=0)
    np.testing.assert_allclose(ours[:, 1:], run.displacement[:, 1:], rtol=0, atol=1e-5 * scale[1:].max())
    after = run.t_s >= T
    for k in (1, 2):
        metrics = response.metrics(k)
        np.testing.assert_allclose(metrics.max_amplitude_m, np.abs(run.displacement[after, k]).max(), rtol=2e-5)
    np.testing.assert_allclose(ours[:, 0], 0.0, atol=1e-12 * scale.max())  # the frame is symmetric about x = 0


@pytest.mark.parametrize("n_modes", [2, 4, 8, 16])
def test_the_truncation_bound_holds_and_shrinks(frame_system, n_modes):
    """Truncated to the lowest n modes, the response stays within truncation_bound_m of the
    all-mode response at every time after the pulse, and the peak within peak_bound_m."""
    system, tip = frame_system
    damping = fem.RayleighDamping.from_ratios(10.0, 0.02, 200.0, 0.02)
    outputs = [(tip, "uy"), (tip, "uz")]
    kwargs = dict(load=(tip, "uz"), amplitude_n=-50.0, duration_s=T, damping=damping, outputs=outputs)
    full = fem.rectangular_pulse_response(fem.modal_analysis(system), **kwargs)
    part = fem.rectangular_pulse_response(fem.modal_analysis(system, n_modes), **kwargs)
    tau = np.concatenate([np.linspace(0, 0.01, 2001), np.linspace(0.01, 1.0, 5001)])
    error = np.abs(part.residual(tau) - full.residual(tau))
    bound = part.truncation_bound_m(tau)
    assert (error <= bound * (1 + 1e-9) + 1e-15).all()
    for k in range(2):
        exact, ours = full.metrics(k), part.metrics(k)
        assert abs(ours.max_amplitude_m - exact.max_amplitude_m) <= ours.peak_bound_m * (1 + 1e-9) + 1e-15
    assert part.residual_flexibility.min() >= -1e-12 * full.residual_flexibility.max() - 1e-18


def test_sparse_modes_are_reproducible_and_right(frame_system):
    """The shift-invert solver starts from a fixed vector: the same modes bit for bit on every
    call; they agree with the dense solution (1e-10: ARPACK converged to machine precision,
    the dense inverted pencil to ~1e-12 on these modes)."""
    system, _ = frame_system
    first = fem.modal_analysis(system, 6, method="sparse", sigma_rad2_s2=0.0)
    again = fem.modal_analysis(system, 6, method="sparse", sigma_rad2_s2=0.0)
    assert np.array_equal(first.modes_reduced, again.modes_reduced)
    np.testing.assert_allclose(first.frequencies_hz, fem.modal_analysis(system, 6, method="dense").frequencies_hz, rtol=1e-10)


def test_static_flexibility_is_the_cantilever_formula():
    """Tip flexibility of a clamped Timoshenko cantilever: L^3/(3EI) + L/(G A_s) (exact for
    the shear-deformable element with any number of elements; round-off 1e-12)."""
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(0.7, 0, 0)
    section = fem.hollow_rectangle(0.04, 0.06, 0.003)
    material = fem.ALUMINIUM_6061_T6
    f.add_member(a, b, 5, material, section, ref_vector=(0, 0, 1))
    f.fix(a)
    system = f.assemble()
    G = system.flexibility([(b, "uz"), (b, "uy")])
    L = 0.7
    expected_z = L**3 / (3 * material.E_pa * section.iy_m4) + L / (material.G_pa * section.shear_area_z_m2)
    expected_y = L**3 / (3 * material.E_pa * section.iz_m4) + L / (material.G_pa * section.shear_area_y_m2)
    np.testing.assert_allclose(np.diag(G), [expected_z, expected_y], rtol=1e-12)
    np.testing.assert_allclose(G[0, 1], 0.0, atol=1e-12 * expected_z)



class _CountingFactor:
    """A factorisation that counts its solves (wraps the system's own)."""

    def __init__(self, factor):
        self.factor, self.solves = factor, 0

    def solve(self, b):
        self.solves += 1
        return self.factor.solve(b)


def test_flexibility_of_the_same_dofs_is_solved_once(frame_system):
    """A dynamics-map pose asks for its compliance and its pulse response for the same DOFs'
    residual flexibility: one static solve serves both, and the matrices handed out are copies
    (changing one changes nothing else); other DOFs are solved for."""
    system, tip = frame_system
    system = dataclasses.replace(system)  # a fresh system: nothing cached yet
    counting = _CountingFactor(system.stiffness_factor)
    system.__dict__["stiffness_factor"] = counting
    dofs = [(tip, "ux"), (tip, "uy"), (tip, "uz"), (tip, "uz")]
    first = system.flexibility(dofs)
    modal = fem.modal_analysis(system, 4)
    response = fem.rectangular_pulse_response(modal, load=(tip, "uz"), amplitude_n=1.0, duration_s=0.01,
                                              damping=fem.RayleighDamping(1.0, 1e-5), outputs=dofs[:3])
    assert counting.solves == 1
    first[0, 0] = -1.0
    again = system.flexibility(dofs)
    assert again[0, 0] > 0.0 and counting.solves == 1
    # the residual flexibility: the static one (same solve) less the modes' part, exactly
    np.testing.assert_array_equal(response.residual_flexibility,
                                  np.diag(again) - (np.asarray(modal.modes_full)[[6 * tip, 6 * tip + 1, 6 * tip + 2, 6 * tip + 2]] ** 2
                                                    / modal.eigenvalues_rad2_s2).sum(axis=1))
    system.flexibility([(tip, "rx")])
    assert counting.solves == 2


def test_bad_pulse_input():
    modal, damping = _oscillator(6.0, 0.0)
    good = dict(load=(1, "rx"), amplitude_n=F, duration_s=T, damping=damping, outputs=[(1, "rx")])
    with pytest.raises(fem.FEMInputError, match="duration"):
        fem.rectangular_pulse_response(modal, **{**good, "duration_s": 0.0})
    with pytest.raises(fem.FEMInputError, match="amplitude"):
        fem.rectangular_pulse_response(modal, **{**good, "amplitude_n": math.nan})
    with pytest.raises(fem.FEMInputError, match="outputs"):
        fem.rectangular_pulse_response(modal, **{**good, "outputs": []})
    response = fem.rectangular_pulse_response(modal, **good)
    with pytest.raises(fem.FEMInputError, match="threshold"):
        response.metrics(0, threshold_ratio=1.5)
    with pytest.raises(fem.FEMInputError, match="output"):
        response.metrics(3)
