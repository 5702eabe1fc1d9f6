"""The README and the pages of docs/: every Python block runs as written (in a fresh
interpreter, outside the repo), every command line shown parses, the result tables are
what the code computes, and every link points at something in the repository."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
#: The README and every page of docs/, the places the documentation lives.
PAGES = [README, *sorted(DOCS.glob("*.md"))]


def _name(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


BLOCKS = [(page, index, block) for page in PAGES
          for index, block in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S))]


def test_the_docs_have_python_examples():
    assert BLOCKS, "neither README.md nor docs/*.md has a ```python block"
    assert any(page == DOCS / "guide.md" for page, _, _ in BLOCKS), "docs/guide.md shows no Python"


@pytest.mark.parametrize(("page", "index", "block"), BLOCKS, ids=[f"{_name(p)}-{i + 1}" for p, i, _ in BLOCKS])
def test_python_block_runs(page, index, block, tmp_path):
    out = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"{_name(page)} block {index + 1} failed:\n{block}\n{out.stderr[-3000:]}"


def _command_lines(page: Path, after: str = "") -> list[str]:
    """The ``cmrobot ...`` lines of the ```bash blocks of ``page`` (after the heading ``after``
    when given), comments and a trailing ``&`` dropped."""
    text = page.read_text(encoding="utf-8")
    if after:
        text = text.split(after, 1)[1]
    lines = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            command = line.split("#", 1)[0].strip().removesuffix("&").strip()
            if command.startswith("cmrobot "):
                lines.append(command)
    return lines


def _usage_lines() -> list[str]:
    """The command-line page's list of every command (its first bash block)."""
    text = (DOCS / "cli.md").read_text(encoding="utf-8")
    block = text.split("## Every command", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line.split("#", 1)[0].strip() for line in block.splitlines() if line.strip().startswith("cmrobot ")]


def test_every_documented_command_line_parses():
    """The options the README and docs/ show exist (argparse exits 2 on an unknown one)."""
    import shlex

    from cmrobot.cli import get_argument_parser

    lines = _usage_lines()
    assert len(lines) >= 8
    everywhere = [line for page in PAGES for line in _command_lines(page)]
    assert set(lines) <= set(everywhere)
    for line in everywhere:
        args = get_argument_parser().parse_args(shlex.split(line)[1:])
        assert callable(args.handler), line


# -- the result tables are what the code computes --------------------------------------------
# They had gone stale once (the first vibration table omitted the motors; the inertia table
# survived a refit of the defaults). Each printed number must equal a fresh computation to
# half a unit of its last printed digit (the rounding), plus round-off.


def _table_after(page: Path, heading: str) -> list[list[str]]:
    """The cells of the first Markdown table after ``heading`` in ``page`` (header and rule dropped)."""
    text = page.read_text(encoding="utf-8").split(heading, 1)[1]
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

    rows = _table_after(DOCS / "results.md", "## Moment of inertia (the paper's Section V)")
    assert [row[0] for row in rows] == list("ABCD")
    for row in rows:
        imap = inertia_map(cmrobot.load(row[0]), 101)
        jx, jz = imap.stats("Jx"), imap.stats("Jz")
        for cell, value in zip(row[1:], (jx.mean, jx.max, jx.min, jz.mean, jz.max, jz.min)):
            shown, half = _printed(cell)
            assert abs(shown - value) <= half, f"{row[0]}: docs/results.md {cell} vs {value:.4f} kg m^2"


def test_the_vibration_table_is_the_simulation():
    import numpy as np

    import cmrobot
    from cmrobot.dynamics import natural_frequencies, simulate_vibration

    rows = _table_after(DOCS / "results.md", "## Residual vibration (the paper's Section VI)")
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
            assert abs(shown - value) <= half, f"{row[0]}: docs/results.md {cell} vs {value:.5f}"


def test_the_reproduction_summary_is_the_report():
    """The README's summary table counts what `cmrobot reproduce` (grid 101, as the Quick
    start runs it) judges, group by group."""
    from cmrobot.report import reproduce
    from cmrobot.report.reproduction import VERDICTS

    rows = _table_after(README, "### What the first command produces")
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


# -- the front page and the links ------------------------------------------------------------

#: The front page's limit: ~170 lines (the speed figures are on it, as the team asks), with
#: 10 lines of slack for a merged edit.
FRONT_PAGE_LINES = 180
#: The docs pages the front page sends a reader to (issue 13: guide, CLI, service,
#: verification, speed, layout; and the results behind the Quick start's table).
LINKED_PAGES = ("guide", "cli", "service", "results", "verification", "speed", "layout", "motion", "mechanism")


def test_the_front_page_is_short_and_links_every_page():
    text = README.read_text(encoding="utf-8")
    lines = text.count("\n")
    assert lines <= FRONT_PAGE_LINES, f"README.md has {lines} lines; keep the front page to {FRONT_PAGE_LINES} (move detail to docs/)"
    for heading in ("## The study", "## The workflow", "## Quick start", "### What the first command produces"):
        assert f"\n{heading}\n" in text, f"README.md has no '{heading}' section"
    for name in LINKED_PAGES:
        assert f"](docs/{name}.md)" in text, f"README.md does not link docs/{name}.md"
    # the workflow: one command per step, in the order model -> pose -> inertia map -> beam model
    # -> vibration -> report -> service
    steps = [line.split()[1] for line in _command_lines(README, "## The workflow")[:7]]
    assert steps == ["urdf", "pose", "inertia-map", "modes", "vibration", "reproduce", "serve"], steps


def _slug(heading: str) -> str:
    """GitHub's anchor for a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", text, flags=re.M)}


def _links(page: Path) -> list[str]:
    """The targets of the page's Markdown links and images and of its HTML ``src``/``href``,
    code blocks left out."""
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    return re.findall(r"\]\(([^)\s]+)\)", text) + re.findall(r"(?:src|href)=[\"']([^\"']+)[\"']", text)


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_every_link_points_into_the_repository(page):
    """A relative link or image resolves to a file of the repository (and its #anchor to a
    heading of that page); nothing points at the project's private `shared/` folder."""
    text = page.read_text(encoding="utf-8")
    assert "shared/" not in text, f"{_name(page)} mentions shared/, which is not in the repository"
    links = _links(page)
    assert links or page.parent == DOCS, f"{_name(page)} links nothing"
    for link in links:
        if re.match(r"[a-z][a-z0-9+.-]*:", link):  # https:, mailto:, data:
            continue
        path, _, anchor = link.partition("#")
        target = (page.parent / path).resolve() if path else page
        assert target.is_relative_to(ROOT), f"{_name(page)}: {link} leaves the repository"
        assert target.exists(), f"{_name(page)}: {link} -> {target.relative_to(ROOT)} does not exist"
        if anchor and target.suffix == ".md":
            assert anchor in _anchors(target), f"{_name(page)}: {link}: no heading '#{anchor}' in {_name(target)}"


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
