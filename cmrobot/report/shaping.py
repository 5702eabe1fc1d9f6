"""The shaper comparison report: markdown, self-contained HTML (figures embedded), JSON and CSV,
all rendered from the same :class:`~cmrobot.shaping.comparison.ConfigComparison` objects and
their :class:`~cmrobot.shaping.comparison.ScheduleCheck`."""

from __future__ import annotations

import json
import math

import numpy as np

from cmrobot.report.markdown_page import markdown_page
from cmrobot.shaping.comparison import STRATEGIES, workspace_residual

__all__ = ["LEGS_CSV_HEADER", "SHAPING_FIGURES", "legs_csv_rows", "shaping_document", "shaping_figures_png", "shaping_html",
           "shaping_json", "shaping_markdown"]

#: Figure file -> caption.
SHAPING_FIGURES = {
    "sensitivity.png": "V [% of unshaped] of the fixed ZV/ZVD, the robust and a scheduled ZV against the mode's frequency; "
                       "shaded: the first in-plane frequency over the workspace, empty (light) and loaded (dark).",
    "fixed_residual_map.png": "The residual V the fixed ZV (tuned empty at the pattern's centre, red cross) leaves on the "
                              "first in-plane mode over the workspace, empty and loaded.",
    "cycles_per_hour.png": "Cycles per hour with the settle waits, every strategy, A-D.",
}
#: Columns of legs.csv.
LEGS_CSV_HEADER = ("config", "strategy", "leg", "row", "column", "layer", "payload_kg", "delay_s", "peak_residual_m", "settle_s",
                   "first_in_plane_hz", "shaper")


def shaping_figures_png(comparisons: dict) -> dict[str, bytes]:
    """The report's figures as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")

    from cmrobot.viz import plot_fixed_residual_map, plot_shaper_sensitivity_hz, plot_shaping_rates, png_bytes

    figures = {"sensitivity.png": plot_shaper_sensitivity_hz(comparisons),
               "fixed_residual_map.png": plot_fixed_residual_map(comparisons),
               "cycles_per_hour.png": plot_shaping_rates(comparisons)}
    return png_bytes(figures, dpi=100)


def _check_dict(check) -> dict:
    return {"kind": check.kind, "fine_grid": check.fine_grid, "payloads_kg": check.payloads_kg.tolist(),
            "worst_v": check.worst, "worst_v_per_payload": check.residual.reshape(check.residual.shape[0], -1).max(axis=1).tolist(),
            "max_delay_over_period": float(check.delay_ratio.max())}


def _fixed_dict(comp) -> dict:
    v = workspace_residual(comp)
    return {"shaper": comp.fixed, "v_min_per_payload": v.reshape(v.shape[0], -1).min(axis=1).tolist(),
            "v_max_per_payload": v.reshape(v.shape[0], -1).max(axis=1).tolist(),
            "payloads_kg": comp.mode_map.payloads_kg.tolist()}


def shaping_document(comparisons: dict, checks: dict, pattern) -> dict:
    """``report.json``: kind ``"shaping"``, the pattern, and per configuration every
    strategy's figures, the fixed shaper's residual over the workspace, the robust shaper and
    the scheduled shaper's check (SI units)."""
    return {"kind": "shaping", "pattern": pattern.to_dict(), "strategies": dict(STRATEGIES),
            "configs": {c: {"payload_kg": comp.payload_kg, "settings": comp.settings,
                            "strategies": {s: comp.summary(s) for s in comp.box_time_s},
                            "fixed": _fixed_dict(comp), "robust": comp.robust,
                            "schedule_check": _check_dict(checks[c]) if c in checks else None}
                        for c, comp in comparisons.items()}}


def legs_csv_rows(comparisons: dict):
    """Rows of legs.csv: every strategy on every evaluated leg."""
    for c, comp in comparisons.items():
        for r in comp.legs:
            box = r.box if r.box is not None else ("", "", "")
            yield (c, r.strategy, r.leg, *box, r.payload_kg, r.delay_s, r.peak_residual_m, r.settle_s, r.first_hz, r.shaper["kind"])


def _mm(x: float) -> str:
    return f"{1e3 * x:.3f}"


def shaping_markdown(comparisons: dict, checks: dict, pattern) -> str:
    """``report.md``."""
    first = next(iter(comparisons.values()))
    s = first.settings
    lines = ["# Input shaping on the pallet cycle", "",
             f"Pattern **{pattern.name}**: {pattern.n_boxes} boxes; loaded legs carry {first.payload_kg:g} kg, mode maps at "
             f"{', '.join(f'{m:g}' for m in s['payloads_kg'])} kg ({s['grid']} x {s['grid']} host-angle grid, cached). "
             f"Evaluated: the lower leg (loaded, before the release) of boxes {s['boxes_evaluated']} and the approach leg "
             f"(empty, to the pick); {s['rate_hz']:g} Hz, {s['n_modes']} modes, tolerance +-{1e3 * s['tolerance_m']:g} mm. "
             f"Shapers cancel the {' and '.join(m.replace('_', '-') for m in s['modes'])} mode(s); every leg of a box is "
             "shaped, so each pays its delay. Peak residual and settling are the flexible response's (fem.settling_time's rule on the envelope of A13's deflection after the leg).", ""]
    for c, comp in comparisons.items():
        lines += [f"## Configuration {c}", "",
                  "| strategy | loaded peak residual [mm] | loaded settling mean / max [s] | empty peak [mm] | empty settling [s] | "
                  "delay, lower leg [s] | delay per box [s] | s per box | cycles/h |", "|---|---|---|---|---|---|---|---|---|"]
        for strategy in comp.box_time_s:
            d = comp.summary(strategy)
            lines.append(f"| {d['label']} | {_mm(d['loaded_peak_residual_m'])} | {d['loaded_mean_settle_s']:.3f} / "
                         f"{d['loaded_max_settle_s']:.3f} | {_mm(d['empty_peak_residual_m'])} | {d['empty_settle_s']:.3f} | "
                         f"{d['lower_delay_s']:.3f} | {d['delay_per_box_s']:.3f} | {d['box_time_s']:.3f} | {d['cycles_per_hour']:.0f} |")
        fixed = _fixed_dict(comp)
        lines += ["", f"Fixed ZV tuned empty at the pattern's centre: {comp.fixed['frequency_hz']:.3f} Hz. Over the workspace "
                  "it leaves " + "; ".join(f"{lo * 100:.1f}-{hi * 100:.1f} % of the unshaped residual at {m:g} kg"
                                           for m, lo, hi in zip(fixed["payloads_kg"], fixed["v_min_per_payload"],
                                                                fixed["v_max_per_payload"])) + " (the payload change).",
                  f"Robust minimax ({len(comp.robust['times_s'])} impulses, {comp.robust['duration_s']:.4f} s) at the "
                  f"pattern's poses x payloads ({comp.robust['frequency_range_hz'][0]:.3f}-"
                  f"{comp.robust['frequency_range_hz'][1]:.3f} Hz): worst V {100 * comp.robust['worst_v']:.2f} % at those "
                  f"points; between them, where it is not designed for (e.g. an intermediate payload), up to "
                  f"{100 * comp.robust['worst_v_between']:.2f} % (at {comp.robust['worst_v_between_hz']:.2f} Hz)."]
        unshaped, sched = comp.summary("unshaped"), comp.summary("scheduled_zv") if "scheduled_zv" in comp.box_time_s else None
        if sched is not None:
            lines.append(f"Scheduled ZV saves {unshaped['loaded_mean_settle_s'] - sched['loaded_mean_settle_s']:.3f} s of settling "
                         "per loaded move against unshaped.")
        if c in checks:
            chk = _check_dict(checks[c])
            lines.append(f"Scheduled {chk['kind'].upper()} checked on the {chk['fine_grid']} x {chk['fine_grid']} grid (the map's "
                         f"nodes and midpoints) x {', '.join(f'{m:g}' for m in chk['payloads_kg'])} kg: worst V "
                         f"{100 * chk['worst_v']:.3f} % of the unshaped residual (bar 5 %), delay at most "
                         f"{chk['max_delay_over_period']:.3f} of the true damped period (bar 1).")
        lines.append("")
    lines += ["## Figures", ""] + [f"![{cap}](figures/{name})" for name, cap in SHAPING_FIGURES.items()]
    return "\n".join(lines) + "\n"


def shaping_html(comparisons: dict, checks: dict, pattern, figures: dict[str, bytes]) -> str:
    """``report.html``: the markdown's content, self-contained (figures embedded as base64 PNG)."""
    return markdown_page("cmrobot input shaping", shaping_markdown(comparisons, checks, pattern),
                         [(caption, figures[name]) for name, caption in SHAPING_FIGURES.items() if name in figures])


def shaping_json(comparisons: dict, checks: dict, pattern) -> str:
    """``report.json`` as text (NaN refused)."""
    doc = shaping_document(comparisons, checks, pattern)
    return json.dumps(doc, indent=2, allow_nan=False, default=_plain) + "\n"


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"{type(value).__name__} is not JSON")
