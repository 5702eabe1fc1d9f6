"""The figures docs/shaping.md prints for configuration A are what the code computes now:
the comparison's table rows, the fixed ZV's residual under the payload change and the check
of the scheduled ZV (each to half a unit of its last printed digit)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from cmrobot.shaping.schedule import CACHE_ENV

DOC = Path(__file__).resolve().parents[2] / "docs" / "shaping.md"
#: Table label -> strategy key.
LABELS = {"unshaped": "unshaped", "S-curve, jerk time = first period": "scurve", "fixed ZV (empty, centre)": "fixed_zv",
          "fixed ZVD (empty, centre)": "fixed_zvd", "scheduled ZV": "scheduled_zv", "scheduled ZVD": "scheduled_zvd",
          "scheduled EI (5 %)": "scheduled_ei", "robust minimax": "robust"}


def _half_unit(cell: str) -> float:
    decimals = cell.split(".")[1] if "." in cell else ""
    return 0.5 * 10.0 ** -len(decimals) + 1e-12


def _rows() -> list[list[str]]:
    text = DOC.read_text(encoding="utf-8").split("Measured (500 Hz, 20 modes, 9 × 9 mode maps):", 1)[1]
    block = text[text.index("\n|") + 1:]
    rows = []
    for line in block.splitlines():
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return [r for r in rows[2:] if r[0] == "A"]


@pytest.fixture(scope="module")
def comparison_a(tmp_path_factory):
    from cmrobot.motion.pattern import load_pattern
    from cmrobot.shaping.comparison import compare_config, schedule_check

    pattern = load_pattern("pallet_4x3x4")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(tmp_path_factory.mktemp("cache")))
        comp = compare_config("A", pattern, payloads_kg=(0.0, 20.0))
        check = schedule_check(comp.mode_map, kind="zv", box_m=tuple(pattern.box_m.tolist()))
    return comp, check


def test_the_table_rows_of_a(comparison_a):
    comp, _ = comparison_a
    rows = _rows()
    assert [LABELS[r[1]] for r in rows] == list(LABELS.values())
    for row in rows:
        d = comp.summary(LABELS[row[1]])
        for cell, value in zip(row[2:], (1e3 * d["loaded_peak_residual_m"], d["loaded_mean_settle_s"], d["delay_per_box_s"],
                                         d["cycles_per_hour"])):
            assert abs(float(cell) - value) <= _half_unit(cell), (row, cell, value)


def test_the_fixed_shaper_under_the_payload_change_and_the_check(comparison_a):
    from cmrobot.shaping.comparison import workspace_residual

    comp, check = comparison_a
    text = DOC.read_text(encoding="utf-8")
    empty = re.search(r"leaves 0-([\d.]+) % \(A\)", text)
    loaded = re.search(r"\*\*(\d+)-(\d+) % \(A\)", text)
    worst = re.search(r"worst V ([\d.]+) % \(A\)", text)
    v = 100 * workspace_residual(comp)
    assert abs(float(empty.group(1)) - v[0].max()) <= _half_unit(empty.group(1))
    assert v[0].min() < 0.05  # "0": the fixed shaper's own pose is on the grid's cell, V ~ 0 near it
    assert abs(float(loaded.group(1)) - v[1].min()) <= _half_unit(loaded.group(1))
    assert abs(float(loaded.group(2)) - v[1].max()) <= _half_unit(loaded.group(2))
    assert abs(float(worst.group(1)) - 100 * check.worst) <= _half_unit(worst.group(1))
    np.testing.assert_array_less(check.delay_ratio, 1.0)  # the bar: at most one period
