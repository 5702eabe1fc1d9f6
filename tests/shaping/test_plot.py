"""viz.plot_sensitivity draws sensitivity curves (headless)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from cmrobot import viz  # noqa: E402
from cmrobot.errors import InputError  # noqa: E402
from cmrobot.shaping import ei, sensitivity_curve, zv, zvd  # noqa: E402


def test_curves_bands_and_tolerance_are_drawn(tmp_path):
    curves = {"ZV": sensitivity_curve(zv(2.0)), "ZVD": sensitivity_curve(zvd(2.0)), "EI": sensitivity_curve(ei(2.0))}
    fig = viz.plot_sensitivity(curves, operating_range_ratio=(0.62, 0.98))
    ax = fig.axes[0]
    lines = ax.get_lines()
    # one curve and one band bar per shaper, plus the tolerance line
    curve_lines = [line for line in lines if len(line.get_xdata()) > 2]
    assert len(curve_lines) == 3
    np.testing.assert_allclose(curve_lines[0].get_ydata(), 100 * curves["ZV"].residual, rtol=1e-15)  # in percent
    bars = [line for line in lines if len(line.get_xdata()) == 2 and line.get_ydata()[0] < 0]
    np.testing.assert_allclose(sorted(b.get_xdata()[1] - b.get_xdata()[0] for b in bars),
                               sorted(c.insensitivity for c in curves.values()), rtol=1e-12)
    assert any(line.get_ydata()[0] == pytest.approx(5.0) for line in lines if len(line.get_xdata()) == 2)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("±3.2 %" in t for t in labels) and any("operating range" in t for t in labels)
    assert min(ax.get_yticks()) >= 0 and "[%" in ax.get_ylabel()
    viz.save_figure(fig, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10_000
    plt.close(fig)


def test_given_axes_and_bad_input():
    fig, ax = plt.subplots()
    assert viz.plot_sensitivity(sensitivity_curve(zv(1.0)), ax, max_percent=12) is fig
    assert ax.get_ylim()[1] == pytest.approx(12 * 1.02)
    with pytest.raises(InputError, match="no curves"):
        viz.plot_sensitivity([])
    with pytest.raises(InputError, match="not a SensitivityCurve"):
        viz.plot_sensitivity({"x": [1, 2]})
    plt.close(fig)
