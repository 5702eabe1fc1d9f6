"""The pallet-cycle report: markdown, self-contained HTML (figures embedded), JSON and CSV,
all rendered from the same :class:`~cmrobot.motion.cycle.CycleResult` objects."""

from __future__ import annotations

import json
import math

from cmrobot.documents import cycle_document
from cmrobot.report.markdown_page import markdown_page

__all__ = ["CYCLE_FIGURES", "cycle_document", "cycle_figures_png", "cycle_html", "cycle_json", "cycle_markdown", "moves_csv_rows", "MOVES_CSV_HEADER"]

#: Figure file -> caption.
CYCLE_FIGURES = {
    "cycles_per_hour.png": "Cycles (boxes) per hour of each configuration, with the settle waits and releasing at once.",
    "place_residuals.png": "A13's residual |deflection| after each place (the lower leg), with the tolerance band.",
}
#: Columns of moves.csv.
MOVES_CSV_HEADER = ("config", "row", "column", "layer", "leg", "planner", "loaded", "start_s", "duration_s",
                    "peak_residual_m", "settle_s")


def _profile_name(config: str) -> str:
    return f"profiles_{config}.png"


def cycle_figures_png(cycles: dict) -> dict[str, bytes]:
    """The report's figures as PNG bytes: the rates, the place residuals, one profile per configuration."""
    import matplotlib

    matplotlib.use("Agg")

    from cmrobot.viz import plot_cycle_profiles, plot_cycle_rates, plot_place_residuals, png_bytes

    figures = {"cycles_per_hour.png": plot_cycle_rates(cycles), "place_residuals.png": plot_place_residuals(cycles)}
    for config, cycle in cycles.items():
        figures[_profile_name(config)] = plot_cycle_profiles(cycle)
    return png_bytes(figures, dpi=100)


def _mm(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{1e3 * x:.3f}"


def _s(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.3f}"


def _leg_rows(cycle) -> list[tuple]:
    """Per leg: planner, loaded, mean/max time, max peak residual, max settling over the boxes."""
    rows = []
    for name in dict.fromkeys(m.leg for m in cycle.moves):
        moves = [m for m in cycle.moves if m.leg == name]
        times = [m.duration_s for m in moves]
        peaks = [m.peak_residual_m for m in moves if math.isfinite(m.peak_residual_m)]
        settles = [m.settle_s for m in moves if math.isfinite(m.settle_s)]
        rows.append((name, moves[0].planner, "yes" if moves[0].loaded else "no", sum(times) / len(times), max(times),
                     max(peaks) if peaks else float("nan"), max(settles) if settles else float("nan")))
    return rows


def cycle_markdown(cycles: dict) -> str:
    """``report.md``: the summary table of A-D, per-leg figures and motor loads of each."""
    first = next(iter(cycles.values()))
    p = first.pattern
    lines = ["# Pallet cycle", "",
             f"Pattern **{p.name}** ({p.source or 'built in Python'}): {p.rows} rows x {p.columns} columns x {p.layers} layers "
             f"= {p.n_boxes} boxes of {p.box_m.tolist()} m, {first.payload_kg:g} kg each; approach height "
             f"{p.approach_height_m:g} m, grip dwell {p.grip_dwell_s:g} s, release dwell {p.release_dwell_s:g} s; the gripper "
             f"releases once A13 is within +-{1e3 * first.tolerance_m:g} mm (the settle wait).", "",
             "Each box: grip dwell, lift (straight line, toppra), travel (Ruckig point to point), lower (straight line), "
             "settle wait + release dwell, retreat (straight line), return (Ruckig), approach (straight line); the box is "
             "carried from lift to lower.", "",
             "## Summary", "",
             "| config | cycles/h (with waits) | cycles/h (no waits) | s per box | mean wait [s] | max wait [s] | motors within ratings |",
             "|---|---|---|---|---|---|---|"]
    for c, r in cycles.items():
        lines.append(f"| {c} | {r.cycles_per_hour:.0f} | {r.cycles_per_hour_without_waits:.0f} | {r.box_time_s.mean():.3f} | "
                     f"{r.wait_s.mean():.3f} | {r.wait_s.max():.3f} | {'yes' if r.within_ratings else '**NO**'} |")
    for c, r in cycles.items():
        lines += ["", f"## Configuration {c}", "",
                  f"Pallet time {r.cycle_time_s:.2f} s ({r.cycle_time_without_waits_s:.2f} s without the waits).", "",
                  "| leg | planner | box | mean time [s] | max time [s] | max peak residual [mm] | max settling [s] |",
                  "|---|---|---|---|---|---|---|"]
        lines += [f"| {n} | {pl} | {ld} | {mt:.3f} | {xt:.3f} | {_mm(pk)} | {_s(st)} |" for n, pl, ld, mt, xt, pk, st in _leg_rows(r)]
        lines += ["", "| motor | shaft peak [N m] | peak rating [N m] | shaft RMS [N m] | rated [N m] | peak speed [rad/s] | "
                  "max speed [rad/s] | within ratings |", "|---|---|---|---|---|---|---|---|"]
        for name, m in r.motors.items():
            lines.append(f"| {name} | {m['shaft_peak_torque_nm']:.3f} | {m['peak_torque_nm']:g} | {m['shaft_rms_torque_nm']:.3f} | "
                         f"{m['rated_torque_nm']:g} | {m['shaft_peak_speed_rad_s']:.1f} | {m['max_speed_rad_s']:g} | "
                         f"{'yes' if m['within_ratings'] else '**NO**'} |")
        if not r.within_ratings:
            lines += ["", f"**Configuration {c} exceeds a motor rating on this pattern** (see the table)."]
    lines += ["", "Motor loads are over the whole pallet, dwells and waits held at the pose (shaft side, with the rotors' "
              "inertia; RMS against the rated torque). Files: moves.csv (every leg of every box), report.json, figures/.", ""]
    lines += ["## Figures", ""] + [f"![{cap}](figures/{name})" for name, cap in _captions(cycles).items()]
    return "\n".join(lines) + "\n"


def _captions(cycles: dict) -> dict[str, str]:
    caps = dict(CYCLE_FIGURES)
    for c in cycles:
        caps[_profile_name(c)] = (f"{c}: motor angles, joint speeds and torques of the slowest box with the speed limits, "
                                  "peak and rated torques (joint side).")
    return caps


def cycle_html(cycles: dict, figures: dict[str, bytes]) -> str:
    """``report.html``: the markdown's content, self-contained (figures embedded as base64 PNG)."""
    return markdown_page("cmrobot pallet cycle", cycle_markdown(cycles),
                         [(caption, figures[name]) for name, caption in _captions(cycles).items()])


def cycle_json(cycles: dict) -> str:
    """``report.json``: :func:`cycle_document` as JSON text."""
    return json.dumps(cycle_document(cycles), indent=1, allow_nan=False) + "\n"


def moves_csv_rows(cycles: dict) -> list[tuple]:
    """Rows of moves.csv (:data:`MOVES_CSV_HEADER`; NaN written as empty)."""
    rows = []
    for c, r in cycles.items():
        for m in r.moves:
            rows.append((c, *m.box, m.leg, m.planner, int(m.loaded), m.start_s, m.duration_s,
                         m.peak_residual_m if math.isfinite(m.peak_residual_m) else "",
                         m.settle_s if math.isfinite(m.settle_s) else ""))
    return rows
