"""Bad input raises FEMInputError naming the offending value and what is allowed.

Every call below returned a wrong answer or raised a raw Python error before the FEM
layer validated its input (issue 10); each message is matched on the parameter it
names and the value it quotes, so that a message about another parameter cannot pass.
"""

import numpy as np
import pytest

from cmrobot import fem

MAT = fem.ALUMINIUM_6061_T6
SEC = fem.rectangle(0.02, 0.03)


def cantilever():
    """0.4 m cantilever of 4 elements with a tip mass: (system, tip node)."""
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(0.4, 0, 0.1)
    f.add_member(a, b, 4, MAT, SEC)
    f.add_mass(b, 0.5)
    f.fix(a)
    return f.assemble(), b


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
    with pytest.raises(fem.FEMInputError, match=r"node 7 does not exist; valid node indices are 0\.\.0"):
        f.add_element(a, 7, MAT, SEC)
    with pytest.raises(fem.FEMInputError, match=r"node coordinates .* entry \(1,\) is nan"):
        f.add_node(0.0, float("nan"), 1.0)


@pytest.mark.parametrize("mass,bad", [(-1.5, r"got -1\.5"), (float("nan"), "got nan"), (1e300, r"got 1e\+300"),
                                      (True, r"got True \(bool\)"), ("2", r"got '2' \(str\)")])
def test_bad_nodal_mass(mass, bad):
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match=r"nodal mass_kg must be a finite number >= 0 kg .*" + bad):
        f.add_mass(a, mass)


def test_bad_inertia_tensor():
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match=r"positive semi-definite; eigenvalues \[-0\.002"):
        f.add_mass(a, 1.0, inertia_kgm2=(1e-3, -2e-3, 1e-3))
    with pytest.raises(fem.FEMInputError, match="inertia_kgm2 must be symmetric"):
        f.add_mass(a, 1.0, inertia_kgm2=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(fem.FEMInputError, match=r"inertia_kgm2 must be 3 diagonal values or a 3x3 tensor .* shape \(2,\)"):
        f.add_mass(a, 1.0, inertia_kgm2=(1e-3, 1e-3))


def test_section_factories_report_properties_out_of_range():
    # d^4 raised a raw OverflowError for d = 1e100 m; a 1e-60 m square has an area below 1e-100 m²
    with pytest.raises(fem.FEMInputError, match=r"circle d=1e\+100 m: its section properties leave the accepted range"):
        fem.circle(1e100)
    with pytest.raises(fem.FEMInputError, match=r"rectangle 1e-60 x 1e-60 m: .*Section area_m2 .* got 1e-120"):
        fem.rectangle(1e-60, 1e-60)
    with pytest.raises(fem.FEMInputError, match=r"tube name must be a string, got 3 \(int\)"):
        fem.tube(0.05, 0.002, name=3)


def test_bad_material_and_section_values():
    with pytest.raises(fem.FEMInputError, match=r"Material E_pa .* got -70000000000\.0"):
        fem.Material(E_pa=-7e10, G_pa=2.6e10, rho_kgm3=2700.0)
    with pytest.raises(fem.FEMInputError, match=r"Material G_pa .* got 0\.0"):
        fem.Material(E_pa=7e10, G_pa=0.0, rho_kgm3=2700.0)
    with pytest.raises(fem.FEMInputError, match=r"Material rho_kgm3 .* got -1\.0"):
        fem.Material(E_pa=7e10, G_pa=2.6e10, rho_kgm3=-1.0)
    with pytest.raises(fem.FEMInputError, match=r"rectangle width_y_m .* got -0\.02"):
        fem.rectangle(-0.02, 0.03)


@pytest.mark.parametrize("value,shown", [(1e300, r"1e\+300"), (1e-300, r"1e-300"), ("7e10", r"'7e10' \(str\)"),
                                         (None, r"None \(NoneType\)"), (False, r"False \(bool\)")])
def test_extreme_or_mistyped_material_values_are_refused(value, shown):
    # 1e300 Pa overflowed E I / L^3 to inf; "7e10" was silently converted by float()
    with pytest.raises(fem.FEMInputError, match=r"Material E_pa must be a finite number > 0 Pa \(within \[1e-100, 1e\+100\]\), got " + shown):
        fem.Material(E_pa=value, G_pa=2.6e10, rho_kgm3=2700.0)


def test_element_whose_shear_parameter_overflows_names_the_element():
    # each input is within the accepted range, but the shear parameter 12 E I / (G A_s L^2) ~ 1e197
    # squared to inf in the consistent mass, whose entries became NaN (0 x inf)
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1.0, 0, 0)
    odd = fem.Material(E_pa=1e100, G_pa=1e-100, rho_kgm3=1.0)
    with pytest.raises(fem.FEMInputError, match=r"element 0: shear parameters Phi_y = .*e\+197.* exceed 1e\+100"):
        f.add_element(a, b, odd, SEC)
    assert f.elements == ()  # nothing was added


def test_element_whose_matrices_leave_float64_range_names_the_element():
    # E A / L = 1e160 N/m: finite, but products of two such entries (norms, Rayleigh quotients)
    # overflow float64 inside LAPACK -> refused when the element is added
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1.0, 0, 0)
    stiff = fem.Material(E_pa=1e100, G_pa=1e100, rho_kgm3=1.0)
    huge = fem.Section(area_m2=1e60, iy_m4=1e60, iz_m4=1e60, j_m4=1e60)
    with pytest.raises(fem.FEMInputError, match=r"element 0 \(length 1 m.*entry of magnitude 1\.\d+e\+160 \(allowed: finite, at most 1e\+150\)"):
        f.add_element(a, b, stiff, huge)


def test_nodal_mass_whose_block_overflows():
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match=r"nodal mass at node 0 .*1e\+300 .*at most 1e\+150"):
        f.add_mass(a, 1e100, offset_m=(1e100, 0.0, 0.0))  # m d^2 = 1e300


def test_bad_hinge_input():
    f = fem.Frame()
    a, b, c = f.add_node(0, 0, 0), f.add_node(0, 0, 0), f.add_node(1, 0, 0)
    with pytest.raises(fem.FEMInputError, match="1 m apart; hinge nodes must coincide"):
        f.add_hinge(a, c, (0, 0, 1))
    with pytest.raises(fem.FEMInputError, match=r"hinge 0 stiffness_nm_per_rad .* got -5\.0"):
        f.add_hinge(a, b, (0, 0, 1), stiffness_nm_per_rad=-5.0)
    with pytest.raises(fem.FEMInputError, match="hinge 0 axis must be a non-zero 3-vector"):
        f.add_hinge(a, b, (0, 0, 0))
    with pytest.raises(fem.FEMInputError, match=r"hinge 0 locked must be True or False, got 'no' \(str\)"):
        f.add_hinge(a, b, (0, 0, 1), locked="no")  # a non-empty string was truthy: locked


def test_bad_orientation_and_options():
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(0, 0, 1)
    with pytest.raises(fem.FEMInputError, match="ref_vector .* is parallel to the member axis"):
        f.add_element(a, b, MAT, SEC, ref_vector=(0, 0, 5))
    with pytest.raises(fem.FEMInputError, match="at most one of ref_vector, roll_rad, local_axes"):
        f.add_element(a, b, MAT, SEC, ref_vector=(1, 0, 0), roll_rad=0.1)
    with pytest.raises(fem.FEMInputError, match=r"formulation must be one of .* got 'cubic'"):
        f.add_element(a, b, MAT, SEC, formulation="cubic")
    with pytest.raises(fem.FEMInputError, match="unknown DOF 'qz'"):
        f.fix(a, ("qz",))
    with pytest.raises(fem.FEMInputError, match=r"ref_axis='y' applies to a ref_vector"):
        f.add_element(a, b, MAT, SEC, ref_axis="y")  # was silently ignored
    with pytest.raises(fem.FEMInputError, match=r"rotary_inertia must be True or False, got 'false' \(str\)"):
        f.add_element(a, b, MAT, SEC, rotary_inertia="false")  # was bool("false") = True
    with pytest.raises(fem.FEMInputError, match=r"element 0 name must be a string, got 7 \(int\)"):
        f.add_element(a, b, MAT, SEC, name=7)


@pytest.mark.parametrize("n,shown", [(0, "0"), (10**9, "1000000000"), (True, r"True \(bool\)"), (2.0, r"2\.0 \(float\)")])
def test_member_subdivision_is_bounded(n, shown):
    # 1e9 elements would have run for hours; True was taken as 1, 2.0 raised a raw TypeError
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1, 0, 0)
    with pytest.raises(fem.FEMInputError, match=r"n_elements must be an integer in 1\.\.10000, got " + shown):
        f.add_member(a, b, n, MAT, SEC)
    assert f.n_nodes == 2


@pytest.mark.parametrize("dofs,message", [(None, "dofs must be 'all' or a list"), ((), "dofs is empty"),
                                          (7, "dofs must be 'all' or a list")])
def test_fix_with_bad_dof_lists(dofs, message):
    f = fem.Frame()
    a = f.add_node(0, 0, 0)
    with pytest.raises(fem.FEMInputError, match=message):
        f.fix(a, dofs)


def test_support_on_hinge_slave_rejected():
    f = fem.Frame()
    a, b, c = f.add_node(0, 0, 0), f.add_node(0, 0, 0), f.add_node(1, 0, 0)
    f.add_element(b, c, MAT, SEC)
    f.add_hinge(a, b, (0, 0, 1), stiffness_nm_per_rad=10.0)
    f.fix(a)
    f.fix(b, ("ux",))
    with pytest.raises(fem.FEMInputError, match="node 1 is the slave of hinge 0 and cannot carry supports"):
        f.assemble()


@pytest.mark.parametrize("rtol", [float("nan"), 0.0, 1.0, -1e-10])
def test_mechanism_tolerance_must_be_a_fraction(rtol):
    # NaN made every "eigenvalue < rtol * max" comparison false: mechanisms went undetected
    f = fem.Frame()
    a, b = f.add_node(0, 0, 0), f.add_node(1, 0, 0)
    f.add_element(a, b, MAT, SEC)
    with pytest.raises(fem.FEMInputError, match=r"mechanism_rtol must be a finite number in \(0, 1\)"):
        f.assemble(mechanism_rtol=rtol)


@pytest.mark.parametrize("n_modes,shown", [(0, "0"), (25, "25"), (True, "True"), (2.0, r"2\.0"), ("3", "'3'")])
def test_modal_analysis_mode_count_bounds(n_modes, shown):
    s, _ = cantilever()  # 24 free DOFs
    with pytest.raises(fem.FEMInputError, match=r"n_modes must be an integer in 1\.\.24 \(number of free DOFs\), got " + shown):
        fem.modal_analysis(s, n_modes)


def test_modal_analysis_other_bad_input():
    s, _ = cantilever()
    with pytest.raises(fem.FEMInputError, match=r"system must be a fem.AssembledSystem"):
        fem.modal_analysis(fem.Frame())
    with pytest.raises(fem.FEMInputError, match=r"method must be one of .* got 'lanczos'"):
        fem.modal_analysis(s, 4, method="lanczos")
    with pytest.raises(fem.FEMInputError, match=r"sigma_rad2_s2 must be a finite number .* got nan"):
        fem.modal_analysis(s, 4, method="sparse", sigma_rad2_s2=float("nan"))


def test_rayleigh_coefficients_beyond_range():
    # alpha = 1e300 gave a zero response whose "period" was NaN; beta = 1e300 overflowed C to inf
    with pytest.raises(fem.FEMInputError, match=r"Rayleigh alpha_per_s must be a finite number >= 0 1/s \(at most 1e\+100\), got 1e\+300"):
        fem.RayleighDamping(1e300, 0.0)
    with pytest.raises(fem.FEMInputError, match=r"Rayleigh beta_s .* got 1e\+300"):
        fem.RayleighDamping(0.0, 1e300)
    with pytest.raises(fem.FEMInputError, match=r"zeta1 .* got 1e\+200"):
        fem.RayleighDamping.from_ratios(10.0, 1e200, 20.0, 0.02)


def test_damping_that_overflows_in_the_modal_basis():
    s, tip = cantilever()
    # beta = 1e100 s is accepted on its own, but beta * omega_max^2 ~ 1e110 is finite too: the
    # response is then a valid, finite, fully damped one; 1e100 * omega^2 overflows only for
    # omega > 1e104 rad/s, which no finite model here reaches -> a finite result, not NaN
    r = fem.simulate(s, duration_s=0.01, dt_s=1e-4, outputs=[(tip, "uy")], damping=fem.RayleighDamping(0.0, 1e100),
                     loads=[fem.NodalLoad(fem.RectangularPulse(-50.0, 0.002), tip, "uy")])
    assert np.all(np.isfinite(r.displacement))
    # quasi-static creep under such damping: |u| <= |F| t / (beta k_1) -- far below the 1e-4 m static tip deflection
    assert np.abs(r.displacement).max() < 1e-90


@pytest.mark.parametrize("duration,dt", [(1e6, 1e-4), (2.0, 1e-9), (1e100, 1.0)])
def test_step_count_is_bounded_up_front(duration, dt):
    # 1e6 s / 1e-4 s tried to allocate 74.5 GiB; 2 s / 1e-9 s ran for hours
    s, tip = cantilever()
    with pytest.raises(fem.FEMInputError, match=r"asks for .* time steps; at most 10,000,000 are allowed\. With 1 output\(s\), "
                                                r"0 load\(s\) and 24 mode\(s\)/DOF\(s\) the run would need about .* GiB of memory and .* s"):
        fem.simulate(s, duration_s=duration, dt_s=dt, outputs=[(tip, "uy")])


def test_memory_is_bounded_up_front_with_the_estimate():
    s, tip = cantilever()
    outputs = [(n, d) for n in range(s.n_nodes) for d in fem.DOF_NAMES] * 6  # 180 outputs
    with pytest.raises(fem.FEMInputError, match=r"5,000,000 steps .* 180 output\(s\).* about \d+(\.\d+)? GiB of memory \(allowed 2 GiB\) and take about"):
        fem.simulate(s, duration_s=500.0, dt_s=1e-4, outputs=outputs)


@pytest.mark.parametrize("outputs,message", [
    ([("a", "uy")], r"outputs\[0\] node must be an integer >= 0, got 'a' \(str\)"),
    ([(1.7, "uy")], r"outputs\[0\] node must be an integer >= 0, got 1\.7 \(float\)"),  # was int(1.7) = node 1
    ([(1, "uy", 0)], r"outputs\[0\] must be a \(node, dof\) pair"),
    ("uy", "outputs must be a list of"),
    ([(1, "qq")], "unknown DOF 'qq'"),
])
def test_bad_outputs(outputs, message):
    s, _ = cantilever()
    with pytest.raises(fem.FEMInputError, match=message):
        fem.simulate(s, duration_s=0.01, dt_s=1e-4, outputs=outputs)


def test_bad_simulate_options():
    s, tip = cantilever()
    kw = dict(duration_s=0.01, dt_s=1e-4, outputs=[(tip, "uy")])
    with pytest.raises(fem.FEMInputError, match="loads must be a list of NodalLoad/VectorLoad items, got None"):
        fem.simulate(s, loads=None, **kw)
    with pytest.raises(fem.FEMInputError, match=r"Newmark gamma must be a finite number .* got '0\.5' \(str\)"):
        fem.simulate(s, gamma="0.5", **kw)
    with pytest.raises(fem.FEMInputError, match=r"Newmark gamma must be in \[0\.5, 1\] .* got 0\.3"):
        fem.simulate(s, gamma=0.3, method="newmark", **kw)
    with pytest.raises(fem.FEMInputError, match=r"n_modes must be an integer in 1\.\.24, got True"):
        fem.simulate(s, n_modes=True, **kw)
    with pytest.raises(fem.FEMInputError, match=r"record_energy must be True or False, got 'yes'"):
        fem.simulate(s, record_energy="yes", **kw)
    with pytest.raises(fem.FEMInputError, match=r"newmark_solver must be one of .* got 'lu'"):
        fem.simulate(s, newmark_solver="lu", **kw)
    with pytest.raises(fem.FEMInputError, match=r"damping must be a RayleighDamping, got 0"):
        fem.simulate(s, damping=0, **kw)  # 0 was taken as "no damping" by `damping or ...`
    with pytest.raises(fem.FEMInputError, match=r"load 0: node 99 does not exist"):
        fem.simulate(s, loads=[fem.NodalLoad(fem.HalfSinePulse(1.0, 0.002), 99, "uy")], **kw)


@pytest.mark.parametrize("method", ["newmark", "modal-newmark"])
def test_conditionally_stable_newmark_needs_a_small_enough_step(method):
    # beta = 1/6 (linear acceleration) diverges above omega dt = sqrt(12); before, it returned inf/NaN
    s, tip = cantilever()
    w_max = float(fem.modal_analysis(s).omega_rad_s.max())
    limit = 1.0 / np.sqrt(0.25 - 1.0 / 6.0)
    with pytest.raises(fem.FEMInputError, match=r"only conditionally stable .* Use dt_s <= " + f"{limit / w_max:.3g}"):
        fem.simulate(s, duration_s=0.01, dt_s=1e-4, outputs=[(tip, "uy")], beta=1.0 / 6.0, method=method)
    ok = fem.simulate(s, duration_s=2e-3, dt_s=0.9 * limit / w_max, outputs=[(tip, "uy")], beta=1.0 / 6.0,
                      method=method, loads=[fem.NodalLoad(fem.HalfSinePulse(-50.0, 1e-3), tip, "uy")])
    assert np.all(np.isfinite(ok.displacement))


def test_non_finite_load_samples_and_load_types():
    with pytest.raises(fem.FEMInputError, match=r"pulse amplitude_n must be a finite number \(N\) .* got inf"):
        fem.RectangularPulse(float("inf"), 0.01)
    with pytest.raises(fem.FEMInputError, match=r"SampledHistory values_n .* entry \(1,\) is nan"):
        fem.SampledHistory([0.0, 0.1, 0.2], [0.0, float("nan"), 1.0])
    with pytest.raises(fem.FEMInputError, match=r"SampledHistory t_s .* entry \(2,\) is 1e\+300"):
        fem.SampledHistory([0.0, 0.1, 1e300], [0.0, 1.0, 1.0])
    with pytest.raises(fem.FEMInputError, match=r"StaticRelease force_n .* got inf"):
        fem.StaticRelease(node=0, dof="uy", force_n=float("inf"))
    with pytest.raises(fem.FEMInputError, match=r"VectorLoad shape .* entry \(1,\) is nan"):
        fem.VectorLoad(fem.HalfSinePulse(1.0, 0.01), [0.0, float("nan")])
    with pytest.raises(fem.FEMInputError, match=r"NodalLoad node must be an integer >= 0, got 'tip' \(str\)"):
        fem.NodalLoad(fem.HalfSinePulse(1.0, 0.01), "tip", "uy")
    with pytest.raises(fem.FEMInputError, match="unknown DOF 'uw'"):
        fem.NodalLoad(fem.HalfSinePulse(1.0, 0.01), 3, "uw")
    with pytest.raises(fem.FEMInputError, match="unknown DOF 'r'"):
        fem.StaticRelease(node=3, dof="r", force_n=1.0)


def test_response_overflow_is_an_error_not_nan():
    # a 1e100 N pulse on a shape of 1e100: each is accepted; the response (~1e195 m) is finite
    # but its energy u K u / 2 (~1e395 J) is not -> an error instead of inf in the result
    s, tip = cantilever()
    shape = np.zeros(s.n_full_dof)
    shape[6 * tip + 1] = 1e100
    with pytest.raises(fem.FEMError, match=r"response overflowed float64"):
        fem.simulate(s, duration_s=0.01, dt_s=1e-4, outputs=[(tip, "uy")], record_energy=True,
                     loads=[fem.VectorLoad(fem.RectangularPulse(1e100, 0.002), shape)])


def test_metrics_bad_input():
    t = np.linspace(0.0, 1.0, 100)
    x = np.sin(20.0 * t)
    with pytest.raises(fem.FEMInputError, match=r"threshold_ratio must be a fraction in \(0, 1\) .* got 2"):
        fem.residual_vibration(t, x, threshold_ratio=2)  # was accepted: the threshold above the maximum
    with pytest.raises(fem.FEMInputError, match="t_s must be increasing and uniformly spaced"):
        fem.residual_vibration(t[::-1], x)
    with pytest.raises(fem.FEMInputError, match="modal must be a fem.ModalResult or None"):
        fem.residual_vibration(t, x, modal="modes")  # raised AttributeError
    with pytest.raises(fem.FEMInputError, match="result must be a fem.TransientResult"):
        fem.residual_vibration_metrics({"t_s": t})


def test_orientation_helpers_refuse_bad_axes():
    with pytest.raises(fem.FEMInputError, match=r"member axis must have shape \(3,\)"):
        fem.paper_rotation([1.0, 0.0])  # raised a raw ValueError from tuple unpacking
    with pytest.raises(fem.FEMInputError, match=r"member axis must be a unit vector, got \[2\.0, 0\.0, 0\.0\]"):
        fem.reference_vector_rotation([2.0, 0.0, 0.0], [0.0, 0.0, 1.0])  # gave a non-orthonormal rotation
    with pytest.raises(fem.FEMInputError, match=r"rotation t must have shape \(3, 3\)"):
        fem.block_rotation(np.eye(2))


def test_element_functions_refuse_bad_input():
    props = fem.BeamProperties.from_material_section(MAT, SEC)
    with pytest.raises(fem.FEMInputError, match=r"element length_m .* got -0\.1"):
        fem.local_mass(props, -0.1)
    with pytest.raises(fem.FEMInputError, match=r"props must be a fem.BeamProperties"):
        fem.local_stiffness({"E_pa": 1.0}, 0.1)
    with pytest.raises(fem.FEMInputError, match=r"BeamProperties area_m2 .* got nan"):
        fem.BeamProperties(7e10, 2.6e10, 2700.0, float("nan"), 1e-8, 1e-8, 1e-8, 2e-8, 1e-4, 1e-4)
    with pytest.raises(fem.FEMInputError, match=r"node j coordinates must be an array of real numbers"):
        fem.element_matrices([0, 0, 0], ["1", 0, 0], MAT, SEC)


def _pulse_arguments():
    """(modal, keyword arguments) of a valid pulse on the cantilever tip."""
    system, tip = cantilever()
    modal = fem.modal_analysis(system)
    damping = fem.RayleighDamping.from_ratios(modal.frequencies_hz[0], 0.02, modal.frequencies_hz[3], 0.02)
    return modal, dict(load=(tip, "uy"), amplitude_n=-5.0, duration_s=0.004, damping=damping, outputs=[(tip, "uy")])


@pytest.mark.parametrize("change,message", [
    # int(node) accepted a bool, a float and a digit string as node 1 (the tip)
    ({"outputs": [(True, "uy")]}, r"outputs\[0\] node must be an integer >= 0, got True \(bool\)"),
    ({"outputs": [(1.0, "uy")]}, r"outputs\[0\] node must be an integer >= 0, got 1\.0 \(float\)"),
    ({"outputs": [("1", "uy")]}, r"outputs\[0\] node must be an integer >= 0, got '1' \(str\)"),
    ({"load": (True, "uy")}, r"pulse load node must be an integer >= 0, got True \(bool\)"),
    ({"load": (1, "uy", 0)}, r"pulse load must be a \(node, dof\) pair such as \(3, 'uy'\), got \(1, 'uy', 0\)"),
    # raw TypeError / ValueError from unpacking
    ({"outputs": (1, "uy")}, r"outputs\[0\] must be a \(node, dof\) pair such as \(3, 'uy'\), got 1\."),
    ({"outputs": "uy"}, r"outputs must be a list of \(node, dof\) pairs, got 'uy'"),
    ({"load": "uy"}, r"pulse load must be a \(node, dof\) pair such as \(3, 'uy'\), got 'uy'"),
    ({"load": 1}, r"pulse load must be a \(node, dof\) pair such as \(3, 'uy'\), got 1\."),
])
def test_bad_pulse_load_and_outputs(change, message):
    modal, good = _pulse_arguments()
    with pytest.raises(fem.FEMInputError, match=message):
        fem.rectangular_pulse_response(modal, **{**good, **change})


def test_pulse_needs_a_modal_result():
    modal, good = _pulse_arguments()
    with pytest.raises(fem.FEMInputError, match=r"modal must be a fem.ModalResult .*got AssembledSystem"):
        fem.rectangular_pulse_response(modal.system, **good)  # raised AttributeError


@pytest.mark.parametrize("method,args,message", [
    # NaN/inf times gave NaN or a zero envelope, a negative time extrapolated the free decay
    # backwards into the pulse, strings and bools were converted to times
    ("residual", (float("nan"),), r"tau_s must contain only finite numbers .* is nan"),
    ("residual", ([0.1, -0.2],), r"tau_s must be times >= 0 s from the end of the pulse; entry 1 is -0\.2"),
    ("residual", (["0.1"],), r"tau_s must be an array of real numbers .*'0\.1'"),
    ("envelope", (float("inf"),), r"tau_s must contain only finite numbers .* is inf"),
    ("truncation_bound_m", (float("nan"),), r"tau_s must contain only finite numbers .* is nan"),
    ("truncation_bound_m", (-0.5,), r"tau_s must be times >= 0 s from the end of the pulse; entry 0 is -0\.5"),
    ("displacement", (float("nan"),), r"t_s must contain only finite numbers .* is nan"),
    ("displacement", ([True],), r"t_s must be an array of real numbers .*True"),
    ("displacement", ([[0.1, 0.2]],), r"t_s must be a time or a 1-D array of times \[s\], got shape \(1, 2\)"),
    # order 4 raised IndexError, -1 silently gave the third derivative, True the first
    ("residual", (0.1, 4), r"residual order must be an integer in 0\.\.3, got 4"),
    ("residual", (0.1, -1), r"residual order must be an integer in 0\.\.3, got -1"),
    ("residual", (0.1, True), r"residual order must be an integer in 0\.\.3, got True \(bool\)"),
    ("envelope", (0.1, 5), r"envelope order must be an integer in 0\.\.3, got 5"),
])
def test_bad_pulse_response_times_and_orders(method, args, message):
    modal, good = _pulse_arguments()
    response = fem.rectangular_pulse_response(modal, **good)
    with pytest.raises(fem.FEMInputError, match=message):
        getattr(response, method)(*args)


@pytest.mark.parametrize("frame,shown", [("frame", "str"), (None, "NoneType")])
def test_frame_assembler_needs_a_frame(frame, shown):
    with pytest.raises(fem.FEMInputError, match=f"frame must be a fem.Frame, got {shown}"):
        fem.FrameAssembler(frame)  # raised AttributeError
    system, _ = cantilever()
    with pytest.raises(fem.FEMInputError, match="frame must be a fem.Frame, got AssembledSystem"):
        fem.FrameAssembler(system)
