"""The shipped defaults are the fitted set: every consistent published figure lies in its
published band (cmrobot/paper/targets.yaml), C's Jz minimum is out of this layout's reach
(measured), the paper's trends hold; and the fit itself behaves."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import spearmanr

import cmrobot
import cmrobot.rigid.params
from cmrobot.errors import InputError
from cmrobot.inertia import fit as fit_module
from cmrobot.inertia.fit import (
    FIT_BOUNDS,
    FitSettings,
    evaluate,
    fit_inertia,
    fit_targets,
    jz_excess_c_over_b,
    measure,
    residuals,
)
from cmrobot.inertia.maps import inertia_map
from cmrobot.paper import load_targets

REPORT = Path(__file__).resolve().parents[2] / "docs" / "fit_inertia.json"


def test_defaults_are_the_reported_fit():
    """docs/fit_inertia.json describes the shipped defaults (recomputed: 1e-9 relative, the
    JSON keeps 17 digits and the maps are deterministic)."""
    report = json.loads(REPORT.read_text())
    shipped = cmrobot.resolve_params()
    for name, value in report["params"].items():
        np.testing.assert_allclose(shipped[name], value, rtol=1e-15)
    comparison = evaluate(shipped, grid=report["settings"]["report_grid"])
    paper = load_targets()
    for row in report["rows"]:
        np.testing.assert_allclose(measure(comparison, paper.target(row["target"])), row["model"], rtol=1e-9)
    r = residuals(evaluate(shipped, grid=report["settings"]["grid"]), [paper.target(n) for n in report["fitted"]])
    np.testing.assert_allclose(0.5 * float(r @ r), report["cost"], rtol=1e-9)  # the cost the fit ended at


@pytest.mark.parametrize("grid", [41, 101])
def test_every_consistent_figure_lies_in_its_published_band(grid):
    """The tolerance is the published band (10 % on the range ends, 3 / 5 points on the
    Table-5 changes), on a grid finer than the fit's and on the report's."""
    comparison = evaluate(cmrobot.resolve_params(), grid=grid)
    fitted, left_out = fit_targets()
    assert len(fitted) == 20 and {t.name for t in left_out} == {"inertia_change.D.Jx.max", "inertia_range.C.Jz.min"}
    for target in fitted:
        model = measure(comparison, target)
        assert abs(model - target.value) <= target.half_width, (target.name, target.value, model, target.half_width)
    for target in left_out:
        assert target.inconsistency or target.limit  # left out only with a stated reason


def test_c_jz_minimum_is_out_of_reach_of_this_layout():
    """C's Jz exceeds B's at every pose for any parameter set (random sets in the fit box),
    so C's minimum is above B's; C's band lies wholly below B's: both cannot be met."""
    rng = np.random.default_rng(10)
    paper = load_targets()
    c_min, b_min = paper.target("inertia_range.C.Jz.min"), paper.target("inertia_range.B.Jz.min")
    assert c_min.value + c_min.half_width < b_min.value - b_min.half_width  # 8.8 < 12.6
    sets = [cmrobot.resolve_params()]
    sets += [cmrobot.resolve_params({n: float(rng.uniform(lo, hi)) for n, (lo, hi) in FIT_BOUNDS.items()}) for _ in range(6)]
    for params in sets:
        maps = {c: inertia_map(cmrobot.load(c, **params), 11) for c in "BC"}
        excess = jz_excess_c_over_b(maps)
        assert excess.size == 121 and excess.min() > 0.0, excess.min()
        assert maps["C"].stats("Jz").min > maps["B"].stats("Jz").min


def test_paper_trends_over_the_workspace(robots):
    """Jz grows with the reach of A13; Jx grows with theta2 and theta3 (the paper's Section V.B)."""
    for config, robot in robots.items():
        imap = inertia_map(robot, 15)
        grid = imap.grid
        reach = np.array([[cmrobot.forward_kinematics(robot, grid.theta_rad[i, j]).position_m[1] for j in range(15)] for i in range(15)])
        host = grid.host_theta_rad
        jx, jz = imap.Jx_kgm2.ravel(), imap.Jz_kgm2.ravel()
        assert spearmanr(jz, reach.ravel())[0] > 0.95, config  # Jz grows with the reach of A13
        assert spearmanr(jx, host[..., 1].ravel())[0] > 0.85, config  # Jx grows with theta2 ...
        assert spearmanr(jx, host[..., 2].ravel())[0] > 0.1, config  # ... and with theta3
        assert spearmanr(jz, host[..., 1].ravel())[0] < -0.7, config  # farther reach = smaller angles
        assert spearmanr(jz, host[..., 2].ravel())[0] < -0.4, config


SMALL = dict(bounds={"motor4_mass_kg": (0.5, 20.0), "motor3_mass_kg": (1.0, 30.0)},
             settings=FitSettings(grid=5, report_grid=5, sobol=4, starts=1, max_evaluations=9))


def test_fit_is_reproducible_improves_on_its_start_and_keeps_its_budget():
    a, b = fit_inertia(**SMALL, progress=False), fit_inertia(**SMALL, progress=False)
    assert a == b  # the same seed, the same fit (elapsed time aside)
    assert a.cost <= a.start_cost
    assert a.evaluations <= SMALL["settings"].budget
    for name, (lo, hi) in SMALL["bounds"].items():
        assert lo <= a.params[name] <= hi
    assert "| inertia_change.D.Jz.mean [%] |" in a.markdown() and "table5_jx_max" in a.markdown()


def test_progress_bar_reaches_its_total(monkeypatch):
    seen = []

    class Bar:
        def __init__(self, *, total, **kwargs):
            self.total, self.n = total, 0

        def update(self, k):
            self.n += k

        def set_postfix(self, **kwargs):
            pass

        def refresh(self):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            seen.append((self.n, self.total))

    monkeypatch.setattr(fit_module, "progress_bar", Bar)
    report = fit_inertia(**SMALL, progress=True)
    assert seen == [(report.evaluations, report.evaluations)]


@pytest.mark.parametrize("settings, message", [
    (dict(sobol=0), r"sobol = 0 is outside \[2, 4096\]"),
    (dict(sobol=100_000_000), r"sobol = 100000000 is outside \[2, 4096\] \(this request: up to 100002400 evaluations, about \d+ h serial\)"),
    (dict(seed=-1), r"seed = -1 is outside \[0, 4294967295\]"),
    (dict(starts=0), r"starts = 0 is outside \[1, 16\]"),
    (dict(starts=8, sobol=4), "must not exceed sobol"),
    (dict(grid=2.5), "must be an integer"),
])
def test_fit_settings_name_the_allowed_range(settings, message):
    with pytest.raises(InputError, match=message):
        FitSettings(**settings)


def test_fit_refuses_a_budget_below_one_jacobian():
    with pytest.raises(InputError, match="too small for 36 free parameters"):
        fit_inertia(settings=FitSettings(max_evaluations=10))


def test_fit_inertia_cli_writes_a_loadable_parameter_file(tmp_path, capsys):
    from cmrobot.cli.main import main

    out, report = tmp_path / "fitted.yaml", tmp_path / "fit.md"
    status = main(["fit-inertia", "--grid", "3", "--report-grid", "3", "--sobol", "2", "--starts", "1",
                   "--max-evaluations", "37", "-o", str(out), "--report", str(report), "--quiet"])
    assert status in (0, 1)  # 1: not converged with this tiny budget, and said so
    captured = capsys.readouterr()
    assert status == 0 or "did not converge" in captured.err
    fitted = cmrobot.rigid.params.load_params_file(out)
    assert fitted["lev_rod1_length_m"] is None  # the parallelograms stay ideal (derived sides)
    robot = cmrobot.load("D", **fitted)
    assert robot.solve(np.radians([0, 10, 40, 0]), host=True).residual_m <= 1e-10
    assert "| target | paper | model |" in report.read_text()
    assert json.loads(report.with_suffix(".json").read_text())["settings"]["grid"] == 3
    assert "| inertia_change.D.Jx.min [%] |" in captured.out


@pytest.mark.parametrize("argv, message", [
    (["--sobol", "0"], "sobol = 0 is outside [2, 4096]"),
    (["--sobol", "1e8"], "sobol = 100000000 is outside [2, 4096]"),
    (["--seed", "-1"], "seed = -1 is outside [0, 4294967295]"),
    (["--starts", "0"], "starts = 0 is outside [1, 16]"),
    (["--report", "{tmp}/fit.json"], "name the Markdown report"),
    (["--report", "{tmp}/missing/fit.md"], "missing"),
    (["-o", "{tmp}"], "directory"),
])
def test_fit_inertia_cli_bad_input_is_a_clear_error_before_any_fitting(tmp_path, capsys, monkeypatch, argv, message):
    from cmrobot.cli.main import main

    def no_fit(*args, **kwargs):
        raise AssertionError("fitted before checking its input")

    monkeypatch.setattr(fit_module, "evaluate_block", no_fit)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    output = [] if "-o" in argv else ["-o", str(tmp_path / "f.yaml")]
    assert main(["fit-inertia", *output, "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "f.yaml").exists()


def test_fit_inertia_cli_rejects_a_fraction():
    from cmrobot.cli.main import main

    with pytest.raises(SystemExit) as exit_info:
        main(["fit-inertia", "--sobol", "2.5"])
    assert exit_info.value.code == 2
