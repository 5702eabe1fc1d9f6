"""A design study's results: the Pareto set of a search, its knee and its parameter file, the
paper's A-D evaluated the same way, and the tables (CSV / JSON) of ``cmrobot design``."""

from __future__ import annotations

from dataclasses import dataclass, field

from cmrobot.design.evaluate import CONSTRAINTS, OBJECTIVES, VALID, DesignPoint, evaluate_point
from cmrobot.design.pareto import knee_index, pareto_set

__all__ = ["Study", "knee_params_yaml", "pareto_csv", "reference_designs", "study_from_search", "yaml_float"]

#: The paper's configurations, evaluated with the shipped parameter set as references.
REFERENCE_CONFIGS = ("A", "B", "C", "D")


@dataclass(frozen=True)
class Study:
    """The outcome of a search.

    Attributes:
        search: The :class:`~cmrobot.design.search.SearchResult`.
        front: The Pareto set (evaluations, in evaluation order).
        knee: The knee of the front (None when no design is feasible).
        references: ``{config: Evaluation}`` of the paper's A-D (shipped parameters).
    """

    search: object
    front: tuple
    knee: object
    references: dict = field(default_factory=dict)

    def by_config(self) -> dict:
        """``{config: {"evaluations", "feasible", "pareto"}}``: how many designs of each
        configuration the search evaluated, found feasible and kept on the front (the
        configurations of the space, in its order)."""
        evaluations = self.search.evaluations
        return {c: {"evaluations": sum(e.config == c for e in evaluations),
                    "feasible": sum(e.config == c and e.feasible for e in evaluations),
                    "pareto": sum(e.config == c for e in self.front)} for c in self.search.space.configs}

    def document(self) -> dict:
        """JSON-ready: the space, the pattern, the settings, what each objective and constraint
        measures, the Pareto set, the knee and the references (SI units)."""
        space = self.search.space
        return {"space": space.to_dict(), "pattern": self.search.pattern.to_dict(), "settings": self.search.settings,
                "objectives": {n: {"unit": OBJECTIVES[n].unit, "sense": "max" if OBJECTIVES[n].sense > 0 else "min",
                                   "measures": OBJECTIVES[n].doc} for n in space.objectives},
                "constraints": {n: CONSTRAINTS[n] for n in space.constraints},
                "n_evaluations": len(self.search.evaluations),
                "n_feasible": sum(e.feasible for e in self.search.evaluations),
                "by_config": self.by_config(),
                "pareto": [e.to_dict() for e in self.front], "knee": None if self.knee is None else self.knee.to_dict(),
                "references": {c: e.to_dict() for c, e in self.references.items()}}


def reference_designs(space, pattern, *, session) -> dict:
    """The paper's A-D with the shipped parameters, evaluated as the designs were (``session``:
    an open executor session)."""
    points = [DesignPoint(-1 - k, c, {}, pattern, space.objectives, space.constraints, space.evaluation)
              for k, c in enumerate(REFERENCE_CONFIGS)]
    results = session.map(evaluate_point, points, desc="reference designs A-D", progress=False)
    return dict(zip(REFERENCE_CONFIGS, results))


def study_from_search(search, references: dict) -> Study:
    """The Pareto set of every logged evaluation of ``search`` and its knee."""
    front = pareto_set(search.evaluations, search.space.objectives)
    knee = front[knee_index(front, search.space.objectives)] if front else None
    return Study(search, tuple(front), knee, dict(references))


def pareto_csv(study: Study) -> tuple[list[str], list[list]]:
    """Header and rows of ``pareto.csv``: index, config, the free parameters (their units in
    the names), the objectives and the violations; floats as ``repr`` (they read back exactly)."""
    space = study.search.space
    names = [p.name for p in space.free]
    header = ["index", "config", *names, *space.objectives, *(f"{c}_violation" for c in (*space.constraints, VALID)), "knee"]
    rows = []
    for e in study.front:
        rows.append([e.index, e.config, *(float(e.params[n]) for n in names), *(float(e.objectives[n]) for n in space.objectives),
                     *(float(e.violations[c]) for c in (*space.constraints, VALID)), int(e is study.knee)])
    return header, rows


def yaml_float(value: float) -> str:
    """``repr(value)`` as YAML 1.1 reads it back as the same float (PyYAML needs a dot in the
    mantissa: ``3e-05`` would be a string, ``3.0e-05`` is the float)."""
    text = repr(float(value))
    mantissa, sep, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if sep and "." not in mantissa else text


def knee_params_yaml(study: Study) -> tuple[dict, str]:
    """The knee's parameters (the space's fixed values and the design's free ones, on the
    shipped set) and their file text, usable with ``--params`` everywhere; every value reads
    back bit for bit."""
    from cmrobot.rigid.params import PARAMETERS

    knee = study.knee
    params = dict(knee.params)
    objectives = ", ".join(f"{n} = {v!r}" for n, v in knee.objectives.items())
    lines = [f"# The knee design of the search of {study.search.space.name!r} (design {knee.index}, configuration {knee.config}).",
             f"# Use it with --config {knee.config} --params THIS_FILE, e.g. cmrobot cycle --config {knee.config} --params THIS_FILE.",
             f"# Its objectives (the cheap evaluation of cmrobot.design.evaluate): {objectives}",
             "# Parameters on top of the shipped set: SI units (m, kg, Pa, kg/m^3, N m/rad), angles in deg."]
    lines += [f"{name}: {yaml_float(value)}  # {PARAMETERS[name].doc}" for name, value in params.items()]
    return params, "\n".join(lines) + "\n"
