"""Figures and tables of the residual vibration of the end point A13 (the paper's Section VI).

* :func:`plot_responses`: displacement of A13 [mm] along world axes (Y and Z by default)
  against time [s], several configurations overlaid (the paper's Figures 18-19): the load
  and the first periods in detail, the whole record as envelopes with the settling marked.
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


#: Dominant periods shown in the detail panels (after the load) when ``detail_s`` is not given.
DETAIL_PERIODS = 4
_LOAD_COLOR = "#f2c14e"


def _detail_end_s(items, load_end_s: float) -> float:
    """End [s] of the detail window: :data:`DETAIL_PERIODS` of the slowest response after the load."""
    periods = [float(m.dominant_period_s) for _, r in items for m in (getattr(r, "metrics", None) or {}).values()
               if np.isfinite(getattr(m, "dominant_period_s", np.nan)) and m.dominant_period_s > 0]
    t_max = max(float(np.asarray(r.t_s, float)[-1]) for _, r in items)
    start = load_end_s if np.isfinite(load_end_s) else 0.0
    span = DETAIL_PERIODS * max(periods) if periods else 0.15 * t_max
    return float(min(t_max, start + span))


def _envelope(t_s: np.ndarray, x: np.ndarray, bin_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Peak |x| in consecutive bins of ``bin_s`` [s]: (bin centres [s], peaks)."""
    edges = np.arange(t_s[0], t_s[-1] + bin_s, bin_s)
    index = np.clip(np.searchsorted(edges, t_s, side="right") - 1, 0, len(edges) - 1)
    peaks = np.zeros(len(edges))
    np.maximum.at(peaks, index, np.abs(x))
    used = np.bincount(index, minlength=len(edges)) > 0
    return (edges + 0.5 * bin_s)[used], peaks[used]


def _settle_time_s(result, axis: str) -> float | None:
    """Absolute time [s] the ``axis`` response settles at (window start + attenuation time), or None."""
    metric = (getattr(result, "metrics", None) or {}).get(axis)
    if metric is None or not getattr(metric, "settled", False):
        return None
    t = float(metric.window_start_s) + float(metric.attenuation_time_s)
    return t if np.isfinite(t) else None


def _load_text(exc) -> str:
    if exc is None:
        return "load"
    text = f"load {exc.force_n:g} N"
    if getattr(exc, "kind", "") in ("rectangular", "half-sine"):
        text += f", {exc.duration_s * 1e3:g} ms"
    return text


def plot_responses(results, axes=None, *, title: bool = True, directions: tuple[str, ...] = ("y", "z"),
                   detail_s: float | None = None, envelope: bool = True):
    """Displacement of the end point A13 [mm] along world axes against time [s], configurations overlaid.

    A record of several seconds at ~10-20 Hz is a solid band of ink when drawn whole, so
    each direction gets a *detail* panel (the load and the first :data:`DETAIL_PERIODS`
    dominant periods after it, or ``detail_s``), where the oscillations can be followed,
    and beside it a panel of the *whole record* as the envelope of each response (peak |x|
    per dominant period) with the time it settles marked. The load is a shaded span
    (its force and duration written beside it) ending at a vertical line.

    Args:
        results: :class:`cmrobot.dynamics.vibration.VibrationResult` objects: a sequence (labelled
            by their ``config``) or a mapping label -> result.
        axes: One matplotlib axes per direction (the detail panels only), or two per direction
            (the detail panels, then the envelope panels); a new figure when omitted.
        title: Title each panel and the figure.
        directions: The world axes drawn, one panel each (``"x"``, ``"y"``, ``"z"``; default Y and Z).
        detail_s: End of the detail window [s] (default: see above; never beyond the record).
        envelope: Draw the whole-record envelope panels (a new figure only, or four axes given).

    Returns:
        The ``matplotlib.figure.Figure``; ``fig.axes`` starts with the detail panels in
        ``directions`` order. Each response is a line labelled by its configuration
        (``y_m * 1000``, ``z_m * 1000``, ... against the whole ``t_s``: the detail panel's x
        limits show the window); a vertical line labelled :data:`LOAD_END_LABEL` marks each
        distinct end of the load, the shaded load span has ``gid`` ``"load"``; the envelope
        lines have ``gid`` ``"envelope:<label>"``, the settling marks ``"settled:<label>"``.
    """
    import matplotlib.pyplot as plt

    items = _labelled(results)
    directions = tuple(directions)
    if not directions or not set(directions) <= {"x", "y", "z"}:
        raise InputError(f"directions {directions!r} must be a non-empty choice of 'x', 'y', 'z'")
    fig, detail, whole = _response_axes(axes, directions, envelope)
    cycle = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
    colors = {label: CONFIG_COLORS.get(label, cycle[k % len(cycle)]) for k, (label, _) in enumerate(items)}
    ends = sorted({round(t, 12) for t in (_load_end_s(r) for _, r in items) if np.isfinite(t)})
    exc = getattr(items[0][1], "excitation", None)
    t0 = min(float(np.asarray(r.t_s, float)[0]) for _, r in items)
    t_end = _detail_end_s(items, ends[-1] if ends else float("nan")) if detail_s is None else float(detail_s)
    if not np.isfinite(t_end) or t_end <= t0:
        raise InputError(f"detail_s = {detail_s!r} [s] must be a finite time after the record's start ({t0:g} s)")
    for ax, axis in zip(detail, directions):
        _draw_detail(ax, axis, items, colors, ends, exc, t0, t_end, title)
    _time_labels(detail)
    if whole:
        _draw_envelopes(whole, items, directions, colors, ends, t0, t_end, title)
    if title and exc is not None:
        what = f"{exc.kind} {exc.force_n:g} N along {exc.direction}"
        if exc.kind in ("rectangular", "half-sine"):
            what += f", {exc.duration_s * 1e3:g} ms"
        y = 1.0 - 0.5 * _RESPONSE_MARGINS_IN["suptitle"] / fig.get_size_inches()[1] if fig.get_layout_engine() is None else None
        fig.suptitle(f"Response of A13 to a {what}", fontsize=11, **({} if y is None else {"y": y, "va": "center"}))
    return fig


def _response_axes(axes, directions: tuple[str, ...], envelope: bool):
    """``(fig, detail axes, envelope axes)`` of :func:`plot_responses`: a new figure, or the axes given (checked)."""
    import matplotlib.pyplot as plt

    n = len(directions)
    if axes is None:  # fixed margins: laid out once, not measured again at each save
        fig = plt.figure(figsize=(12, 3.4 * n))
        grid = fig.add_gridspec(n, 2 if envelope else 1, width_ratios=[1.7, 1.0] if envelope else [1.0],
                                **_response_margins(fig, n, 2 if envelope else 1))
        detail = [fig.add_subplot(grid[0, 0])]
        detail += [fig.add_subplot(grid[k, 0], sharex=detail[0]) for k in range(1, n)]
        whole = []
        if envelope:
            whole = [fig.add_subplot(grid[0, 1])]
            whole += [fig.add_subplot(grid[k, 1], sharex=whole[0]) for k in range(1, n)]
        return fig, detail, whole
    axes = list(np.ravel(np.asarray(axes, dtype=object)))
    if len(axes) not in (n, 2 * n):
        raise InputError(f"plot_responses needs {n} axes ({', '.join(d.upper() for d in directions)}) "
                         f"or {2 * n} (with the whole-record envelopes), got {len(axes)}")
    return axes[0].figure, axes[:n], axes[n:]


#: Margins of :func:`plot_responses`' own figure [in]: left of a panel (its tick labels and
#: label), below a row (time tick labels; the last row also the time label), above a row
#: (its panels' titles), the figure's title, and the right edge.
_RESPONSE_MARGINS_IN = {"left": 0.8, "bottom": 0.32, "last_bottom": 0.55, "top": 0.32, "suptitle": 0.4, "right": 0.15}


def _response_margins(fig, rows: int, cols: int) -> dict:
    """``add_gridspec`` margins of ``rows x cols`` response panels on :data:`_RESPONSE_MARGINS_IN`."""
    m = _RESPONSE_MARGINS_IN
    width_in, height_in = fig.get_size_inches()
    panel_w = (width_in - m["right"] - cols * m["left"]) / cols
    panel_h = (height_in - m["suptitle"] - m["last_bottom"] - rows * m["top"] - (rows - 1) * m["bottom"]) / rows
    return {"left": m["left"] / width_in, "right": 1.0 - m["right"] / width_in, "bottom": m["last_bottom"] / height_in,
            "top": 1.0 - (m["suptitle"] + m["top"]) / height_in, "wspace": m["left"] / panel_w,
            "hspace": (m["top"] + m["bottom"]) / panel_h}


def _draw_detail(ax, axis: str, items, colors: dict, ends: list, exc, t0: float, t_end: float, title: bool) -> None:
    """One detail panel of :func:`plot_responses`: the responses along ``axis`` [mm], the load span and its end, the legend."""
    from matplotlib.patches import Patch

    for label, result in items:
        values = np.asarray(getattr(result, f"{axis}_m"), float) * _MM
        ax.plot(np.asarray(result.t_s, float), values, color=colors[label], linewidth=1.3, label=label)
    if ends:
        ax.axvspan(t0, ends[-1], color=_LOAD_COLOR, alpha=0.55, lw=0, zorder=0.5, gid="load")
    for k, t_load in enumerate(ends):
        ax.axvline(t_load, color="0.25", linestyle="--", linewidth=1.1, label=LOAD_END_LABEL if k == 0 else "_nolegend_")
    if ends:
        ax.annotate(_load_text(exc), xy=(ends[-1], 0.97), xycoords=("data", "axes fraction"), xytext=(4, 0),
                    textcoords="offset points", ha="left", va="top", fontsize=9, color="0.2")
    ax.axhline(0.0, color="0.7", linewidth=0.6, zorder=0)
    ax.set_xlim(t0, t_end)
    ax.set_ylabel(f"{axis.upper()} displacement [mm]")
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if ends:  # the legend's load entry shows the shaded span and its end line
        handles = [(Patch(color=_LOAD_COLOR, alpha=0.55), h) if lab == LOAD_END_LABEL else h for h, lab in zip(handles, labels)]
    # in a row above the traces (head-room made for it), where it hides none of them
    low, high = ax.get_ylim()
    ax.set_ylim(low, high + 0.3 * (high - low))
    ax.legend(handles, labels, fontsize=9, loc="upper center", ncol=len(labels), frameon=False, columnspacing=1.2)
    if title:
        ax.set_title(f"{axis.upper()} displacement of the end point A13: the first {t_end - t0:.2g} s", fontsize=10)


def _draw_envelopes(axes, items, directions, colors, ends, t0: float, t_detail_end: float, title: bool) -> None:
    """Whole-record panels: each response's peak |x| per dominant period, its settling time marked."""
    periods = [float(m.dominant_period_s) for _, r in items for m in (getattr(r, "metrics", None) or {}).values()
               if np.isfinite(getattr(m, "dominant_period_s", np.nan)) and m.dominant_period_s > 0]
    t_max = max(float(np.asarray(r.t_s, float)[-1]) for _, r in items)
    bin_s = max(periods) if periods else (t_max - t0) / 100.0
    for ax, axis in zip(axes, directions):
        ax.axvspan(t0, t_detail_end, color="0.85", alpha=0.6, lw=0, zorder=0, label="detail window (left)")
        for label, result in items:
            t = np.asarray(result.t_s, float)
            centres, peaks = _envelope(t, np.asarray(getattr(result, f"{axis}_m"), float) * _MM, bin_s)
            ax.plot(centres, peaks, color=colors[label], linewidth=1.5, label=label, gid=f"envelope:{label}")
            settle = _settle_time_s(result, axis)
            if settle is not None:
                level = float(np.interp(settle, centres, peaks))
                ax.plot([settle], [level], ls="none", marker="o", ms=7, mfc="white", mec=colors[label], mew=1.8,
                        zorder=5, gid=f"settled:{label}", label="_nolegend_")
        ax.set_xlim(t0, t_max)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(f"peak |{axis.upper()}| per {bin_s:.2g} s [mm]")
        ax.grid(True, alpha=0.3)
        if title:
            ax.set_title(f"whole record ({t_max - t0:.3g} s): envelope, o = settled", fontsize=10)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(fontsize=9, loc="upper right")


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
