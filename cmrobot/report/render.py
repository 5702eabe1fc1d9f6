"""A :class:`~cmrobot.report.reproduction.Reproduction` as ``report.md`` and ``report.html``.

Both are rendered from the same rows; the HTML embeds its figures (base64 PNG), so it is
one self-contained file; the Markdown links the PNG files written beside it.
"""

from __future__ import annotations

import base64
import html
import json
import math

import numpy as np

from cmrobot.report.reproduction import VERDICTS, Reproduction, TargetRow

__all__ = ["FIGURES", "figures_png", "report_html", "report_json", "report_markdown"]

#: File name -> caption of each figure.
FIGURES = {
    "inertia_overview.png": "Figures 8-11: Jx and Jz of A-D over the workspace (host-angle grid: the same poses)",
    "inertia_A.png": "Figure 8: configuration A", "inertia_B.png": "Figure 9: configuration B",
    "inertia_C.png": "Figure 10: configuration C", "inertia_D.png": "Figure 11: configuration D",
    "table5.png": "Table 5: mean, max and min of Jx and Jz, change relative to A",
    "residual_vibration.png": "Figures 13-19: residual vibration of A13 after the -50 N pulse, A-D",
}

_GROUP_TITLES = {
    "inertia_range": "Moment of inertia ranges (Figures 8-11)",
    "inertia_change": "D relative to A (Table 5)",
    "residual_vibration": "Residual vibration of D (Table 6)",
    "frequency_ratio": "First natural frequency, D relative to A (companion study)",
    "section_factor": "Section factors fitted by the paper (reference only)",
}


def figures_png(rep: Reproduction) -> dict[str, bytes]:
    """The report's figures as PNG bytes, keyed by the file names of :data:`FIGURES`."""
    import matplotlib

    matplotlib.use("Agg")

    from cmrobot.viz import (
        plot_comparison,
        plot_inertia_map,
        plot_inertia_overview,
        plot_responses,
        png_bytes,
    )

    figures = {"inertia_overview.png": plot_inertia_overview(rep.maps)}
    for config, imap in rep.maps.items():
        figures[f"inertia_{config}.png"] = plot_inertia_map(imap)
    figures["table5.png"] = plot_comparison(rep.comparison.to_dict())
    figures["residual_vibration.png"] = plot_responses(rep.vibration)
    return png_bytes(figures, dpi=110)


def _number(value: float, unit: str) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    digits = 2 if unit in ("kg m^2", "%") else 3
    return f"{value:.{digits}f}"


def _band(row: TargetRow) -> str:
    t = row.target
    if t.band is None:
        return "—"
    return f"± {t.half_width:.3g} {t.unit}" + (f" ({100 * t.band.size:g} %)" if t.band.kind == "relative" else "")


def _cells(row: TargetRow) -> list[str]:
    t = row.target
    scaled = "" if not math.isfinite(row.scaled) else f" ({row.scaled:+.2f} of the band)"
    return [t.name, f"{_number(t.value, t.unit)} {t.unit}", f"{_number(row.model, t.unit)} {t.unit}",
            f"{_number(row.deviation, t.unit)}{scaled}", _band(row), row.verdict, t.citation.where, row.note]


_HEADER = ["target", "published", "ours", "deviation", "band", "verdict", "source", "how ours is computed"]


def _summary(rep: Reproduction) -> list[str]:
    counts = rep.counts()
    judged = counts[VERDICTS[0]] + counts[VERDICTS[1]]
    return [f"{counts[VERDICTS[0]]} of {judged} judged targets in band; {counts[VERDICTS[1]]} outside; "
            f"{counts[VERDICTS[2]]} left out because the paper contradicts itself; {counts[VERDICTS[3]]} out of reach "
            f"of this layout; {counts[VERDICTS[4]]} reference values. {sum(c.holds for c in rep.claims)} of "
            f"{len(rep.claims)} qualitative claims hold."]


_EXPLAIN_TABLE6 = (
    "The paper's amplitudes come from its own fitted section factors (fIy 0.009, fIz 0.008, fA 2.2, fJ 0.017) on its "
    "lost geometry and an unpublished pulse duration; the shipped model carries no factor (its joint compliance is "
    "the motor + reducer springs) and a 10 ms pulse, so its amplitudes are not expected to match before calibration "
    "(`cmrobot calibrate`): the residual-vibration rows judge the uncalibrated model.")


def _calibration_lines(rep: Reproduction) -> list[str]:
    """The paper's procedure (D calibrated to Table 6, applied to A-D) as Markdown lines."""
    c = rep.calibration
    if c is None:
        return []
    y, z, u = c.targets_mm
    verdict = "a poor fit (a target missed by more than the allowed miss)" if c.poor_fit else "meets both targets"
    lines = [f"The paper's procedure on this model: D's {c.parameter} calibrated to Table 6's experiment (max |Y| {y} mm, "
             f"max |Z| {z} mm, ± {u} mm assumed: the paper gives no uncertainty): {c.parameter} = {c.value:.4g}, D then "
             f"gives {c.achieved_mm[0]:.3f} / {c.achieved_mm[1]:.3f} mm (misses {c.misses[0]:+.2f} / {c.misses[1]:+.2f} "
             f"uncertainties): {verdict}. One parameter moves both amplitudes together, so it can meet both only where the "
             f"model's Y/Z ratio at this pose (here {c.achieved_mm[0] / c.achieved_mm[1]:.3f} once fitted) comes near the experiment's "
             f"({y / z:.3f}); the ratio is set mostly by the pose (`examples/calibrate_table6.py` measures it and tries the "
             "other candidates)" + (f"; undetermined: {', '.join(c.undetermined)}" if c.undetermined else "")
             + ". Applied to every configuration:", "",
             "| config | max \\|Z\\| [mm] | Z period [s] | Z attenuation [s] |", "|---|---:|---:|---:|"]
    lines += [f"| {k} | {v[0]:.3f} | {v[1]:.3f} | {_number(v[2], 's')} |" for k, v in c.applied.items()]
    return lines


def _records(settings: dict) -> str:
    """The simulated record(s): "6 s", or "6 s (A 9 s, B 6 s, ...)" when some were extended until they settled."""
    first = f"{settings['vibration_window_s']:g} s"
    records = settings.get("vibration_record_s") or {}
    if all(r == settings["vibration_window_s"] for r in records.values()):
        return first
    return first + " (extended until settled: " + ", ".join(f"{c} {r:.3g} s" for c, r in records.items()) + ")"


def report_markdown(rep: Reproduction) -> str:
    """``report.md`` (figures as links to the PNG files beside it)."""
    s = rep.settings
    lines = ["# cmrobot reproduces the paper", "",
             f"Generated by `cmrobot reproduce` in {rep.elapsed_s:.0f} s: parameters {s['params']}; inertia on a "
             f"{s['grid']['points_per_axis']} x {s['grid']['points_per_axis']} host-angle grid ({s['grid']['note']}); "
             f"residual vibration at host angles {s['pose_host_deg']} deg, {s['excitation']['force_n']:g} N for "
             f"{1e3 * s['excitation']['duration_s']:g} ms along {s['excitation']['direction'].upper()} at A13, Rayleigh "
             f"alpha {s['damping']['alpha_per_s']:.4g} 1/s, beta {s['damping']['beta_s']:.4g} s, {_records(s)} simulated "
             f"(settled: {s.get('settling', 'within the threshold for the rest of the record')}). "
             "Published numbers and their citations: `cmrobot/paper/targets.yaml`.", "", "## Summary", "", *_summary(rep), ""]
    for group, title in _GROUP_TITLES.items():
        rows = [r for r in rep.rows if r.target.group == group]
        if not rows:
            continue
        lines += [f"## {title}", "", "| " + " | ".join(_HEADER) + " |", "|" + "---|" * len(_HEADER)]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in _cells(r)) + " |" for r in rows]
        if group == "residual_vibration":
            lines += ["", _EXPLAIN_TABLE6, "", *_calibration_lines(rep)]
        lines.append("")
    lines += ["## Qualitative claims", "", "| claim | measured | holds |", "|---|---|---|"]
    lines += [f"| {c.statement} | {c.measured} | {'yes' if c.holds else 'no'} |" for c in rep.claims]
    lines += ["", "## Where the paper contradicts itself", ""]
    lines += [f"* **{name}**: {statement} Measured: {measured}." for name, statement, measured in rep.inconsistencies]
    lines += ["", "## What this layout cannot reach", ""]
    lines += [f"* **{name}**: {statement} Measured: {measured}." for name, statement, measured in rep.limits]
    lines += ["", "## Figures", ""]
    lines += [f"![{caption}](figures/{name})\n\n*{caption}*\n" for name, caption in FIGURES.items()]
    return "\n".join(lines) + "\n"


def report_html(rep: Reproduction, figures: dict[str, bytes]) -> str:
    """``report.html``: the same content, self-contained (figures embedded)."""
    esc = html.escape
    md = report_markdown(rep)
    intro = md.split("## Summary")[0].split("\n", 2)[2].strip()
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>cmrobot reproduces the paper</title>",
             "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}table{border-collapse:collapse;"
             "font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px;vertical-align:top}th{background:#eee}"
             ".in{background:#e6f4e6}.out{background:#fbe3e3}.left{background:#fff4d6}img{max-width:100%}</style></head><body>",
             "<h1>cmrobot reproduces the paper</h1>", f"<p>{esc(intro)}</p>", "<h2>Summary</h2>",
             f"<p>{esc(_summary(rep)[0])}</p>"]
    css = {VERDICTS[0]: "in", VERDICTS[1]: "out", VERDICTS[2]: "left", VERDICTS[3]: "left", VERDICTS[4]: ""}
    for group, title in _GROUP_TITLES.items():
        rows = [r for r in rep.rows if r.target.group == group]
        if not rows:
            continue
        parts += [f"<h2>{esc(title)}</h2><table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in _HEADER) + "</tr>"]
        parts += [f"<tr class='{css[r.verdict]}'>" + "".join(f"<td>{esc(c)}</td>" for c in _cells(r)) + "</tr>" for r in rows]
        parts.append("</table>")
        if group == "residual_vibration":
            parts.append(f"<p>{esc(_EXPLAIN_TABLE6)}</p>")
            cal = _calibration_lines(rep)
            if cal:
                parts.append(f"<p>{esc(cal[0])}</p><table><tr><th>config</th><th>max |Z| [mm]</th><th>Z period [s]</th>"
                             "<th>Z attenuation [s]</th></tr>")
                for k, v in rep.calibration.applied.items():
                    parts.append(f"<tr><td>{k}</td><td>{v[0]:.3f}</td><td>{v[1]:.3f}</td><td>{_number(v[2], 's')}</td></tr>")
                parts.append("</table>")
    parts += ["<h2>Qualitative claims</h2><table><tr><th>claim</th><th>measured</th><th>holds</th></tr>"]
    parts += [f"<tr class='{'in' if c.holds else 'out'}'><td>{esc(c.statement)}</td><td>{esc(c.measured)}</td>"
              f"<td>{'yes' if c.holds else 'no'}</td></tr>" for c in rep.claims]
    parts.append("</table><h2>Where the paper contradicts itself</h2><ul>")
    parts += [f"<li><b>{esc(n)}</b>: {esc(s)} Measured: {esc(m)}.</li>" for n, s, m in rep.inconsistencies]
    parts.append("</ul><h2>What this layout cannot reach</h2><ul>")
    parts += [f"<li><b>{esc(n)}</b>: {esc(s)} Measured: {esc(m)}.</li>" for n, s, m in rep.limits]
    parts.append("</ul><h2>Figures</h2>")
    for name, caption in FIGURES.items():
        data = base64.b64encode(figures[name]).decode("ascii")
        parts.append(f"<figure><img alt='{esc(caption)}' src='data:image/png;base64,{data}'><figcaption>{esc(caption)}"
                     "</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def report_json(rep: Reproduction) -> str:
    """``report.json``: every row and claim with its numbers (NaN as null)."""
    def number(value):
        return None if value is None or not np.isfinite(value) else float(value)

    doc = {
        "settings": rep.settings, "elapsed_s": rep.elapsed_s, "counts": rep.counts(),
        "targets": [{"name": r.target.name, "group": r.target.group, "unit": r.target.unit, "published": r.target.value,
                     "model": number(r.model), "deviation": number(r.deviation), "scaled_error": number(r.scaled),
                     "band_half_width": None if r.target.band is None else r.target.half_width, "verdict": r.verdict,
                     "citation": r.target.citation.where, "note": r.note} for r in rep.rows],
        "claims": [{"name": c.name, "statement": c.statement, "measured": c.measured, "holds": c.holds} for c in rep.claims],
        "inconsistencies": [{"name": n, "statement": s, "measured": m} for n, s, m in rep.inconsistencies],
        "limits": [{"name": n, "statement": s, "measured": m} for n, s, m in rep.limits],
        "first_in_plane_hz": rep.first_in_plane_hz,
        "calibration": None if rep.calibration is None else {
            "parameter": rep.calibration.parameter, "value": rep.calibration.value,
            "targets_mm": list(rep.calibration.targets_mm), "achieved_mm": list(rep.calibration.achieved_mm),
            "misses": list(rep.calibration.misses), "poor_fit": rep.calibration.poor_fit,
            "undetermined": list(rep.calibration.undetermined),
            "applied": {k: {"max_z_mm": v[0], "period_z_s": v[1], "attenuation_z_s": number(v[2])}
                        for k, v in rep.calibration.applied.items()}},
    }
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"
