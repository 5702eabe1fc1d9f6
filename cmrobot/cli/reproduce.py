"""Sub-command ``reproduce``: the paper's figures and tables, ours beside them, in one folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cmrobot.cli.common import (
    add_executor_arguments,
    executor_from_args,
    integer_argument,
)
from cmrobot.io import OutputDir, write_bytes, write_text

__all__ = ["add_commands"]

DESCRIPTION = """\
Regenerate everything of the paper the model can: the inertia maps of A-D (Figures 8-11),
Table 5, the residual vibration of A-D after the -50 N pulse at A13 (Figures 13-19 style),
Table 6 and the companion study's D/A first-frequency ratio, with the shipped parameters.
Writes DIR/report.md, DIR/report.html (self-contained: figures embedded), DIR/report.json
and DIR/figures/*.png; every published number (cmrobot/paper/targets.yaml) beside ours,
the deviation, its band and a verdict; the paper's inconsistencies and this layout's
limits with the measurements that show them. Nothing is written unless all of it succeeds.
"""


def _cmd_reproduce(args) -> int:
    from cmrobot.report import reproduce
    from cmrobot.report.render import (
        figures_png,
        report_html,
        report_json,
        report_markdown,
    )

    with OutputDir(args.out, what="--out") as staging:
        executor = executor_from_args(args)
        with executor.session() as session:
            rep = reproduce(grid=args.grid, executor=session, progress=False if args.quiet else None)
        figures = figures_png(rep)
        (staging.path / "figures").mkdir()
        for name, data in figures.items():
            write_bytes(staging.path / "figures" / name, data)
        write_text(staging.path / "report.md", report_markdown(rep))
        write_text(staging.path / "report.html", report_html(rep, figures))
        write_text(staging.path / "report.json", report_json(rep))
    counts = rep.counts()
    print(f"wrote {args.out}/report.md, report.html, report.json, figures/ ({rep.elapsed_s:.0f} s); "
          + "; ".join(f"{n} {v}" for v, n in counts.items() if n), file=sys.stderr)
    return 0


def add_commands(sub, conventions: str) -> None:
    """Register ``reproduce``."""
    p = sub.add_parser("reproduce", help="the paper's figures and tables recomputed, with verdicts (report.md, report.html)",
                       description=DESCRIPTION, epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("reproduction"), help="output folder (default ./reproduction)")
    p.add_argument("--grid", type=integer_argument, default=101,
                   help="points per axis of the host-angle inertia maps (default 101)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_executor_arguments(p)
    p.set_defaults(handler=_cmd_reproduce)
