"""Sub-command ``shaping``: input shapers compared on a pallet cycle (a report folder)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from cmrobot.cli.common import add_model_arguments, model_overrides, parse_config_list
from cmrobot.errors import InputError

__all__ = ["add_commands"]

DESCRIPTION = """\
Input shaping compared on the cycle of a pallet pattern (see `cmrobot cycle`), for each
configuration: unshaped; the jerk-limited S-curve with its jerk time one period of the first
mode; ZV and ZVD tuned once, empty, at the pattern's centre; ZV, ZVD and EI scheduled per leg
from the mode map over pose x payload; and the robust minimax shaper over the pattern's poses
x payloads. For each: the peak residual of A13 [m] and its settling time [s] after the lower
leg (loaded, before the release) and the approach leg (empty), and cycles per hour with the
settle waits and the shapers' delays. The mode maps (first in-plane and lateral frequency
over a host-angle grid, per payload) are computed once and cached in the user cache folder
($CMROBOT_CACHE_DIR, else ~/.cache/cmrobot). Writes DIR/report.md, DIR/report.html
(self-contained), DIR/report.json, DIR/legs.csv and DIR/figures/*.png, all at once.
"""


def _payloads(text: str) -> list[float]:
    try:
        values = [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError as exc:
        raise InputError(f"--payload-kg {text!r} must be masses in kg separated by commas, e.g. 0,20") from exc
    if not values or any(not math.isfinite(v) or v < 0 for v in values):
        raise InputError(f"--payload-kg {text!r} must be one or more finite masses >= 0 [kg], e.g. 0,20")
    if len(set(values)) != len(values):
        raise InputError(f"--payload-kg {text!r} names a mass twice; give each payload once [kg], e.g. 0,20")
    return values


def _shape_modes(text: str) -> tuple[str, ...]:
    from cmrobot.shaping.schedule import MODES

    modes = tuple(m.strip().replace("-", "_") for m in str(text).split(","))
    if not all(m in MODES for m in modes) or len(set(modes)) != len(modes):
        raise InputError(f"--shape-modes {text!r} must name one or both of {', '.join(MODES)}, each once, "
                         "e.g. in_plane or in_plane,lateral")
    return modes


def _cmd_shaping(args) -> int:
    from cmrobot.io import OutputDir, write_bytes, write_csv, write_text
    from cmrobot.motion.pattern import load_pattern
    from cmrobot.report.shaping import (
        LEGS_CSV_HEADER,
        legs_csv_rows,
        shaping_figures_png,
        shaping_html,
        shaping_json,
        shaping_markdown,
    )
    from cmrobot.shaping.comparison import compare_shapers, schedule_check

    pattern = load_pattern(args.pattern)
    configs = parse_config_list(args.config)
    overrides = model_overrides(args)
    payloads = _payloads(args.payload_kg)
    modes = _shape_modes(args.shape_modes)
    comparisons = compare_shapers(configs, pattern, params=overrides, payloads_kg=payloads, tolerance_m=args.tolerance_m,
                                  rate_hz=args.rate_hz, n_modes=args.modes, boxes=args.boxes, grid=args.grid, modes=modes,
                                  allow_overload=args.allow_overload, progress=False if args.quiet else None)
    checks = {} if args.no_check else {
        c: schedule_check(comp.mode_map, kind="zv", params=overrides, box_m=tuple(pattern.box_m.tolist()))
        for c, comp in comparisons.items()}
    figures = shaping_figures_png(comparisons)
    with OutputDir(args.out) as staging:
        (staging.path / "figures").mkdir()
        for name, data in figures.items():
            write_bytes(staging.path / "figures" / name, data)
        write_text(staging.path / "report.md", shaping_markdown(comparisons, checks, pattern))
        write_text(staging.path / "report.html", shaping_html(comparisons, checks, pattern, figures))
        write_text(staging.path / "report.json", shaping_json(comparisons, checks, pattern))
        write_csv(staging.path / "legs.csv", LEGS_CSV_HEADER, legs_csv_rows(comparisons))
    rates = "; ".join(f"{c} {comp.cycles_per_hour('unshaped'):.0f} -> {comp.cycles_per_hour('scheduled_zv'):.0f}/h"
                      for c, comp in comparisons.items() if "scheduled_zv" in comp.box_time_s)
    print(f"wrote {args.out}/report.md, report.html, report.json, legs.csv, figures/ ({len(figures)} PNG); "
          f"unshaped -> scheduled ZV: {rates}", file=sys.stderr)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register the shaping sub-command."""
    p = sub.add_parser("shaping", help="input shapers (fixed, scheduled, robust, S-curve) compared on a pallet cycle (a report folder)",
                       description=DESCRIPTION, epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="all", help="configurations: all (default) or a list such as A,D")
    p.add_argument("--pattern", required=True, help="pallet pattern YAML file, or the name of a shipped one (pallet_4x3x4)")
    p.add_argument("--payload-kg", default="0,20", help="payloads of the mode maps [kg], comma separated (default 0,20); "
                                                          "the loaded legs carry the heaviest")
    p.add_argument("--allow-overload", action="store_true", help="accept a payload above rated_payload_kg")
    p.add_argument("--out", type=Path, default=Path("shaping"), help="output folder (default ./shaping)")
    p.add_argument("--boxes", choices=("extremes", "corners", "all"), default="extremes",
                   help="boxes whose lower legs are evaluated: the first and last placed (default), the corners of the "
                        "pattern (up to 8), or all")
    p.add_argument("--grid", type=int, default=9, help="points per axis of the mode maps' host-angle grid (default 9)")
    p.add_argument("--shape-modes", default="in_plane", help="modes the ZV/ZVD/EI shapers cancel: in_plane (default), "
                                                               "lateral, or in_plane,lateral (multi-mode)")
    p.add_argument("--tolerance-m", type=float, default=1e-4, help="settling tolerance of A13 [m] (default 1e-4 = 0.1 mm)")
    p.add_argument("--rate-hz", type=float, default=500.0, help="sampling rate of the legs [Hz] (default 500)")
    p.add_argument("--modes", type=int, default=20, help="modes of the flexible responses (default 20)")
    p.add_argument("--no-check", action="store_true", help="skip the check of the scheduled shaper on the finer grid")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_model_arguments(p)
    p.set_defaults(handler=_cmd_shaping)
