"""Dynamics maps: checked against the time-stepping path, an independent static solve and
dense eigen-solutions at sampled poses, and for their invariants over the whole map."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import cmrobot
from cmrobot import fem
from cmrobot.bridge.beam_model import build_beam_model
from cmrobot.dynamics import maps
from cmrobot.dynamics.maps import QUANTITIES, dynamics_map
from cmrobot.dynamics.vibration import Excitation, natural_frequencies, simulate_vibration
from cmrobot.errors import MechanismWarning
from cmrobot.executors import Executor
from cmrobot.rigid.cache import ROBOTS

GRID = 3  # 3 x 3 host nodes: the workspace corners, edge middles and centre


@pytest.fixture(scope="module")
def small_maps():
    """A 3 x 3 map of every configuration (the same host poses)."""
    out = {}
    for config in cmrobot.CONFIGURATIONS:
        robot = cmrobot.load(config)
        out[config] = (robot, dynamics_map(robot, GRID))
    return out


@pytest.mark.parametrize("config", list(cmrobot.CONFIGURATIONS))
def test_map_agrees_with_simulate_vibration(small_maps, config):
    """At sampled poses the modal pulse solution reproduces simulate_vibration (all 333 modes
    of D, 0.1 ms steps over 6 s, enough to settle to 5 %). Peaks: within the stated
    truncation bound plus the stepping path's own error -- it samples the peak every 0.1 ms
    (omega^2 dt^2 / 8 < 2e-5) and ramps the pulse edges over one step (second order, < 1e-4
    measured) -- and in any case within the required 0.5 %. Period: the simulation's FFT
    peak (Gaussian-interpolated on a 6 s record) to 1e-4 where one mode carries the response;
    where two share it (the map's period is the mode with the most energy, the FFT's Hann
    window over 6 s favours the slower-decaying one), the map's period is that of one of the
    model's modes (its undamped period within 2e-3: damping below 5 % lengthens a period by
    less than 0.13 %). Attenuation time: the simulation
    interpolates between 0.1 ms samples, to 2e-4 s."""
    robot, dmap = small_maps[config]
    for i, j in ((0, 0), (1, 1), (2, 2), (0, 2)):
        pose = robot.solve(dmap.grid.host_theta_rad[i, j], host=True)
        reference = simulate_vibration(robot, pose, t_end_s=6.0)
        for axis in ("y", "z"):
            ours, theirs = getattr(dmap, f"max_{axis}_m")[i, j], reference.metrics[axis].max_amplitude_m
            bound = getattr(dmap, f"truncation_{axis}_m")[i, j]
            assert abs(ours - theirs) <= bound + 1e-4 * theirs, (config, i, j, axis, ours, theirs, bound)
            np.testing.assert_allclose(ours, theirs, rtol=5e-3)
        z = reference.metrics["z"]
        assert z.settled
        if abs(dmap.period_s[i, j] - z.dominant_period_s) > 1e-4 * z.dominant_period_s:
            # two modes share the response: the map's period is still one of the model's modes
            periods = 1.0 / natural_frequencies(robot, pose, n_modes=12).frequencies_hz
            assert np.min(np.abs(periods - dmap.period_s[i, j])) <= 2e-3 * dmap.period_s[i, j], (config, i, j)
        np.testing.assert_allclose(dmap.attenuation_s[i, j], z.attenuation_time_s, atol=2e-4)


def test_compliance_is_an_independent_static_solve(small_maps):
    """The compliance of A13 from the re-assembled system equals K^-1 of the beam model built
    from scratch at that pose (Frame.assemble, solve_static): both are the same linear
    system, round-off 1e-10. The pose is closed from the map's reference pose, as the map
    closes it (K^-1 moves by ~1e4 x round-off with the geometry: a pose closed along another
    path differs at ~2e-10)."""
    for robot, dmap in small_maps.values():
        reference = robot.solve(maps._reference_host(robot, dmap.grid), host=True)
        for i, j in ((0, 0), (2, 1)):
            pose = robot.solve(dmap.grid.host_theta_rad[i, j], host=True, guess=reference)
            beam = build_beam_model(robot, pose, reducer_stiffness_nm_per_rad=robot.params["reducer_stiffness_nm_per_rad"])
            system = beam.frame.assemble()
            for axis, k in (("y", 1), ("z", 2)):
                u = system.solve_static(system.force_vector(beam.end_node, "u" + axis, 1.0))
                np.testing.assert_allclose(getattr(dmap, f"compliance_{axis}_m_per_n")[i, j], u[6 * beam.end_node + k], rtol=1e-10)


def test_the_map_is_in_metres_and_its_documents_in_mm(small_maps):
    """The map's lengths are SI: at a node its peaks equal the pulse response [m] of the beam
    model built from scratch at that pose (40 modes, sparse eigen-solver): the two all-mode
    peaks each lie within their own truncation bound, plus 1e-6 relative for the geometry
    (the pose closed along another path moves the model by ~1e4 x round-off) -- a peak in mm
    would miss by 1e3. The documents (CSV, shown arrays, shown statistics) are exactly 1e3 x
    the map's lengths under their ``_mm`` keys, and the other arrays as they are."""
    robot, dmap = small_maps["A"]
    reference = robot.solve(maps._reference_host(robot, dmap.grid), host=True)
    pose = robot.solve(dmap.grid.host_theta_rad[1, 1], host=True, guess=reference)
    beam = build_beam_model(robot, pose, reducer_stiffness_nm_per_rad=robot.params["reducer_stiffness_nm_per_rad"])
    modal = fem.modal_analysis(beam.frame.assemble(), 40, method="sparse", sigma_rad2_s2=0.0)
    e = dmap.excitation
    response = fem.rectangular_pulse_response(modal, load=(beam.end_node, "u" + e.direction), amplitude_n=e.force_n,
                                              duration_s=e.duration_s, damping=dmap.damping,
                                              outputs=[(beam.end_node, "uy"), (beam.end_node, "uz")])
    for k, axis in enumerate("yz"):
        theirs, _, their_bound = response.peak(k)
        ours, our_bound = getattr(dmap, f"max_{axis}_m")[1, 1], getattr(dmap, f"truncation_{axis}_m")[1, 1]
        assert 1e-6 < theirs < 1e-2  # a peak of a 50 N pulse on a palletizing arm, in metres
        assert abs(ours - theirs) <= our_bound + their_bound + 1e-6 * theirs, (axis, ours, theirs, our_bound, their_bound)
    shown = dmap.shown()
    for name in (*QUANTITIES, *maps.TRUNCATION):
        key, unit, factor = maps.shown_name(name)
        assert (key, unit, factor) == ((name.replace("_m", "_mm", 1), dmap.units[name].replace("m", "mm", 1), 1e3)
                                       if name in maps.IN_MM else (name, dmap.units[name], 1.0))
        np.testing.assert_array_equal(shown[key], factor * getattr(dmap, name))
    assert dmap.shown_stats("max_z_m").max == 1e3 * dmap.stats("max_z_m").max
    header, row = dmap.csv_header(), next(iter(dmap.csv_rows()))
    i, j = next(zip(*np.nonzero(dmap.grid.inside)))
    assert row[header.index("max_z_mm")] == 1e3 * dmap.max_z_m[i, j] and row[header.index("lateral_hz")] == dmap.lateral_hz[i, j]


def test_frequencies_are_identified_by_the_direction_a13_moves():
    """With its big arm and forearm 40 % narrower along the pin, D's first lateral and first
    in-plane modes are nearly degenerate and change order over the workspace: by index one
    would mix them up. Each mapped frequency is a mode of the dense eigen-solution (1e-9:
    ARPACK vs LAPACK) in which A13 moves along the arm plane's normal (lateral) or within
    the plane (in-plane)."""
    p = cmrobot.resolve_params()
    robot = cmrobot.load("D", forearm_b_m=0.6 * p["forearm_b_m"], big_arm_b_m=0.6 * p["big_arm_b_m"])
    dmap = dynamics_map(robot, 5)
    lateral_first = dmap.lateral_hz < dmap.in_plane_hz
    assert lateral_first.any() and (~lateral_first).any()
    normal = np.array([1.0, 0.0, 0.0])  # theta1 = 0
    for i, j in (tuple(np.argwhere(lateral_first)[0]), tuple(np.argwhere(~lateral_first)[0])):
        modes = natural_frequencies(robot, robot.solve(dmap.grid.host_theta_rad[i, j], host=True), n_modes=10)
        for value, lateral in ((dmap.lateral_hz[i, j], True), (dmap.in_plane_hz[i, j], False)):
            k = int(np.argmin(np.abs(modes.frequencies_hz - value)))
            np.testing.assert_allclose(modes.frequencies_hz[k], value, rtol=1e-9)
            along = abs(modes.end_direction[k] @ normal)
            assert (along > 0.99) if lateral else (along < 0.01), (i, j, value, along)
            # and it is the lowest mode of its kind
            kinds = np.abs(modes.end_direction[:k] @ normal) > 0.5
            assert not (kinds if lateral else ~kinds).any()
        np.testing.assert_allclose([modes.first_lateral_hz(), modes.first_in_plane_hz()], [dmap.lateral_hz[i, j], dmap.in_plane_hz[i, j]], rtol=1e-9)


def test_same_poses_in_every_configuration_and_mask_outside(small_maps):
    grids = [dmap.grid for _, dmap in small_maps.values()]
    for grid in grids[1:]:
        np.testing.assert_array_equal(grid.host_theta_rad, grids[0].host_theta_rad)
    for _, dmap in small_maps.values():
        for name in QUANTITIES:
            assert np.isfinite(getattr(dmap, name)).all(), name
        assert not dmap.mechanism.any()
    # a motor-angle grid of B: nodes outside A's workspace are masked (NaN) and not in the CSV
    robot = cmrobot.load("B")
    grid = robot.workspace.grid(4, kind="motor")
    assert (~grid.inside).any()
    dmap = dynamics_map(robot, grid)
    for name in QUANTITIES:
        values = getattr(dmap, name)
        assert np.isnan(values[~grid.inside]).all() and np.isfinite(values[grid.inside]).all()
    assert len(list(dmap.csv_rows())) == int(grid.inside.sum())


def test_blocks_and_workers_do_not_change_the_numbers():
    """The same numbers, bit for bit, whether the grid runs as one block or row by row (the
    eigen-solver's warm starts run along whole rows), and whether the worker is the caller's
    robot or one rebuilt from plain data (as a worker process does)."""
    robot = cmrobot.load("C")
    whole = dynamics_map(robot, 4, rows_per_block=4)
    rows = dynamics_map(robot, 4, rows_per_block=1)
    ROBOTS.clear()  # the next map rebuilds its robot from (config, params) like a fresh worker
    fresh = dynamics_map(cmrobot.load("C"), 4, rows_per_block=2)
    for other in (rows, fresh):
        for name in (*QUANTITIES, *maps.TRUNCATION):
            np.testing.assert_array_equal(getattr(other, name), getattr(whole, name), err_msg=name)


def test_processes_give_the_serial_numbers():
    """A pool (started per map) and an open session (kept for several maps, as the CLI and
    the benchmark use it) give the serial numbers; a parallel executor's default blocks
    give each worker at least BLOCKS_PER_WORKER of them (a 4-row grid: one block serially,
    one row per block on two workers)."""
    robots = {c: cmrobot.load(c) for c in "BD"}
    serial = {c: dynamics_map(r, 4) for c, r in robots.items()}
    assert serial["B"].settings["rows_per_block"] == maps.BLOCK_NODES // 4
    with Executor("processes", workers=2).session() as session:
        assert session.parallelism == 2
        kept = {c: dynamics_map(r, 4, executor=session) for c, r in robots.items()}
    pooled = dynamics_map(robots["B"], 4, executor=Executor("processes", workers=2))
    for parallel, config in ((kept["B"], "B"), (kept["D"], "D"), (pooled, "B")):
        assert parallel.settings["rows_per_block"] == 1
        for name in (*QUANTITIES, *maps.TRUNCATION):
            np.testing.assert_allclose(getattr(parallel, name), getattr(serial[config], name), rtol=1e-12, atol=0, err_msg=name)


def test_the_truncation_bound_holds_when_modes_are_added():
    """With 6 modes (none added: a target no pose misses) the peaks stay within their bound of
    the 40-mode peaks, and the bound shrinks as modes are added; with the default target,
    modes are added where the bound exceeds 0.1 % of the larger peak, and then it does not."""
    robot = cmrobot.load("D")
    few, many = dynamics_map(robot, 3, n_modes=6, truncation_target=1e6), dynamics_map(robot, 3, n_modes=40)
    assert (few.modes_used == 6).all()
    for axis in ("y", "z"):
        peak_few, peak_many = getattr(few, f"max_{axis}_m"), getattr(many, f"max_{axis}_m")
        bound_few, bound_many = getattr(few, f"truncation_{axis}_m"), getattr(many, f"truncation_{axis}_m")
        assert (np.abs(peak_few - peak_many) <= bound_few + bound_many).all()
        assert (bound_many <= bound_few).all()
    adaptive = dynamics_map(robot, 3, n_modes=6)
    larger = np.maximum(adaptive.max_y_m, adaptive.max_z_m)
    assert (adaptive.modes_used > 6).any() and (adaptive.modes_used <= 24).all()
    assert (np.maximum(adaptive.truncation_y_m, adaptive.truncation_z_m) <= 1e-3 * larger).all()
    ratio = adaptive.truncation_ratio()
    np.testing.assert_allclose(ratio.larger_peak, (np.maximum(adaptive.truncation_y_m, adaptive.truncation_z_m) / larger).max(), rtol=1e-12)
    for axis in ("y", "z"):
        peak, bound = getattr(adaptive, f"max_{axis}_m"), getattr(adaptive, f"truncation_{axis}_m")
        np.testing.assert_allclose(getattr(ratio, axis), (bound / peak).max(), rtol=1e-12)
    assert (ratio.truncation_target, ratio.n_modes) == (1e-3, 6) and ratio.larger_peak <= ratio.truncation_target
    assert ratio.to_dict() == {"y": ratio.y, "z": ratio.z, "larger_peak": ratio.larger_peak}


def test_a_mechanism_pose_is_named_marked_and_the_map_goes_on(monkeypatch):
    """The per-pose check compares K's lowest eigenvalue with MECHANISM_RTOL x tr K / tr M;
    with the threshold set between the poses' values, exactly the poses below it (computed
    independently, dense) are flagged, warned about and NaN, and the others are mapped."""
    robot = cmrobot.load("A")
    grid = robot.workspace.grid(3)
    ratio = np.zeros(grid.shape)
    for i, j in np.ndindex(grid.shape):
        beam = build_beam_model(robot, robot.solve(grid.host_theta_rad[i, j], host=True),
                                reducer_stiffness_nm_per_rad=robot.params["reducer_stiffness_nm_per_rad"])
        system = beam.frame.assemble()
        lowest = fem.modal_analysis(system, 1, method="dense").eigenvalues_rad2_s2[0]
        ratio[i, j] = lowest / (system.stiffness.diagonal().sum() / system.mass.diagonal().sum())
    ordered = np.sort(ratio.ravel())
    assert ordered[4] > ordered[3] * (1 + 1e-6)  # distinct far beyond the eigen-solvers' bound (1e-9)
    threshold = 0.5 * (ordered[3] + ordered[4])
    monkeypatch.setattr(maps, "MECHANISM_RTOL", threshold)
    with pytest.warns(MechanismWarning, match="mechanism at 4 of 9 poses"):
        dmap = dynamics_map(robot, grid)
    np.testing.assert_array_equal(dmap.mechanism, ratio < threshold)
    assert np.isnan(dmap.max_z_m[dmap.mechanism]).all() and np.isfinite(dmap.max_z_m[~dmap.mechanism]).all()
    assert len(dmap.mechanism_notes) == 4 and all("eigenvalue" in note or "mechanism" in note for _, note in dmap.mechanism_notes)


def test_bad_map_input_is_refused_before_the_work():
    robot = cmrobot.load("A")
    with pytest.raises(cmrobot.InputError, match="grid size"):
        dynamics_map(robot, 1)
    with pytest.raises(cmrobot.InputError, match="estimated at .* h"):
        dynamics_map(robot, 3001)
    with pytest.raises(cmrobot.InputError, match="rectangular"):
        dynamics_map(robot, 3, excitation=Excitation("half-sine"))
    with pytest.raises(cmrobot.InputError, match="alpha > 0 or beta > 0"):
        dynamics_map(robot, 3, damping=fem.RayleighDamping(0.0, 0.0))
    with pytest.raises(cmrobot.InputError, match="n_modes"):
        dynamics_map(robot, 3, n_modes=1)
    with pytest.raises(cmrobot.InputError, match="threshold_ratio"):
        dynamics_map(robot, 3, threshold_ratio=1.0)
    with pytest.raises(cmrobot.ParameterError, match="finite"):
        cmrobot.load("A", big_arm_length_m=float("nan"))
    with pytest.raises(cmrobot.InputError, match="quantity"):
        dynamics_map(robot, 2).stats("Jz")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a normal map warns about nothing
        dynamics_map(robot, 2)


def test_absolute_settle_tolerance_is_the_simulations():
    """settle_tolerance_m: the map's attenuation to an absolute 0.1 mm is the time after which
    simulate_vibration's Z history (all modes, 0.1 ms steps, extended until it settles) stays
    within 0.1 mm by fem.settling_time's rule: within 2e-4 s (the simulation interpolates
    between 0.1 ms samples; the pulse's edges are ramped over one step)."""
    robot = cmrobot.load("D")
    dmap = dynamics_map(robot, 3, settle_tolerance_m=1e-4)
    assert dmap.settle_tolerance_m == 1e-4
    pose = robot.solve(dmap.grid.host_theta_rad[1, 1], host=True)
    reference = simulate_vibration(robot, pose, settle_tolerance_m=1e-4)
    z = reference.metrics["z"]
    assert z.settled and z.threshold_kind == "absolute"
    np.testing.assert_allclose(dmap.attenuation_s[1, 1], z.attenuation_time_s, atol=2e-4)
    relative = dynamics_map(robot, 3)
    assert dmap.attenuation_s[1, 1] != relative.attenuation_s[1, 1]  # 0.1 mm is not 5 % of this peak
    with pytest.raises(cmrobot.InputError, match="settle_tolerance_m"):
        dynamics_map(robot, 2, settle_tolerance_m=-1.0)


@pytest.fixture(scope="module")
def map_of_d_nodes():
    """A 7 x 7 map of D, its worker, and every inside node's (i, j, host angles, assembled and
    factorised system) as the map's kernel builds it (closed from the reference pose)."""
    robot = cmrobot.load("D")
    dmap = dynamics_map(robot, 7, rows_per_block=2)
    grid = dmap.grid
    reference_host = maps._reference_host(robot, grid)
    worker = maps._local_worker(robot, reference_host, False)
    reference = robot.solver.solve(robot.workspace.from_host(reference_host))
    nodes = [(i, j, grid.theta_rad[i, j], maps._factorised(worker, robot.solver.solve_near(grid.theta_rad[i, j], reference).q))
             for i, j in zip(*np.nonzero(grid.inside))]
    return dmap, worker, nodes


def test_frequencies_are_the_shift_invert_lanczos_ones_within_1e_8(map_of_d_nodes):
    """Every node of a 7 x 7 map of D: the warm-started subspace solver's frequencies against
    shift-invert ARPACK (the map's solver before) on the same assembled system, within 1e-8
    relative -- the subspace solver's bound on the frequencies is EIGEN_RTOL / 2 = 5e-10 and ARPACK's
    own error ~3e-11 (against the dense inverted pencil), so 1e-8 leaves room only for a wrong mode,
    which it would catch;
    and the subspace solver's bound itself is met against the dense inverted pencil."""
    dmap, worker, nodes = map_of_d_nodes
    end, checked = worker.beam.end_node, 0
    for i, j, theta, system in nodes:
        lanczos = fem.modal_analysis(system, maps.DEFAULT_N_MODES, method="sparse", sigma_rad2_s2=0.0)
        expected = maps._frequencies(lanczos, end, float(theta[0]))
        np.testing.assert_allclose([dmap.lateral_hz[i, j], dmap.in_plane_hz[i, j]], [expected["lateral"], expected["in_plane"]],
                                   rtol=1e-8, atol=0)
        checked += 1
    assert checked == int(dmap.grid.inside.sum()) > 20
    cold = fem.modal_analysis(system, maps.DEFAULT_N_MODES, method="subspace", rtol=maps.EIGEN_RTOL)
    dense = fem.modal_analysis(system, method="dense").eigenvalues_rad2_s2[: maps.DEFAULT_N_MODES]
    # the dense inverted pencil's own error on this model is ~3e-11 (its conditioning): added to the bound
    assert np.all(np.abs(cold.eigenvalues_rad2_s2 / dense - 1.0) <= cold.error_bounds + 1e-10)


def test_the_pulse_metrics_are_those_of_converged_modes(map_of_d_nodes):
    """Every node of a 7 x 7 map of D: the peaks, period, attenuation time and truncation bounds
    the map gives (modes warm-started along the rows, each eigenvalue within EIGEN_RTOL = 1e-9)
    against the same pulse solution on modes converged to 1e-13 (a cold subspace start on the same
    assembled system). A Ritz vector's error is first order in its residual where its eigenvalue's is
    second, so the shapes -- and the peaks, linear in them -- may move by up to ~sqrt(1e-9) = 3e-5 in
    the worst case; measured 1.8e-10 here, and over the 41 x 41 map the peaks moved by 6.8e-8 and the
    attenuation times by 1.9e-9 from the code before the cubic warm start: within 1e-6. The period is
    the dominant mode's: a frequency, within 1e-8. The truncation bounds carry the residual
    flexibility, K^-1 less the 16 modes' part, a difference that amplifies the shapes' error (2.7e-6
    here, 3.0e-4 over the 41 x 41 map against the code before): within 1e-3, a bound compared with
    1e-3 of the peak."""
    dmap, worker, nodes = map_of_d_nodes
    options = maps._map_options(Excitation(), maps.DEFAULT_DAMPING, maps.DEFAULT_N_MODES, maps.DEFAULT_TRUNCATION_TARGET, 0.05, None)
    end = worker.beam.end_node
    for i, j, _, system in nodes:
        converged = fem.modal_analysis(system, maps.DEFAULT_N_MODES, method="subspace", rtol=1e-13)
        response = maps._pulse_response(converged, end, options)
        metrics, = fem.pulse_metrics([response], 2, threshold_ratio=0.05)
        peaks = {1: fem.pulse_peaks([response], 1)[0][::2], 2: (metrics.max_amplitude_m, metrics.peak_bound_m)}
        for name, expected, rtol in (("max_y_m", peaks[1][0], 1e-6), ("max_z_m", peaks[2][0], 1e-6), ("period_s", metrics.period_s, 1e-8),
                                     ("attenuation_s", metrics.attenuation_time_s, 1e-6), ("truncation_y_m", peaks[1][1], 1e-3),
                                     ("truncation_z_m", peaks[2][1], 1e-3)):
            np.testing.assert_allclose(getattr(dmap, name)[i, j], expected, rtol=rtol, atol=0, err_msg=f"{name} at node {(i, j)}")


def test_warm_starts_along_a_row_take_few_subspace_steps(monkeypatch):
    """The kernel's cost is its subspace steps: along a row of the 41 x 41 grid each pose starts
    from the last four poses' Ritz blocks extrapolated, with 5n/2 vectors, so a warm pose takes
    1-3 steps, 1.75 on average over D's 41 x 41 map (2.15 from the last two poses' blocks; 5.1 with the previous pose's block of 2n vectors alone, at EIGEN_RTOL 1e-10, before); the row's
    first pose starts cold, and only it."""
    steps = []
    analysis = fem.modal_analysis

    def counted(*args, **kwargs):
        result = analysis(*args, **kwargs)
        steps.append((kwargs.get("guess") is not None, result.iterations))
        return result

    monkeypatch.setattr(maps.fem, "modal_analysis", counted)
    robot = cmrobot.load("D")
    grid = robot.workspace.grid(41, kind="host")
    common = maps._common(robot, False, maps._reference_host(robot, grid), maps._map_options(
        Excitation(), maps.DEFAULT_DAMPING, maps.DEFAULT_N_MODES, maps.DEFAULT_TRUNCATION_TARGET, 0.05, None))
    blocks, _ = maps._blocks(grid, 1, common)
    result = maps._map_block(blocks[len(blocks) // 2])  # the middle row
    warm = [n for started, n in steps if started]
    assert not result["mechanism"].any() and len(steps) - len(warm) == 1  # one cold start (no failed warm start)
    assert len(warm) >= 30 and np.mean(warm) <= 2.0 and max(warm) <= 4


def _openblas_threads() -> list[int]:
    """The thread count of every OpenBLAS library loaded in this process."""
    from cmrobot.fem._threads import _controls

    return [get() for get, _ in _controls()]


def test_the_map_and_its_check_run_on_one_blas_thread(monkeypatch):
    """Every product, solve and eigen-solution of a pose is small (333 DOFs, 40 x 40 pencils):
    BLAS threads gain nothing there and, on a loaded machine, spun (the reference pose's dense
    check took 3.5 s, profiled at load ~4.5, against 0.1 s of CPU on one thread). So a map's blocks and the system check
    run on one OpenBLAS thread, even in a process that allows more, which is left as it was."""
    from threadpoolctl import threadpool_limits

    seen = {"pose": [], "check": []}
    pose, eigh = maps._pose, fem.system.sla.eigh

    def recorded_pose(*args, **kwargs):
        seen["pose"].append(max(_openblas_threads()))
        return pose(*args, **kwargs)

    def recorded_eigh(*args, **kwargs):
        seen["check"].append(max(_openblas_threads()))
        return eigh(*args, **kwargs)

    monkeypatch.setattr(maps, "_pose", recorded_pose)
    monkeypatch.setattr(fem.system.sla, "eigh", recorded_eigh)
    robot = cmrobot.load("D", link_young_pa=7.0e10)  # a robot of its own: its worker (and check) built here
    with threadpool_limits(limits=2, user_api="blas"):
        before = _openblas_threads()
        dynamics_map(robot, 2, progress=False)
        assert _openblas_threads() == before
    assert seen["pose"] and seen["check"]
    assert set(seen["pose"]) == {1} and set(seen["check"]) == {1}


def test_a_rows_pulse_searches_run_in_batches_of_bounded_size(monkeypatch):
    """A row's poses wait for their pulse search as their responses (~0.12 MB each for D); in
    batches of at most maps.PULSE_BATCH_POSES from the row's start, so that a map's memory does not
    grow with the length of its rows (a 201-node row held 24 MB at once). Batches of 2 on rows
    of 5 poses against whole rows: the same numbers to the batched search's own 1e-12 (each
    pose's search converges on its own: tests/fem for the searches together against alone), and
    the same bits whatever the blocks (the batches are counted from each row's start)."""
    robot = cmrobot.load("D")
    whole = dynamics_map(robot, 5, rows_per_block=5)
    sizes = []
    real = maps._pulse_row
    monkeypatch.setattr(maps, "_pulse_row", lambda w, poses, v, o: sizes.append(len(poses)) or real(w, poses, v, o))
    monkeypatch.setattr(maps, "PULSE_BATCH_POSES", 2)
    batched = dynamics_map(robot, 5, rows_per_block=5)
    assert max(sizes) == 2 and sum(sizes) == np.count_nonzero(np.isfinite(whole.in_plane_hz))
    other_blocks = dynamics_map(robot, 5, rows_per_block=2)
    for name in (*QUANTITIES, *maps.TRUNCATION):
        np.testing.assert_allclose(getattr(batched, name), getattr(whole, name), rtol=1e-12, atol=0, err_msg=name)
        np.testing.assert_array_equal(getattr(other_blocks, name), getattr(batched, name), err_msg=name)


def test_a_zero_baseline_statistic_has_no_percent_change_and_the_table_still_prints(small_maps):
    """A quantity that is 0 over the baseline's map (e.g. max |Y| of a purely in-plane response)
    has no relative change to state: None, shown as such, instead of a ZeroDivisionError."""
    import dataclasses

    a, d = small_maps["A"][1], small_maps["D"][1]
    still = dataclasses.replace(a, max_y_m=np.where(np.isfinite(a.max_y_m), 0.0, np.nan))
    comparison = maps.compare_dynamics_maps({"A": still, "D": d}, baseline="A")
    assert comparison.change_percent["D"]["max_y_m"] == {"mean": None, "max": None, "min": None}
    mean = (d.shown_stats("max_z_m").mean - a.shown_stats("max_z_m").mean) / a.shown_stats("max_z_m").mean
    assert comparison.change_percent["D"]["max_z_m"]["mean"] == pytest.approx(100 * mean, rel=1e-12)  # the others as before
    assert "max \\|Y\\|" in maps.dynamics_comparison_markdown(comparison, grid_note="")
    import matplotlib.pyplot as plt

    from cmrobot.viz import plot_dynamics_comparison

    plt.close(plot_dynamics_comparison(comparison))  # the figure too (its bars without a percentage there)
