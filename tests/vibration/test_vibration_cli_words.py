"""cmrobot vibration's summary line says "n/a" for the period of an axis that does not move.

With the force along world x at theta1 = 0 the arm plane's symmetry leaves Y and Z at
round-off (the metrics take them as no motion: no period); the line on standard error
printed "Z period nan s" with exit 0 while metrics.md said n/a. Found by running the
command with each force direction.
"""

from __future__ import annotations

import csv

import numpy as np

from cmrobot.cli.main import main


def test_an_axis_that_does_not_move_has_no_nan_period(tmp_path, capsys):
    out = tmp_path / "vib"
    assert main(["vibration", "--config", "D", "--theta", "0,10,40,0", "--host", "--direction", "x", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    with open(out / "response_D.csv", newline="") as handle:
        rows = np.array([[float(v) for v in row.values()] for row in csv.DictReader(handle)])
    x, z = np.abs(rows[:, 1]).max(), np.abs(rows[:, 3]).max()
    assert x > 1e-4 and z <= 1e-7 * x  # Z at round-off of the solve (vibration.ROUND_OFF_RATIO)
    line = next(text for text in err.splitlines() if text.startswith("configuration D:"))
    assert "nan" not in line.lower()
    assert "Z period n/a (no motion)" in line


def _strict(text: str):
    """JSON as the standard defines it: NaN and Infinity are not JSON."""
    import json

    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")

    return json.loads(text, parse_constant=refuse)


def test_modes_json_is_json_when_no_mode_is_lateral(capsys):
    """With --n 1 at the standard pose (its lowest mode in-plane) there is no lateral mode among
    the modes computed: --json printed the token NaN (not JSON; the service answers null for the
    same document). Found by parsing the command's output strictly."""
    assert main(["modes", "--config", "D", "--theta", "0,10,40,0", "--host", "--n", "1", "--json"]) == 0
    doc = _strict(capsys.readouterr().out)
    assert doc["mode_kinds"] == ["in-plane"]
    assert doc["first_lateral_hz"] is None and doc["first_in_plane_hz"] == doc["frequencies_hz"][0]
    assert main(["modes", "--config", "D", "--theta", "0,10,40,0", "--host", "--n", "4", "--json"]) == 0
    doc = _strict(capsys.readouterr().out)
    assert doc["first_lateral_hz"] == doc["frequencies_hz"][doc["mode_kinds"].index("lateral")]
