"""cmrobot dynamics-map: its files agree with each other (the summary recomputes from the
CSVs), the printed comparison is the file's, and bad input is refused before any work."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from cmrobot.cli.main import main
from cmrobot.dynamics.maps import QUANTITIES, shown_name


def _csv(path):
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dyn") / "maps"
    assert main(["dynamics-map", "--config", "A,D", "--grid", "3", "--out", str(out), "--quiet", "--json"]) == 0
    return out


def test_outputs_recompute_from_the_csvs(run):
    summary = json.loads((run / "summary.json").read_text())
    assert sorted(p.name for p in run.iterdir()) == sorted(
        ["comparison.md", "comparison.png", "dynamics_A.csv", "dynamics_A.png", "dynamics_D.csv", "dynamics_D.png", "overview.png", "summary.json"])
    tables = {c: _csv(run / f"dynamics_{c}.csv") for c in "AD"}
    np.testing.assert_array_equal(tables["A"]["theta2_deg"], tables["D"]["theta2_deg"])  # the same poses
    np.testing.assert_array_equal(tables["A"]["theta3_host_deg"], tables["D"]["theta3_host_deg"])
    for config, table in tables.items():
        assert len(table["theta2_deg"]) == 9 and (table["mechanism"] == 0).all()
        stats = summary["maps"][config]["stats"]
        for name in map(lambda quantity: shown_name(quantity)[0], QUANTITIES):  # the documents' keys (lengths in mm)
            values = table[name]
            # the CSV holds 17 significant digits: the statistics agree to round-off
            np.testing.assert_allclose([stats[name]["mean"], stats[name]["max"], stats[name]["min"]],
                                       [values.mean(), values.max(), values.min()], rtol=1e-12)
            pct = summary["comparison"]["configs"][config]["change_percent"][name]["mean"]
            base = tables["A"][name].mean()
            np.testing.assert_allclose(pct, 100 * (values.mean() - base) / base, rtol=1e-9, atol=1e-9)
        ratio = max(table["truncation_z_mm"] / table["max_z_mm"])
        np.testing.assert_allclose(summary["maps"][config]["truncation_ratio_max"]["z"], ratio, rtol=1e-12)
    md = (run / "comparison.md").read_text()
    mean_z = summary["comparison"]["configs"]["D"]["max_z_mm"]["mean"]
    pct = summary["comparison"]["configs"]["D"]["change_percent"]["max_z_mm"]["mean"]
    assert f"| max \\|Z\\| [mm] | mean | {summary['comparison']['configs']['A']['max_z_mm']['mean']:.4g} | {mean_z:.4g} ({pct:+.1f} %) |" in md
    for name in ("comparison.png", "overview.png", "dynamics_D.png"):
        assert (run / name).stat().st_size > 20_000


def test_help_explains_units_and_conventions(capsys):
    with pytest.raises(SystemExit):
        main(["dynamics-map", "--help"])
    text = capsys.readouterr().out
    for needle in ("mm/N", "[Hz]", "host-angle grid", "lateral", "arm plane", "--executor", "--set", "deg"):
        assert needle in text, needle


@pytest.mark.parametrize("argv, message", [
    (["--grid", "1"], "grid size"),
    (["--grid", "3001"], "estimated at"),
    (["--set", "big_arm_length_m=nan"], "finite"),
    (["--n-modes", "1"], "n_modes"),
    (["--pulse-s", "0"], "duration"),
    (["--threshold", "1.5"], "threshold"),
    (["--alpha", "0", "--beta", "0"], "alpha > 0 or beta > 0"),
    (["--config", "E"], "E"),
    (["--max-hours", "nan"], "--max-hours nan must be a number > 0 [h]"),
    (["--max-hours", "0"], "--max-hours 0.0 must be a number > 0 [h]"),
    (["--payload-kg", "0", "--payload-box-m", "0.3,0.2,0.2"], "--payload-box-m / --payload-offset-m need --payload-kg"),
    (["--payload-box-m", "0.3,0.2,0.2"], "--payload-box-m / --payload-offset-m need --payload-kg"),
    (["--payload-kg", "0", "--payload-offset-m", "0,0,-0.1"], "--payload-box-m / --payload-offset-m need --payload-kg"),
])
def test_bad_input_is_refused_and_nothing_is_written(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    options = argv if argv[0] == "--config" else ["--config", "A", *argv]
    assert main(["dynamics-map", *options, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_the_default_executor_is_auto_and_the_summary_says_so(run, capsys):
    """As typed, the command runs on this process and its background workers (``auto``);
    ``--help`` says what that does."""
    summary = json.loads((run / "summary.json").read_text())
    assert {summary["maps"][c]["settings"]["executor"] for c in "AD"} == {"auto"}
    with pytest.raises(SystemExit):
        main(["dynamics-map", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "default auto" in text and "as soon as they are up" in text


def test_figures_drawn_in_worker_processes_are_the_bytes_of_those_drawn_here(run, tmp_path):
    """The figures are drawn on the command's session: with ``processes`` every one in a worker,
    with ``serial`` all in this process; the files are the same bytes (and so is every other file
    but the summary, which names its executor)."""
    serial, workers = tmp_path / "serial", tmp_path / "workers"
    common = ["dynamics-map", "--config", "A,D", "--grid", "3", "--quiet"]
    assert main([*common, "--executor", "serial", "--out", str(serial)]) == 0
    assert main([*common, "--executor", "processes", "--workers", "2", "--out", str(workers)]) == 0
    names = sorted(p.name for p in serial.iterdir())
    assert names == sorted(p.name for p in workers.iterdir()) == sorted(p.name for p in run.iterdir())
    for name in names:
        if name != "summary.json":
            assert (serial / name).read_bytes() == (workers / name).read_bytes(), name
    assert (serial / "overview.png").read_bytes() == (run / "overview.png").read_bytes()  # auto: wherever its session drew them
