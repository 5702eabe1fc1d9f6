"""The identifiability analysis on matrices whose answer is known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot.dynamics.identifiability import analyse_sensitivity
from cmrobot.errors import InputError


def test_well_posed_matrix_matches_the_inverse_information_matrix():
    rng = np.random.default_rng(11)
    S = rng.normal(size=(40, 4)) * np.array([3.0, 1.0, 0.5, 10.0])
    result = analyse_sensitivity(S, ["a", "b", "c", "d"])
    covariance = np.linalg.inv(S.T @ S)  # an independent recomputation (normal equations)
    std = np.sqrt(np.diag(covariance))
    # the SVD and the normal equations agree to round-off amplified by cond(S)^2 ~ 1e3
    np.testing.assert_allclose(result.relative_std, std, rtol=1e-10)
    np.testing.assert_allclose(result.correlation, covariance / np.outer(std, std), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(result.singular_values, np.linalg.svd(S, compute_uv=False), rtol=1e-12)
    np.testing.assert_allclose(result.condition_number, result.singular_values[0] / result.singular_values[-1], rtol=1e-12)
    assert result.rank == 4 and result.undetermined == () and result.no_effect == () and result.trade_offs == ()


def test_diagonal_matrix_gives_one_over_the_sensitivity():
    S = np.diag([100.0, 0.5])  # one target per parameter, 1 % and 200 % 1-sigma
    result = analyse_sensitivity(S, ["stiff", "soft"])
    np.testing.assert_allclose(result.relative_std, [0.01, 2.0], rtol=1e-14)
    np.testing.assert_allclose(result.correlation, np.eye(2), atol=1e-15)
    assert result.undetermined == ("soft",)
    assert result.determined == ("stiff",)
    assert any("soft is undetermined" in line for line in result.explain())


def test_zero_column_has_no_effect_and_infinite_uncertainty():
    rng = np.random.default_rng(5)
    S = np.column_stack([rng.normal(size=6), np.zeros(6), rng.normal(size=6)])
    result = analyse_sensitivity(S, ["fIy", "fIz", "fA"])
    assert result.no_effect == ("fIz",) and result.undetermined == ("fIz",)
    assert np.isinf(result.relative_std[1]) and np.all(np.isfinite(result.relative_std[[0, 2]]))
    assert np.isinf(result.condition_number) and result.rank == 2
    assert result.correlation[0, 1] == 0.0 and result.correlation[1, 1] == 1.0
    doc = result.to_dict()
    assert doc["relative_std"]["fIz"] is None and doc["condition_number"] is None and doc["undetermined"] == ["fIz"]


def test_proportional_columns_are_one_trade_off():
    """Two parameters whose effects are proportional (2:1): only 2 ln a + ln b is
    determined, a and b move along (1, -2)/sqrt(5) without changing the residuals."""
    rng = np.random.default_rng(3)
    u = rng.normal(size=8)
    S = np.column_stack([2.0 * u, u])
    result = analyse_sensitivity(S, ["a", "b"])
    assert result.undetermined == ("a", "b") and result.rank == 1
    direction = np.array([result.trade_offs[0]["direction"]["a"], result.trade_offs[0]["direction"]["b"]])
    np.testing.assert_allclose(np.abs(direction), [1 / np.sqrt(5), 2 / np.sqrt(5)], atol=1e-4)  # rounded to 4 digits
    np.testing.assert_allclose(result.correlation[0, 1], -1.0, rtol=1e-12)  # null space (1, -2): anti-correlated


def test_more_parameters_than_residuals():
    S = np.array([[1.0, 2.0, 0.5]])
    result = analyse_sensitivity(S, ["a", "b", "c"])
    assert result.rank == 1 and set(result.undetermined) == {"a", "b", "c"}
    assert any("1 target value(s) cannot determine 3 parameters" in line for line in result.explain())


def test_a_series_sized_matrix_is_analysed_without_the_full_u():
    rng = np.random.default_rng(8)
    S = rng.normal(size=(20000, 3))
    result = analyse_sensitivity(S, ["a", "b", "c"])
    np.testing.assert_allclose(result.relative_std, np.sqrt(np.diag(np.linalg.inv(S.T @ S))), rtol=1e-10)
    assert result.to_dict()["sensitivity"] is None  # too many rows for the report


def test_bad_input():
    with pytest.raises(InputError, match="shape"):
        analyse_sensitivity(np.ones((3, 2)), ["a"])
    with pytest.raises(InputError, match="NaN"):
        analyse_sensitivity(np.array([[1.0, np.nan]]), ["a", "b"])
    with pytest.raises(InputError, match="max_relative_std"):
        analyse_sensitivity(np.eye(2), ["a", "b"], max_relative_std=0.0)
