"""Every Python block of the README runs as written (in a fresh interpreter, outside the repo)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_the_readme_has_python_examples():
    assert BLOCKS, "README.md has no ```python block"


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index, tmp_path):
    out = subprocess.run([sys.executable, "-c", BLOCKS[index]], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"README block {index + 1} failed:\n{BLOCKS[index]}\n{out.stderr[-3000:]}"


def _usage_lines() -> list[str]:
    text = README.read_text(encoding="utf-8")
    block = text.split("## Using it", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line.split("#", 1)[0].strip() for line in block.splitlines() if line.strip().startswith("cmrobot ")]


def test_every_documented_command_line_parses():
    """The options the README shows exist (argparse exits 2 on an unknown one)."""
    import shlex

    from cmrobot.cli import get_argument_parser

    lines = _usage_lines()
    assert len(lines) >= 8
    for line in lines:
        args = get_argument_parser().parse_args(shlex.split(line)[1:])
        assert callable(args.handler), line


# -- the README's result tables are what the code computes ---------------------------------
# They had gone stale once (the first vibration table omitted the motors; the inertia table
# survived a refit of the defaults). Each printed number must equal a fresh computation to
# half a unit of its last printed digit (the rounding), plus round-off.


def _table_after(heading: str) -> list[list[str]]:
    """The cells of the first Markdown table after ``heading`` (header and rule dropped)."""
    text = README.read_text(encoding="utf-8").split(heading, 1)[1]
    block = text[text.index("\n|") + 1:]
    rows = []
    for line in block.splitlines():
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows[2:]


def _printed(cell: str) -> tuple[float, float]:
    """The leading number of a cell and half a unit of its last digit."""
    number = re.match(r"[−-]?\d+(?:\.(\d+))?", cell)
    assert number, cell
    decimals = len(number.group(1) or "")
    return float(number.group(0).replace("−", "-")), 0.5 * 10.0 ** -decimals + 1e-12


def test_the_inertia_table_is_the_maps():
    import cmrobot
    from cmrobot.inertia import inertia_map

    rows = _table_after("### Moment of inertia (the paper's Section V)")
    assert [row[0] for row in rows] == list("ABCD")
    for row in rows:
        imap = inertia_map(cmrobot.load(row[0]), 101)
        jx, jz = imap.stats("Jx"), imap.stats("Jz")
        for cell, value in zip(row[1:], (jx.mean, jx.max, jx.min, jz.mean, jz.max, jz.min)):
            shown, half = _printed(cell)
            assert abs(shown - value) <= half, f"{row[0]}: README {cell} vs {value:.4f} kg m^2"


def test_the_vibration_table_is_the_simulation():
    import numpy as np

    import cmrobot
    from cmrobot.dynamics import natural_frequencies, simulate_vibration

    rows = _table_after("### Residual vibration (the paper's Section VI)")
    assert [row[0] for row in rows] == list("ABCD")
    for row in rows:
        robot = cmrobot.load(row[0])
        pose = robot.solve(np.radians([0, 10, 40, 0]), host=True)
        response = simulate_vibration(robot, pose, t_end_s=6.0)
        modes = natural_frequencies(robot, pose)
        y, z = response.metrics["y"], response.metrics["z"]
        values = (1e3 * y.max_amplitude_m, 1e3 * z.max_amplitude_m, z.dominant_period_s, z.attenuation_time_s,
                  modes.first_in_plane_hz(), modes.first_lateral_hz())
        for cell, value in zip(row[1:], values):
            shown, half = _printed(cell)
            assert abs(shown - value) <= half, f"{row[0]}: README {cell} vs {value:.5f}"


def test_the_reproduction_summary_is_the_report():
    """The README's summary table counts what `cmrobot reproduce` (grid 101, as the Quick
    start runs it) judges, group by group."""
    from cmrobot.report import reproduce
    from cmrobot.report.reproduction import VERDICTS

    rows = _table_after("### Reproducing the paper")
    rep = reproduce(grid=101, progress=False)
    groups = {"inertia ranges": "inertia_range", "D against A": "inertia_change", "residual vibration": "residual_vibration",
              "first frequency": "frequency_ratio", "section factors": "section_factor"}
    seen = set()
    for row in rows:
        name = next((g for label, g in groups.items() if row[0].startswith(label)), None)
        if name is None:  # the qualitative claims
            assert int(row[1]) == len(rep.claims) and row[2] == f"{sum(c.holds for c in rep.claims)} hold", row
            continue
        seen.add(name)
        mine = [r for r in rep.rows if r.target.group == name]
        counted = lambda cell: 0 if cell in ("—", "") else int(cell.split()[0])  # noqa: E731
        assert int(row[1]) == len(mine), row
        assert counted(row[2]) == sum(r.verdict == VERDICTS[0] for r in mine), row
        assert counted(row[3]) == sum(r.verdict == VERDICTS[1] for r in mine), row
    assert seen == set(groups.values())


# -- the Quick start's test command is CI's, and it installs the locked test tools ---------
# An unlocked `pip install ".[test]"` once turned a fresh machine red (a new mypy and numpy
# stubs); the lock constraints/test.txt decides which tool versions CI runs.

LOCK = README.parent / "constraints" / "test.txt"


def _quick_start_lines() -> list[str]:
    text = README.read_text(encoding="utf-8")
    block = text.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line.strip() for line in block.splitlines() if line.strip()]


def test_ci_runs_the_readme_test_command_with_the_lock():
    test_command = _quick_start_lines()[1]
    assert test_command == 'python3 -m venv .venv && . .venv/bin/activate && pip install -c constraints/test.txt ".[test]" && pytest'
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert [line for line in ci.splitlines() if "pytest" in line and not line.startswith("#")] == [test_command]


def test_the_test_lock_pins_every_package_but_not_cmrobot():
    lines = [line.split("#", 1)[0].strip() for line in LOCK.read_text(encoding="utf-8").splitlines()]
    pins = [line for line in lines if line]
    names = [re.split(r"==", pin, maxsplit=1)[0].lower() for pin in pins]
    assert all(re.fullmatch(r"[A-Za-z0-9._-]+==[A-Za-z0-9.+!-]+", pin) for pin in pins), [p for p in pins if "==" not in p]
    assert "cmrobot" not in names and len(names) == len(set(names))
    assert {"mypy", "numpy", "scipy-stubs", "pytest", "ruff", "fastapi"} <= set(names)
