"""Figures and tables of the residual vibration of the end point A13 (the paper's Section VI).

* :func:`plot_responses`: displacement of A13 [mm] along world axes (Y and Z by default)
  against time [s], several
  configurations overlaid (the paper's Figures 18-19), with the end of the load marked.
* :func:`plot_reference_fit`: a measured (reference) response against a fitted one.
* :func:`metrics_table_markdown`: the Table-6-style metrics of several configurations.

Every function takes optional axes, returns the figure (or text), and never calls ``show()``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cmrobot.errors import InputError

__all__ = ["metrics_table_markdown", "plot_reference_fit", "plot_responses"]

#: Line colour of each configuration (others: matplotlib's colour cycle).
CONFIG_COLORS = {"A": "#2f6fc9", "B": "#d62728", "C": "#2ca02c", "D": "#f08c00"}
#: Label of the vertical line at the end of the load.
LOAD_END_LABEL = "load ends"
_MM = 1e3


def _labelled(results) -> list[tuple[str, object]]:
    """[(label, VibrationResult)] from a mapping label -> result or a sequence of results."""
    if isinstance(results, Mapping):
        items = [(str(k), v) for k, v in results.items()]
    else:
        if hasattr(results, "t_s"):
            results = [results]
        items = [(str(getattr(r, "config", f"#{i + 1}")), r) for i, r in enumerate(results)]
    if not items:
        raise InputError("no results to plot")
    return items


def _load_end_s(result) -> float:
    """Time [s] at which the load ends = start of the residual-vibration window."""
    metrics = getattr(result, "metrics", None) or {}
    for axis in ("z", "y"):
        if axis in metrics:
            return float(metrics[axis].window_start_s)
    excitation = getattr(result, "excitation", None)
    if excitation is not None and getattr(excitation, "kind", "") in ("rectangular", "half-sine"):
        return float(excitation.duration_s)
    return float("nan")


def _time_labels(axes) -> None:
    """Time label under the bottom panel, and under the top one unless they share x."""
    axes[-1].set_xlabel("time [s]")
    if not axes[0].get_shared_x_axes().joined(axes[0], axes[-1]):
        axes[0].set_xlabel("time [s]")


def plot_responses(results, axes=None, *, title: bool = True, directions: tuple[str, ...] = ("y", "z")):
    """Displacement of the end point A13 [mm] along world axes against time [s], configurations overlaid.

    Args:
        results: :class:`cmrobot.dynamics.vibration.VibrationResult` objects: a sequence (labelled
            by their ``config``) or a mapping label -> result.
        axes: One matplotlib axes per direction; a new n x 1 figure when omitted.
        title: Title each panel and the figure.
        directions: The world axes drawn, one panel each (``"x"``, ``"y"``, ``"z"``; default Y and Z).

    Returns:
        The ``matplotlib.figure.Figure``. Each response is a line labelled by its
        configuration (``y_m * 1000``, ``z_m * 1000``, ... against ``t_s``); a dotted vertical
        line labelled :data:`LOAD_END_LABEL` marks each distinct end of the load.
    """
    import matplotlib.pyplot as plt

    items = _labelled(results)
    directions = tuple(directions)
    if not directions or not set(directions) <= {"x", "y", "z"}:
        raise InputError(f"directions {directions!r} must be a non-empty choice of 'x', 'y', 'z'")
    if axes is None:
        fig, axes = plt.subplots(len(directions), 1, figsize=(9, 3.25 * len(directions)), sharex=True, constrained_layout=True)
        axes = np.atleast_1d(axes)
    if len(axes) != len(directions):
        raise InputError(f"plot_responses needs {len(directions)} axes ({', '.join(d.upper() for d in directions)}), got {len(axes)}")
    fig = axes[0].figure
    cycle = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
    ends = sorted({round(t, 12) for t in (_load_end_s(r) for _, r in items) if np.isfinite(t)})
    for ax, axis in zip(axes, directions):
        for k, (label, result) in enumerate(items):
            values = np.asarray(getattr(result, f"{axis}_m"), float) * _MM
            color = CONFIG_COLORS.get(label, cycle[k % len(cycle)])
            ax.plot(np.asarray(result.t_s, float), values, color=color, linewidth=1.2, label=label)
        for n, t_end in enumerate(ends):
            ax.axvline(t_end, color="0.35", linestyle=":", linewidth=1.0, label=LOAD_END_LABEL if n == 0 else "_nolegend_")
        ax.axhline(0.0, color="0.7", linewidth=0.6, zorder=0)
        ax.set_ylabel(f"{axis.upper()} displacement [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(title="configuration", fontsize=8, title_fontsize=8, loc="upper right")
        if title:
            ax.set_title(f"{axis.upper()} displacement of the end point A13", fontsize=10)
    _time_labels(axes)
    if title:
        exc = getattr(items[0][1], "excitation", None)
        if exc is not None:
            what = f"{exc.kind} {exc.force_n:g} N along {exc.direction}"
            if exc.kind in ("rectangular", "half-sine"):
                what += f", {exc.duration_s * 1e3:g} ms"
            fig.suptitle(f"Response of A13 to a {what}", fontsize=10)
    return fig


def plot_reference_fit(t_s, reference_y_m, reference_z_m, fitted_y_m, fitted_z_m, axes=None,
                       reference_label: str = "measured", fitted_label: str = "fitted model"):
    """A reference (measured) end-point response against a fitted one, Y and Z panels [mm].

    Args:
        t_s: (n,) sample times [s], shared by all four series.
        reference_y_m, reference_z_m: Reference displacements [m].
        fitted_y_m, fitted_z_m: Fitted model displacements [m] at the same times.
        axes: Two matplotlib axes (Y, Z); a new 2 x 1 figure when omitted.
        reference_label, fitted_label: Legend texts.

    Returns:
        The ``matplotlib.figure.Figure``; each panel's title gives the RMS difference [mm].

    Raises:
        ValueError: series of different lengths.
    """
    import matplotlib.pyplot as plt

    t = np.asarray(t_s, float).reshape(-1)
    series = [np.asarray(v, float).reshape(-1) for v in (reference_y_m, reference_z_m, fitted_y_m, fitted_z_m)]
    if any(s.size != t.size for s in series):
        raise InputError(f"t_s has {t.size} samples; the series have {[s.size for s in series]}")
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    if len(axes) != 2:
        raise InputError(f"plot_reference_fit needs two axes (Y, Z), got {len(axes)}")
    fig = axes[0].figure
    for ax, axis, ref, fit in zip(axes, ("Y", "Z"), series[:2], series[2:]):
        marker = "." if t.size <= 400 else None  # sample dots only while they stay apart
        ax.plot(t, ref * _MM, color="0.3", linewidth=0.9, marker=marker, markersize=2.5, label=reference_label)
        ax.plot(t, fit * _MM, color="#d62728", linewidth=1.4, label=fitted_label)
        rms_mm = float(np.sqrt(np.mean((fit - ref) ** 2))) * _MM
        ax.set_title(f"{axis} displacement of A13: RMS difference {rms_mm:.3g} mm", fontsize=10)
        ax.set_ylabel(f"{axis} displacement [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    _time_labels(axes)
    return fig


# -- the table ----------------------------------------------------------------------------
TABLE_COLUMNS = (
    "configuration",
    "max \\|X\\| [mm]",
    "max \\|Y\\| [mm]",
    "max \\|Z\\| [mm]",
    "Y period [s]",
    "Z period [s]",
    "Z attenuation time [s]",
    "Z damping ratio",
    "first matched mode [Hz]",
)
NOT_SETTLED = "not settled"
NOT_AVAILABLE = "n/a"


def _fmt(value, digits: int) -> str:
    if value is None or not np.isfinite(value):
        return NOT_AVAILABLE
    return f"{float(value):.{digits}f}"


def _first_matched(metrics: Mapping) -> tuple[float | None, int | None]:
    """Lowest natural frequency [Hz] matched by the Y or Z response, and its mode index."""
    found = [(float(m.matched_mode_frequency_hz), m.matched_mode) for m in (metrics.get("y"), metrics.get("z"))
             if m is not None and m.matched_mode_frequency_hz is not None and np.isfinite(m.matched_mode_frequency_hz)]
    return min(found, key=lambda f: f[0]) if found else (None, None)


def _threshold_text(metric) -> str:
    if metric.threshold_kind == "relative" and metric.threshold_ratio is not None:
        return f"{metric.threshold_ratio * 100:g} % of the maximum amplitude in the window"
    return f"{metric.threshold_m * _MM:.4g} mm (absolute)"


def metrics_table_markdown(results) -> str:
    """Table-6-style Markdown table of residual-vibration metrics, one row per configuration.

    Columns: max |X|, max |Y| and max |Z| [mm] (largest displacement after the load), dominant Y and
    Z periods [s] (FFT peak), Z attenuation time [s] (from the end of the load until |Z|
    stays within the threshold for the rest of the record, which runs at least two
    dominant periods past it: :func:`fem.settling_time`; "not settled" otherwise, with the
    record's length and its residual amplitude in the note under the table), Z damping
    ratio (from the logarithmic decrement) and the first matched mode [Hz]: the lowest
    natural frequency matched by the Y or Z response's dominant frequency, with its mode
    number (1-based). Lines after the table state the settling rule (with the record
    and residual of every row that has not settled) and, last, the attenuation threshold.

    Args:
        results: :class:`cmrobot.dynamics.vibration.VibrationResult` objects: a sequence (rows
            labelled by ``config``) or a mapping label -> result.

    Returns:
        The Markdown text (the pipes of "max |Y|" are escaped as ``\\|``).
    """
    items = _labelled(results)
    lines = ["| " + " | ".join(TABLE_COLUMNS) + " |", "|" + "|".join([":---"] + ["---:"] * (len(TABLE_COLUMNS) - 1)) + "|"]
    for label, result in items:
        mx, my, mz = result.metrics["x"], result.metrics["y"], result.metrics["z"]
        attenuation = _fmt(mz.attenuation_time_s, 3) if mz.settled else NOT_SETTLED
        freq, mode = _first_matched(result.metrics)
        matched = NOT_AVAILABLE if freq is None else f"{freq:.2f}" + (f" (mode {mode + 1})" if mode is not None else "")
        cells = [label, _fmt(mx.max_amplitude_m * _MM, 3), _fmt(my.max_amplitude_m * _MM, 3), _fmt(mz.max_amplitude_m * _MM, 3),
                 _fmt(my.dominant_period_s, 3),
                 _fmt(mz.dominant_period_s, 3), attenuation, _fmt(mz.damping_ratio, 4), matched]
        lines.append("| " + " | ".join(cells) + " |")
    texts = {_threshold_text(r.metrics["z"]) for _, r in items}
    starts = sorted({float(r.metrics["z"].window_start_s) for _, r in items})
    window = f"after the load ends (t = {', '.join(f'{s:g}' for s in starts)} s)"
    if len(texts) == 1:
        threshold = f"Attenuation threshold: {texts.pop()}, measured {window}."
    else:
        threshold = "Attenuation threshold (per configuration): " + "; ".join(
            f"{label}: {_threshold_text(r.metrics['z'])}" for label, r in items) + f"; measured {window}."
    periods = {float(r.metrics["z"].min_periods_after) for _, r in items}
    rule = (f"Settled: |Z| stays within the threshold for the rest of the record, which runs at least "
            f"{'/'.join(f'{p:g}' for p in sorted(periods))} dominant periods past that time.")
    unsettled = [f"{label} ({r.t_end_s:g} s record, residual {r.metrics['z'].residual_amplitude_m * _MM:.3g} mm over its last period)"
                 for label, r in items if not r.metrics["z"].settled]
    if unsettled:
        rule += " Not settled within the record: " + "; ".join(unsettled) + "."
    return "\n".join(lines) + "\n\n" + rule + "\n\n" + threshold + "\n"
