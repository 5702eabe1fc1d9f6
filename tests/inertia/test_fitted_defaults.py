"""The shipped defaults are the fitted set: they reproduce the paper's figures within the
tolerances the fit reached, and the paper's trends hold."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

import cmrobot
import cmrobot.rigid.params
from cmrobot.inertia.fit import (
    PAPER_RANGES_KGM2,
    PAPER_TABLE5_PERCENT,
    evaluate,
    fit_inertia,
    residuals,
)
from cmrobot.inertia.maps import inertia_map

REPORT = Path(__file__).resolve().parents[2] / "docs" / "fit_inertia.json"
#: Tolerances the fit reached (docs/fit_inertia.md): largest |model - paper|.
RANGE_TOL_KGM2 = 9.0
CHANGE_TOL_PERCENT = 12.5


def test_defaults_reproduce_the_fit_report_exactly():
    report = json.loads(REPORT.read_text())
    comparison = evaluate(cmrobot.resolve_params(), grid=report["grid"])
    r = residuals(comparison)
    np.testing.assert_allclose(0.5 * r @ r, report["cost"], rtol=1e-9)
    for row, expected in zip(_rows(comparison), report["rows"]):
        assert row[0] == expected["figure"]
        np.testing.assert_allclose(row[2], expected["model"], rtol=1e-9)


def _rows(comparison):
    out = []
    for config, ranges in PAPER_RANGES_KGM2.items():
        for q, (lo, hi) in ranges.items():
            out.append((f"{config} {q} min [kg m^2]", lo, comparison["configs"][config][q]["min"]))
            out.append((f"{config} {q} max [kg m^2]", hi, comparison["configs"][config][q]["max"]))
    for q, changes in PAPER_TABLE5_PERCENT.items():
        for k, target in changes.items():
            out.append((f"D vs A {q} {k} [%]", target, comparison["configs"]["D"]["change_percent"][q][k]))
    return out


def test_published_figures_within_the_reached_tolerances_and_signs():
    comparison = evaluate(cmrobot.resolve_params(), grid=41)
    for name, paper, model in _rows(comparison):
        tol = CHANGE_TOL_PERCENT if name.endswith("[%]") else RANGE_TOL_KGM2
        assert abs(model - paper) <= tol, (name, paper, model)
        if name.endswith("[%]"):
            assert np.sign(model) == np.sign(paper), (name, paper, model)  # the A -> D changes have the paper's signs


def test_paper_trends_over_the_workspace(robots):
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


def test_fit_is_reproducible_and_improves_on_its_start():
    kwargs = dict(bounds={"motor4_mass_kg": (0.5, 20.0), "motor3_mass_kg": (1.0, 30.0)}, grid=5, sobol_points=4, starts=1, max_evaluations=9)
    a, b = fit_inertia(**kwargs), fit_inertia(**kwargs)
    assert a.params == b.params
    assert a.cost <= a.start_cost
    assert a.evaluations <= 4 + 9 + 1
    assert "| D vs A Jz mean [%] |" in a.markdown()


def test_fit_inertia_cli_writes_a_loadable_parameter_file(tmp_path, capsys):
    from cmrobot.cli.main import main

    out, report = tmp_path / "fitted.yaml", tmp_path / "fit.md"
    assert main(["fit-inertia", "--grid", "3", "--sobol", "2", "--starts", "1", "--max-evaluations", "2", "-o", str(out),
                 "--report", str(report), "--quiet"]) == 0
    fitted = cmrobot.rigid.params.load_params_file(out)
    assert fitted["lev_rod1_length_m"] is None  # the parallelograms stay ideal (derived sides)
    robot = cmrobot.load("D", **fitted)
    assert robot.solve(np.radians([0, 10, 40, 0]), host=True).residual_m <= 1e-10
    assert "| figure | paper | model |" in report.read_text() and report.with_suffix(".json").exists()
    assert "| D vs A Jx min [%] |" in capsys.readouterr().out
