"""Fit the free parameters to the paper's published inertia figures.

The paper's Tables 3-4 (geometry, motor masses) are lost; what survives are the ranges
of Jx and Jz of each configuration over the workspace (Figures 8-11) and the D-vs-A
changes of Table 5 / the conclusion. These are not fully consistent with each other
(90 x (1 - 0.2103) = 71 < 73), so the fit minimises, by bounded least squares,

    sum over the 16 range ends  ((J / J_target) - 1)^2
  + sum over the 6 Table-5 changes  ((change - change_target) / 100)^2

(relative errors; a change is a fraction of the baseline value), starting from the best
points of a scrambled Sobol sample of the parameter box (the paper's Monte Carlo step).
Maps are computed on the same host-angle grid for every configuration.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from cmrobot.errors import CMRobotError, InputError
from cmrobot.inertia.maps import compare_maps, inertia_map
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.rigid.loader import load
from cmrobot.rigid.params import resolve_params

__all__ = ["FIT_BOUNDS", "PAPER_RANGES_KGM2", "PAPER_TABLE5_PERCENT", "FitReport", "evaluate", "fit_inertia"]

#: Ranges [kg m^2] read from the paper's Figures 8-11: config -> quantity -> (min, max).
PAPER_RANGES_KGM2 = {
    "A": {"Jx": (65.0, 90.0), "Jz": (20.0, 30.0)},
    "B": {"Jx": (66.0, 82.0), "Jz": (14.0, 24.0)},
    "C": {"Jx": (71.0, 81.0), "Jz": (8.0, 26.0)},
    "D": {"Jx": (73.0, 78.0), "Jz": (11.0, 18.0)},
}
#: Table 5 / conclusion: change of D relative to A [%].
PAPER_TABLE5_PERCENT = {"Jx": {"mean": -5.13, "max": -21.03, "min": 13.45}, "Jz": {"mean": -43.89, "max": -39.68, "min": -45.5}}

#: Free parameters and their physically plausible bounds (SI units).
FIT_BOUNDS = {
    "motor1_mass_kg": (2.0, 40.0),
    "motor2_mass_kg": (2.0, 40.0),
    "motor3_mass_kg": (1.0, 30.0),
    "motor4_mass_kg": (0.5, 20.0),
    "pedestal_height_m": (0.2, 0.8),
    "column_height_m": (0.2, 1.2),
    "shoulder_forward_m": (0.0, 0.3),
    "big_arm_length_m": (0.4, 1.4),
    "forearm_length_m": (0.5, 1.6),
    "end_member_length_m": (0.05, 0.4),
    "big_arm_wall_m": (0.0015, 0.012),
    "forearm_wall_m": (0.0015, 0.010),
    "rod_b_m": (0.02, 0.08),
    "rod_wall_m": (0.0015, 0.009),
    "gripper_h_m": (0.005, 0.05),
    "c_pivot_drop_m": (0.1, 0.5),
}


def evaluate(params: Mapping[str, float], grid: int = 21) -> dict:
    """Maps of A-D with ``params`` and their Table-5 comparison (``compare_maps`` layout)."""
    maps = {c: inertia_map(load(c, **params), grid) for c in CONFIGURATIONS}
    return compare_maps(maps, baseline="A")


def residuals(comparison: dict) -> np.ndarray:
    """The fit residual vector of a comparison (16 range ends, then 6 Table-5 changes)."""
    out = []
    for config, ranges in PAPER_RANGES_KGM2.items():
        for q, (lo, hi) in ranges.items():
            row = comparison["configs"][config][q]
            out += [row["min"] / lo - 1.0, row["max"] / hi - 1.0]
    for q, changes in PAPER_TABLE5_PERCENT.items():
        for k, target in changes.items():
            out.append((comparison["configs"]["D"]["change_percent"][q][k] - target) / 100.0)
    return np.array(out)


@dataclass(frozen=True)
class FitReport:
    """Outcome of :func:`fit_inertia`.

    Attributes:
        params: Fitted free parameters (SI units).
        comparison: ``compare_maps`` of the fitted model on the fit grid.
        cost: Half the sum of squared residuals at the optimum.
        start_cost: The same at the best Sobol point.
        evaluations: Model evaluations used.
        grid: Points per axis of the fit grid.
        bounds: The parameter bounds used.
    """

    params: dict
    comparison: dict
    cost: float
    start_cost: float
    evaluations: int
    grid: int
    bounds: dict = field(default_factory=dict)

    def rows(self) -> list[tuple[str, float, float, float]]:
        """(figure, target, achieved, error) for every published figure."""
        out = []
        for config, ranges in PAPER_RANGES_KGM2.items():
            for q, (lo, hi) in ranges.items():
                row = self.comparison["configs"][config][q]
                out.append((f"{config} {q} min [kg m^2]", lo, row["min"], row["min"] - lo))
                out.append((f"{config} {q} max [kg m^2]", hi, row["max"], row["max"] - hi))
        for q, changes in PAPER_TABLE5_PERCENT.items():
            for k, target in changes.items():
                got = self.comparison["configs"]["D"]["change_percent"][q][k]
                out.append((f"D vs A {q} {k} [%]", target, got, got - target))
        return out

    def markdown(self) -> str:
        """Target-vs-achieved table and the fitted parameters."""
        lines = [
            f"Inertia fit: {self.evaluations} model evaluations, grid {self.grid} x {self.grid} host angles, "
            f"cost {self.cost:.6g} (best Sobol start {self.start_cost:.6g}).",
            "",
            "| figure | paper | model | model - paper |",
            "|---|---|---|---|",
        ]
        lines += [f"| {name} | {t:.2f} | {a:.2f} | {a - t:+.2f} |" for name, t, a, _ in self.rows()]
        lines += ["", "| parameter | fitted | bounds |", "|---|---|---|"]
        for name, value in self.params.items():
            lo, hi = self.bounds.get(name, (float("nan"), float("nan")))
            lines.append(f"| {name} | {value:.6g} | [{lo:g}, {hi:g}] |")
        return "\n".join(lines) + "\n"


def fit_inertia(
    base: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    grid: int = 21,
    sobol_points: int = 64,
    starts: int = 2,
    max_evaluations: int = 400,
    seed: int = 2021,
    progress: Callable[[int, float], None] | None = None,
) -> FitReport:
    """Fit the free parameters to the paper's inertia figures.

    Args:
        base: Parameters held fixed (defaults: the shipped set).
        bounds: Free parameter -> (low, high); default :data:`FIT_BOUNDS`.
        grid: Points per axis of the host-angle grid of each map.
        sobol_points: Size of the scrambled Sobol sample (a power of two is best).
        starts: How many of the best Sobol points start a least-squares refinement.
        max_evaluations: Budget of model evaluations per refinement.
        seed: Seed of the Sobol scrambling (the fit is reproducible).
        progress: Called as ``progress(evaluations, best_cost)``.
    """
    bounds = dict(FIT_BOUNDS if bounds is None else bounds)
    if not bounds:
        raise InputError("give at least one free parameter to fit")
    names = list(bounds)
    lo = np.array([bounds[n][0] for n in names])
    hi = np.array([bounds[n][1] for n in names])
    if np.any(lo >= hi):
        raise InputError(f"every bound must have low < high, got {bounds}")
    base_params = resolve_params(base)
    for derived in ("lev_rod1_length_m", "lev_rod2_length_m", "b_rod_length_m", "c_rod_length_m", "d_rod1_length_m", "d_rod2_length_m"):
        base_params[derived] = None  # keep the parallelograms ideal while lengths move
    state = {"n": 0, "best": np.inf}

    def cost_vector(x):
        params = dict(base_params, **dict(zip(names, map(float, x))))
        state["n"] += 1
        try:
            r = residuals(evaluate(resolve_params(base=params), grid))
        except CMRobotError:
            r = np.full(22, 10.0)
        state["best"] = min(state["best"], 0.5 * float(r @ r))
        if progress is not None:
            progress(state["n"], state["best"])
        return r

    sample = qmc.scale(qmc.Sobol(len(names), scramble=True, seed=seed).random(sobol_points), lo, hi)
    costs = np.array([0.5 * float(np.sum(cost_vector(x) ** 2)) for x in sample])
    best = None
    for index in np.argsort(costs)[: max(1, starts)]:
        # scipy counts neither the finite-difference Jacobian's evaluations in max_nfev:
        # budget iterations so that the model evaluations stay within max_evaluations
        fit = least_squares(cost_vector, sample[index], bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-3,
                            max_nfev=max(1, max_evaluations // (len(names) + 1)))
        if best is None or fit.cost < best.cost:
            best = fit
    fitted = {n: float(v) for n, v in zip(names, best.x)}
    comparison = evaluate(resolve_params(base=dict(base_params, **fitted)), grid)
    return FitReport(fitted, comparison, float(best.cost), float(costs.min()), state["n"], grid, bounds)
