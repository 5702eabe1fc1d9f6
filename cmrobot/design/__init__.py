"""Design studies: search a CM robot's parameter space for the Pareto front of real
objectives (cycles per hour, motor torque, moving mass, first frequency, residual vibration)
under reach, rating and payload constraints, with pymoo's NSGA-II / NSGA-III.

* :mod:`~cmrobot.design.space` -- the design space (YAML): free parameters, bounds, units;
* :mod:`~cmrobot.design.evaluate` -- one design's objectives and violations (the cheap
  evaluation and what each number measures);
* :mod:`~cmrobot.design.search` -- the search: evaluations on an executor, every one logged,
  a checkpoint per generation (resumable);
* :mod:`~cmrobot.design.pareto` -- the Pareto set of the logged evaluations, the knee.
"""

from __future__ import annotations

from pathlib import Path

from cmrobot.design.evaluate import CONSTRAINTS, OBJECTIVES, DesignPoint, Evaluation, evaluate_design
from cmrobot.design.space import DesignSpace, FreeParameter, load_space, space_from_dict

__all__ = ["CONSTRAINTS", "OBJECTIVES", "SHIPPED_SPACES", "DesignPoint", "DesignSpace", "Evaluation", "FreeParameter",
           "evaluate_design", "load_space", "space_from_dict"]

#: The design spaces shipped with cmrobot: name -> file (``load_space("d_sections_reducers")``).
SHIPPED_SPACES = {path.stem: path for path in sorted((Path(__file__).parent / "spaces").glob("*.yaml"))}
