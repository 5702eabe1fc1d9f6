"""shape_reference: a sampled reference convolved with a shaper."""

from __future__ import annotations

import numpy as np
import pytest

from cmrobot.errors import ShapingError
from cmrobot.shaping import impulse_sequence, shape_reference, zv, zvd


def test_grid_aligned_impulses_are_a_discrete_convolution():
    dt = 1e-3
    t = np.arange(500) * dt
    reference = np.column_stack([np.sin(7 * t), t ** 2, np.full_like(t, 0.3)])
    shaper = impulse_sequence([0.0, 0.05, 0.12], [0.25, 0.45, 0.3])   # 0, 50, 120 samples
    out = shape_reference(t, reference, shaper)
    assert out.t_s.size == 500 + 120 and out.reference.shape == (620, 3)
    np.testing.assert_allclose(np.diff(out.t_s), dt, rtol=1e-9)
    padded = np.vstack([reference, np.repeat(reference[-1:], 120, axis=0)])
    expected = sum(a * np.vstack([np.repeat(reference[:1], k, axis=0), padded[:620 - k]])
                   for a, k in zip(shaper.amplitudes, (0, 50, 120)))
    np.testing.assert_allclose(out.reference, expected, rtol=1e-13, atol=1e-15)  # round-off only
    np.testing.assert_allclose(out.delay_s, 0.12, rtol=1e-15)


def test_ramp_with_impulses_between_samples_is_exact():
    """Linear interpolation is exact for a piecewise-linear reference: a ramp 0 -> 1."""
    dt = 1e-3
    t = np.arange(1001) * dt
    ramp = np.clip((t - 0.1) / 0.5, 0.0, 1.0)
    shaper = zvd(3.3, damping_ratio=0.05)               # impulse times not on the grid
    out = shape_reference(t, ramp, shaper)
    ramp_at = lambda s: np.clip((s - 0.1) / 0.5, 0.0, 1.0)  # noqa: E731
    expected = sum(a * ramp_at(out.t_s - ti) for a, ti in zip(shaper.amplitudes, shaper.times_s))
    # exact away from the ramp's two corners, where a sample straddles a kink: O(dt / 0.5) there
    np.testing.assert_allclose(out.reference, expected, atol=dt / 0.5)
    corners = np.zeros(out.t_s.size, bool)
    for ti in shaper.times_s:
        corners |= (np.abs(out.t_s - ti - 0.1) < dt) | (np.abs(out.t_s - ti - 0.6) < dt)
    np.testing.assert_allclose(out.reference[~corners], expected[~corners], atol=1e-13)
    assert out.reference.ndim == 1 and out.reference[-1] == pytest.approx(1.0, abs=1e-15)
    assert out.t_s[-1] >= t[-1] + shaper.duration_s - 1e-12


def test_final_value_and_start_are_kept():
    t = np.linspace(0.0, 1.0, 1001)
    reference = np.column_stack([np.linspace(0, 1, 1001) ** 3, -np.linspace(0, 2, 1001)])
    out = shape_reference(t, reference, zv(2.2))
    np.testing.assert_allclose(out.reference[-1], reference[-1], rtol=1e-14)
    np.testing.assert_allclose(out.reference[0], reference[0], atol=1e-15)


@pytest.mark.parametrize(("t_s", "reference", "match"), [
    ([0.0, 0.1, 0.3], [1.0, 2.0, 3.0], "uniform step"),
    ([0.0, 0.1, 0.2], [1.0, 2.0], r"shape \(2,\)"),
    ([0.0], [1.0], ">= 2 samples"),
    ([0.0, 0.1, 0.2], [1.0, np.nan, 3.0], "finite"),
    ([0.2, 0.1, 0.0], [1.0, 2.0, 3.0], "increasing"),
])
def test_bad_references(t_s, reference, match):
    with pytest.raises(ShapingError, match=match):
        shape_reference(t_s, reference, zv(2.0))


def test_not_a_shaper():
    with pytest.raises(ShapingError, match="must be a Shaper"):
        shape_reference([0.0, 0.1], [0.0, 1.0], [0.5, 0.5])
