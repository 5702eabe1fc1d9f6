"""Sub-command ``design``: a multi-objective search of a design space on a pallet pattern."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cmrobot.cli.common import add_executor_arguments, executor_from_args

__all__ = ["add_commands"]

DESIGN_DESCRIPTION = """\
Search a design space (YAML: the free parameters of the model with their bounds in the
parameter's own unit -- _m metres, _kg kilograms, _deg degrees, _nm_per_rad N m/rad, ratios
without unit --, the configuration or a list of them, the objectives, the constraints; see
the shipped d_sections_reducers and abcd_sections_reducers, the configuration A-D a variable,
in cmrobot/design/spaces/) on a pallet pattern with pymoo's NSGA-II (or NSGA-III). Every design is judged by a cheap evaluation: the cycle of the
pattern's two extreme boxes (first and last, settle waits included; optionally with the
scheduled input shaper: extreme_shaped_cycles_per_hour), the lowest first natural
frequency over a coarse workspace grid [Hz], the moving mass [kg], motor torque shares of the
ratings [1], A13's peak residual [m]; see docs/design.md for what each objective measures.

Every evaluation is logged to STATE/evaluations.jsonl and the algorithm is checkpointed to
STATE/checkpoint.pkl after each generation: the same command resumes an interrupted search.
Writes DIR/pareto.csv, DIR/pareto.json, DIR/evaluations.jsonl, DIR/front.png (the paper's A-D
on the same axes), DIR/knee_params.yaml (usable with --params everywhere) and DIR/knee/ (the
knee's `cmrobot cycle` report on the whole pattern), all at once.
"""


def _cmd_design(args) -> int:
    from cmrobot.design import load_space
    from cmrobot.design.search import run_search
    from cmrobot.design.study import knee_params_yaml, pareto_csv, reference_designs, study_from_search
    from cmrobot.motion.pattern import load_pattern

    space = load_space(args.space)
    pattern = load_pattern(args.pattern)
    state = args.state if args.state is not None else Path(f"{args.out}.state")
    executor = executor_from_args(args)
    with executor.session() as session:
        search = run_search(space, pattern, evaluations=args.evaluations, state_dir=state, algorithm=args.algorithm,
                            population=args.population, seed=args.seed, executor=session,
                            progress=False if args.quiet else None)
        references = reference_designs(space, pattern, session=session)
    study = study_from_search(search, references)
    _write(args.out, study, state, knee_params_yaml, pareto_csv)
    knee = study.knee
    summary = {"out": str(args.out), "state": str(state), "evaluations": len(search.evaluations),
               "feasible": sum(e.feasible for e in search.evaluations), "pareto": len(study.front), "by_config": study.by_config(),
               "knee": None if knee is None else {"index": knee.index, "config": knee.config, "objectives": knee.objectives}}
    if args.json:
        print(json.dumps(summary))
    else:
        text = "no feasible design (no knee, no knee report)" if knee is None else (
            f"knee: design {knee.index} ({knee.config}) " + ", ".join(f"{n} {v:.6g}" for n, v in knee.objectives.items()))
        print(f"wrote {args.out}/pareto.csv, pareto.json, evaluations.jsonl, front.png, knee_params.yaml, knee/: "
              f"{summary['evaluations']} evaluations ({summary['feasible']} feasible), {summary['pareto']} Pareto designs; {text}",
              file=sys.stderr)
    return 0


def _write(out, study, state: Path, knee_params_yaml, pareto_csv) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmrobot.io import OutputDir, write_bytes, write_csv, write_json, write_text
    from cmrobot.viz import plot_design_front, save_figure

    search = study.search
    fig = plot_design_front(search.evaluations, study.front, study.references, search.space.objectives, knee=study.knee)
    with OutputDir(out) as staging:
        save_figure(fig, staging.path / "front.png")
        plt.close(fig)
        header, rows = pareto_csv(study)
        write_csv(staging.path / "pareto.csv", header, rows)
        write_json(staging.path / "pareto.json", study.document())
        write_bytes(staging.path / "evaluations.jsonl", (state / "evaluations.jsonl").read_bytes())
        if study.knee is not None:
            params, text = knee_params_yaml(study)
            write_text(staging.path / "knee_params.yaml", text)
            _knee_report(staging.path / "knee", study.knee.config, search.pattern, params, search.space.evaluation)


def _knee_report(folder: Path, config: str, pattern, params: dict, evaluation: dict) -> None:
    """The knee's cycle report on the whole pattern (what ``cmrobot cycle`` writes)."""
    from cmrobot.io import write_bytes, write_csv, write_text
    from cmrobot.motion.cycle import pallet_cycles
    from cmrobot.report.cycle import MOVES_CSV_HEADER, cycle_figures_png, cycle_html, cycle_json, cycle_markdown, moves_csv_rows

    cycles = pallet_cycles([config], pattern, params=params, payload_kg=evaluation["payload_kg"], allow_overload=True,
                           tolerance_m=evaluation["tolerance_m"], rate_hz=evaluation["rate_hz"], n_modes=evaluation["n_modes"],
                           progress=False)  # the complete chain (the default), as `cmrobot cycle`
    figures = cycle_figures_png(cycles)
    (folder / "figures").mkdir(parents=True)
    for name, data in figures.items():
        write_bytes(folder / "figures" / name, data)
    write_text(folder / "report.md", cycle_markdown(cycles))
    write_text(folder / "report.html", cycle_html(cycles, figures))
    write_text(folder / "report.json", cycle_json(cycles))
    write_csv(folder / "moves.csv", MOVES_CSV_HEADER, moves_csv_rows(cycles))


def add_commands(sub, conventions: str) -> None:
    """Register the design sub-command."""
    from cmrobot.design.search import ALGORITHMS

    p = sub.add_parser("design", help="search a design space (pymoo NSGA-II/III) for the Pareto front of cycles per hour, "
                                      "motor torque, moving mass, first frequency, residual vibration",
                       description=DESIGN_DESCRIPTION, epilog=conventions, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--space", required=True, help="design space YAML file, or the name of a shipped one (d_sections_reducers: "
                                                  "6 parameters of D; abcd_sections_reducers: the configuration A-D and 5 "
                                                  "parameters; bounds in each parameter's unit)")
    p.add_argument("--pattern", required=True, help="pallet pattern YAML file, or the name of a shipped one (pallet_4x3x4)")
    p.add_argument("--evaluations", type=int, required=True, help="designs to evaluate in all (each a few seconds on this machine)")
    p.add_argument("--out", type=Path, default=Path("design"), help="output folder (default ./design)")
    p.add_argument("--state", type=Path, help="state folder: the log of every evaluation and the checkpoint; the same command "
                                              "with the same folder resumes (default: OUT.state)")
    p.add_argument("--algorithm", choices=ALGORITHMS, default="nsga2", help="NSGA-II (default) or NSGA-III (Das-Dennis directions)")
    p.add_argument("--population", type=int, default=40, help="designs per generation (default 40)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the algorithm (default 0): the same seed, the same search")
    p.add_argument("--json", action="store_true", help="print a JSON summary (evaluations, feasible, pareto, knee) on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress bar (there is none when stderr is not a terminal)")
    add_executor_arguments(p, default="auto")
    p.set_defaults(handler=_cmd_design)
