"""compare_maps and fit.evaluate return a frozen InertiaComparison carrying the settings of the
maps compared (grid, point, bodies counted, parameters), with values equal to an independent
recomputation from the maps' arrays and a to_dict() in the document layout of summary.json."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import cmrobot
from cmrobot.inertia.fit import evaluate
from cmrobot.inertia.maps import InertiaComparison, compare_maps, inertia_map


@pytest.fixture(scope="module")
def maps():
    return {c: inertia_map(cmrobot.load(c), 7, about_point_m=(0.1, 0.0, 0.0)) for c in "ABD"}


def test_a_frozen_comparison_with_the_settings_of_its_maps(maps):
    comparison = compare_maps(maps, baseline="B")
    assert isinstance(comparison, InertiaComparison)
    with pytest.raises(dataclasses.FrozenInstanceError):
        comparison.baseline = "A"
    assert comparison.configs == ("A", "B", "D") and comparison.baseline == "B"
    assert comparison.grid_kind == "host" and comparison.grid_shape == (7, 7)
    assert comparison.about_point_m == (0.1, 0.0, 0.0) and comparison.include_fixed is True
    assert comparison.params == {c: m.params for c, m in maps.items()}


def test_values_equal_a_recomputation_from_the_map_arrays(maps):
    comparison = compare_maps(maps, baseline="B")
    doc = json.loads(json.dumps(comparison.to_dict()))  # the document is plain JSON
    assert doc["baseline"] == "B" and list(doc["configs"]) == ["A", "B", "D"]
    for q, field in (("Jx", "Jx_kgm2"), ("Jz", "Jz_kgm2")):
        values = {c: getattr(m, field)[m.grid.inside] for c, m in maps.items()}
        base = {"mean": values["B"].mean(), "max": values["B"].max(), "min": values["B"].min()}
        for c, v in values.items():
            for k, stat in (("mean", v.mean()), ("max", v.max()), ("min", v.min())):
                # a mean of 49 numbers summed in another order: 1e-14 relative; max and min exact
                np.testing.assert_allclose(comparison.value(c, q, k), stat, rtol=1e-14)
                np.testing.assert_allclose(comparison.change(c, q, k), 100 * (stat - base[k]) / base[k], rtol=1e-11, atol=1e-11)
                assert doc["configs"][c][q][k] == comparison.value(c, q, k)
                assert doc["configs"][c]["change_percent"][q][k] == comparison.change(c, q, k)
    assert comparison.change("B", "Jz", "max") == 0.0
    with pytest.raises(cmrobot.InputError, match="'Jy'"):
        comparison.value("A", "Jy", "mean")
    with pytest.raises(cmrobot.InputError, match="'C' is not in the comparison"):
        comparison.change("C", "Jx", "mean")
    with pytest.raises(cmrobot.InputError, match="'median'"):
        comparison.value("A", "Jx", "median")


def test_maps_made_with_other_settings_are_refused(maps):
    other = inertia_map(cmrobot.load("C"), 7)  # about the origin, not (0.1, 0, 0)
    with pytest.raises(cmrobot.InputError, match="map of C .* same settings"):
        compare_maps({**maps, "C": other}, baseline="A")


def test_evaluate_carries_its_grid_and_parameters():
    params = cmrobot.resolve_params()
    comparison = evaluate(params, grid=5)
    assert isinstance(comparison, InertiaComparison) and comparison.grid_shape == (5, 5) and comparison.baseline == "A"
    assert comparison.configs == tuple(cmrobot.CONFIGURATIONS)
    for config in comparison.configs:
        m = inertia_map(cmrobot.load(config, **params), 5)
        assert comparison.params[config] == m.params
        assert comparison.value(config, "Jz", "max") == float(np.nanmax(m.Jz_kgm2))
