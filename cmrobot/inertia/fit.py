"""Fit the free parameters to the paper's published inertia figures.

The paper's Tables 3-4 (geometry, motor masses) are lost; what survives are the ranges of
Jx and Jz of each configuration over the workspace (Figures 8-11) and the D-vs-A changes
of Table 5 -- the ``inertia_range`` and ``inertia_change`` targets of
:func:`cmrobot.paper.load_targets`, each with its band. The cost is scaled per band:

    residual_i = sign(e_i) max(|e_i| - DEAD_ZONE, 0),   e_i = (model_i - paper_i) / half_width_i

so a figure inside ``DEAD_ZONE`` (85 %) of its band costs nothing, and the fit minimises
``0.5 sum residual_i^2`` within the parameter box, from the best points of a scrambled
Sobol sample of it (the paper's Monte Carlo step), by a bounded Levenberg-Marquardt whose
finite-difference Jacobian is kept up to date by Broyden updates
(:func:`~cmrobot.inertia.broyden_lm.broyden_lm`: ~200 evaluations instead of ~800 for
scipy's ``trf`` with a fresh Jacobian per step, measured on this problem). A start
succeeds when every fitted figure is within ``STOP_AT`` (90 %) of its band; the fit ends
at the first start that succeeds.
Left out, and reported: a target the paper contradicts (``inconsistency``: Table 5's Jx max
change) and one this layout cannot reach (``limit``: C's Jz minimum). Every evaluation
(one parameter set: the maps of A-D on the same host-angle grid) runs through
:meth:`cmrobot.executors.Executor.map` on blocks of parameter sets, the finite-difference
Jacobian included, so the fit is the same whatever the executor.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import CMRobotError, InputError
from cmrobot.executors import Executor
from cmrobot.inertia.broyden_lm import broyden_lm, dead_zone_residual
from cmrobot.inertia.maps import InertiaComparison, compare_maps, inertia_map
from cmrobot.paper import Target, load_targets
from cmrobot.progress import progress_bar
from cmrobot.rigid.build import CONFIGURATIONS
from cmrobot.rigid.loader import load
from cmrobot.rigid.params import resolve_params

__all__ = ["DEAD_ZONE", "FIT_BOUNDS", "STOP_AT", "FitReport", "FitSettings", "evaluate", "evaluate_block", "fit_inertia",
           "fit_targets", "jz_excess_c_over_b", "measure", "residuals"]

#: Fraction of a band inside which a figure costs nothing. The margin left (15 % of each
#: band) absorbs the difference between the fit grid and a finer report grid (range ends
#: move < 0.01 kg m^2 from 21 to 101 points per axis; the means by < 0.1 %).
DEAD_ZONE = 0.85
#: A start has succeeded when every fitted figure is within this fraction of its band.
STOP_AT = 0.90

#: Free parameters and their plausible bounds (SI units, deg). Walls stay below half the
#: smallest section side of their bounds, so every point of the box is a valid model.
FIT_BOUNDS: dict[str, tuple[float, float]] = {
    "motor1_mass_kg": (2.0, 40.0),
    "motor2_mass_kg": (2.0, 40.0),
    "motor3_mass_kg": (1.0, 30.0),
    "motor4_mass_kg": (0.5, 20.0),
    "motor_radius_m": (0.04, 0.12),
    "motor_length_m": (0.10, 0.30),
    "pedestal_height_m": (0.2, 0.8),
    "column_height_m": (0.2, 1.2),
    "shoulder_forward_m": (0.0, 0.3),
    "big_arm_length_m": (0.4, 1.4),
    "forearm_length_m": (0.5, 1.6),
    "end_member_length_m": (0.05, 0.4),
    "elbow_zero_deg": (-60.0, 0.0),
    "leveling_crank_m": (0.10, 0.35),
    "b_crank_length_m": (0.10, 0.35),
    "c_crank_length_m": (0.10, 0.45),  # also the big arm's tail A6A5: a counterweight
    "c_pivot_drop_m": (0.1, 0.5),
    "d_crank_length_m": (0.08, 0.25),
    "crank_b_m": (0.03, 0.10),
    "crank_h_m": (0.04, 0.12),
    "pedestal_b_m": (0.20, 0.50),
    "pedestal_h_m": (0.20, 0.50),
    "pedestal_wall_m": (0.004, 0.03),
    "column_b_m": (0.12, 0.35),
    "column_h_m": (0.12, 0.35),
    "column_wall_m": (0.003, 0.02),
    "big_arm_b_m": (0.06, 0.16),
    "big_arm_h_m": (0.08, 0.24),
    "big_arm_wall_m": (0.0015, 0.012),
    "forearm_b_m": (0.05, 0.14),
    "forearm_h_m": (0.06, 0.20),
    "forearm_wall_m": (0.0015, 0.010),
    "rod_b_m": (0.02, 0.08),
    "rod_h_m": (0.03, 0.08),
    "rod_wall_m": (0.0015, 0.009),
    "gripper_h_m": (0.005, 0.05),
}

#: Sides that stay derived (ideal parallelograms) while the lengths move.
DERIVED_SIDES = ("lev_rod1_length_m", "lev_rod2_length_m", "b_rod_length_m", "c_rod_length_m", "d_rod1_length_m", "d_rod2_length_m")

#: Rough serial cost of one evaluation [s]: 4 models + 4 maps of grid^2 nodes (measured
#: ~20 ms at grid 21 on a 2-core machine) -- used to state the cost of a too large request.
_SECONDS_PER_MODEL, _SECONDS_PER_NODE = 0.003, 1.2e-5


def _estimated_time(evaluations: int, grid: int) -> str:
    """Rough serial time of ``evaluations`` at ``grid`` points per axis, in words."""
    seconds = evaluations * len(CONFIGURATIONS) * (_SECONDS_PER_MODEL + grid * grid * _SECONDS_PER_NODE)
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.0f} h"


@dataclass(frozen=True)
class FitSettings:
    """How the fit runs (each field is checked; the message gives the allowed range).

    Attributes:
        grid: Points per axis of the host-angle grid of each map during the fit (3-61).
        report_grid: Points per axis of the maps of the final report (3-201).
        sobol: Size of the scrambled Sobol sample (2-4096; a power of two is best).
        starts: Least-squares refinements from the best Sobol points (1-16, <= sobol); the
            fit stops at the first whose every fitted figure is inside the dead zone.
        max_evaluations: Model evaluations per refinement (>= free parameters + 1: one
            Jacobian; <= 20000).
        seed: Seed of the Sobol scrambling, 0 <= seed < 2**32 (the fit is reproducible).
    """

    grid: int = 21
    report_grid: int = 101
    sobol: int = 64
    starts: int = 4
    max_evaluations: int = 600
    seed: int = 2021

    def __post_init__(self) -> None:
        limits = {"grid": (3, 61), "report_grid": (3, 201), "sobol": (2, 4096), "starts": (1, 16),
                  "max_evaluations": (2, 20000), "seed": (0, 2**32 - 1)}
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise InputError(f"{name} = {value!r} must be an integer in [{lo}, {hi}]")
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                cost = ""
                if name in ("sobol", "starts", "max_evaluations"):
                    cost = (f" (this request: up to {self.budget} evaluations, about "
                            f"{_estimated_time(self.budget, self.grid)} serial)")
                raise InputError(f"{name} = {value} is outside [{lo}, {hi}]{cost}; give a value in that range")
        if self.starts > self.sobol:
            raise InputError(f"starts = {self.starts} must not exceed sobol = {self.sobol} (each start is a Sobol point)")

    @property
    def budget(self) -> int:
        """Largest number of model evaluations the fit may use."""
        return self.sobol + self.starts * self.max_evaluations


def fit_targets() -> tuple[tuple[Target, ...], tuple[Target, ...]]:
    """(fitted, left out) inertia targets: left out are the inconsistent and the unreachable."""
    paper = load_targets()
    targets = paper.group("inertia_range") + paper.group("inertia_change")
    fitted = tuple(t for t in targets if t.consistent and not t.limit)
    return fitted, tuple(t for t in targets if t not in fitted)


def evaluate(params: Mapping[str, float], grid: int = 21) -> InertiaComparison:
    """Maps of A-D with ``params`` on a ``grid`` x ``grid`` host grid and their Table-5 comparison
    (:func:`~cmrobot.inertia.maps.compare_maps`: it carries the grid and every map's parameters)."""
    return compare_maps(_maps(params, grid), baseline="A")


def _maps(params: Mapping[str, float], grid: int) -> dict:
    return {c: inertia_map(load(c, **params), grid) for c in CONFIGURATIONS}


def jz_excess_c_over_b(maps: Mapping) -> np.ndarray:
    """Jz of C minus Jz of B [kg m^2] at every node of their (host-angle: same poses) maps.

    In this layout C is B plus chain C, whose bodies all add to Jz while motor 2 keeps its
    distance from the yaw axis (A2 -> C1 straight down): the excess is positive everywhere.
    """
    b, c = maps["B"], maps["C"]
    if b.grid.kind != "host" or c.grid.kind != "host" or b.grid.shape != c.grid.shape:
        raise InputError("compare B and C on the same host-angle grid (the same poses)")
    inside = b.grid.inside & c.grid.inside
    return (c.Jz_kgm2 - b.Jz_kgm2)[inside]


def measure(comparison: InertiaComparison, target: Target) -> float:
    """The model's value of an ``inertia_range`` [kg m^2] or ``inertia_change`` [%] target."""
    if target.group == "inertia_change":
        if comparison.baseline != target.baseline:
            raise InputError(f"target {target.name!r} is relative to {target.baseline}, the comparison to {comparison.baseline}")
        return comparison.change(target.config, target.quantity, target.statistic)
    return comparison.value(target.config, target.quantity, target.statistic)


def residuals(comparison: InertiaComparison, targets: Sequence[Target]) -> np.ndarray:
    """The fit's residual of each target measured on a ``compare_maps`` comparison: its
    error divided by its band's half-width, zero inside :data:`DEAD_ZONE` of the band."""
    return dead_zone_residual([t.scaled_error(measure(comparison, t)) for t in targets], DEAD_ZONE)


def evaluate_block(block: dict) -> list:
    """Executor work unit: ``{"grid", "targets": [names], "params": [complete sets]}`` ->
    per set the model values of the targets ([kg m^2] or [%]), or None when the set
    could not be evaluated (a CMRobotError: the set is then penalised)."""
    paper = load_targets()
    targets = [paper.target(name) for name in block["targets"]]
    out = []
    for params in block["params"]:
        try:
            comparison = evaluate(resolve_params(base=params), block["grid"])
        except CMRobotError:
            out.append(None)
            continue
        out.append([measure(comparison, t) for t in targets])
    return out


@dataclass(frozen=True)
class FitReport:
    """Outcome of :func:`fit_inertia`.

    Attributes:
        params: Fitted free parameters (SI units, deg).
        bounds: Their bounds.
        settings: The :class:`FitSettings` used.
        comparison: :class:`~cmrobot.inertia.maps.InertiaComparison` of the fitted model on ``settings.report_grid``.
        cost: 0.5 sum of squared band-scaled residuals at the optimum (fit grid).
        start_cost: The same at the best Sobol point.
        evaluations: Model evaluations used; failed: how many raised (penalised).
        converged: Whether a start brought every fitted figure within ``STOP_AT`` of its band.
        fitted, left_out: Names of the targets in the cost, and of those left out.
        c_over_b_jz_kgm2: (min, max) of Jz_C - Jz_B over the report grid [kg m^2]: why C's
            Jz minimum is out of reach (:func:`jz_excess_c_over_b`).
        elapsed_s: Wall time of the fit [s] (not part of the result's identity).
    """

    params: dict
    bounds: dict
    settings: FitSettings
    comparison: InertiaComparison
    cost: float
    start_cost: float
    evaluations: int
    failed: int
    converged: bool
    fitted: tuple[str, ...]
    left_out: tuple[str, ...]
    c_over_b_jz_kgm2: tuple[float, float]
    elapsed_s: float = field(default=0.0, compare=False)

    def rows(self) -> list[dict]:
        """One row per inertia target: name, paper, model, band, scaled error, verdict, role."""
        paper = load_targets()
        out = []
        for name in (*self.fitted, *self.left_out):
            t = paper.target(name)
            model = measure(self.comparison, t)
            role = "fitted"
            if t.inconsistency:
                role = f"left out: inconsistent ({t.inconsistency})"
            elif t.limit:
                role = f"left out: out of this layout's reach ({t.limit})"
            out.append({"target": name, "unit": t.unit, "paper": t.value, "model": model, "band": t.half_width,
                        "scaled_error": t.scaled_error(model), "within_band": t.within(model), "role": role})
        order = [t.name for t in paper.targets]
        return sorted(out, key=lambda r: order.index(r["target"]))

    def markdown(self) -> str:
        """Target-vs-achieved table, what was left out and why, and the fitted parameters."""
        paper = load_targets()
        s = self.settings
        rows = self.rows()
        met = sum(r["within_band"] for r in rows if r["role"] == "fitted")
        lines = [
            f"Inertia fit: {self.evaluations} model evaluations ({self.failed} failed), fit grid {s.grid} x {s.grid}, "
            f"report grid {s.report_grid} x {s.report_grid} host angles, Sobol {s.sobol} (seed {s.seed}), "
            f"{s.starts} start(s) of at most {s.max_evaluations} evaluations; cost {self.cost:.6g} "
            f"(best Sobol point {self.start_cost:.6g}){'' if self.converged else ', NOT converged'}. "
            f"{met} of {len(self.fitted)} fitted figures in their band.",
            "",
            "| target | paper | model | band ± | (model - paper) / band | in band | role |",
            "|---|---:|---:|---:|---:|---|---|",
        ]
        for r in rows:
            lines.append(f"| {r['target']} [{r['unit']}] | {r['paper']:.2f} | {r['model']:.2f} | {r['band']:.2f} | "
                         f"{r['scaled_error']:+.2f} | {'yes' if r['within_band'] else 'no'} | {r['role']} |")
        lines.append("")
        low, high = self.c_over_b_jz_kgm2
        measured = {"c_jz_above_b": f"on the fitted set, Jz_C - Jz_B lies in [{low:.3f}, {high:.3f}] kg m^2 over the "
                                    f"{s.report_grid} x {s.report_grid} host grid"}
        for item in (*paper.inconsistencies, *paper.limits):
            if set(item.targets) & set(self.left_out):
                lines.append(f"* **{item.name}** ({', '.join(item.targets)}): {item.statement} "
                             f"Measured: {measured.get(item.name, item.measure)}.")
        lines += ["", "| parameter | fitted | bounds | at a bound |", "|---|---:|---|---|"]
        for name, value in self.params.items():
            lo, hi = self.bounds[name]
            edge = "low" if value <= lo + 1e-6 * (hi - lo) else "high" if value >= hi - 1e-6 * (hi - lo) else ""
            lines.append(f"| {name} | {value:.6g} | [{lo:g}, {hi:g}] | {edge} |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """JSON-ready report."""
        return {"params": self.params, "bounds": {k: list(v) for k, v in self.bounds.items()},
                "settings": self.settings.__dict__, "cost": self.cost, "start_cost": self.start_cost,
                "evaluations": self.evaluations, "failed": self.failed, "converged": self.converged,
                "dead_zone": DEAD_ZONE, "stop_at": STOP_AT,
                "fitted": list(self.fitted), "left_out": list(self.left_out),
                "c_over_b_jz_kgm2": list(self.c_over_b_jz_kgm2), "rows": self.rows()}


class _Evaluator:
    """Band-scaled errors of the fitted targets for points of the unit box, through the executor."""

    def __init__(self, names, lo, hi, base, targets, settings, executor, bar, block_size=4):
        self.names, self.lo, self.hi, self.base, self.targets = names, lo, hi, base, targets
        self.settings, self.executor, self.bar, self.block_size = settings, executor, bar, block_size
        self.evaluations = self.failed = 0

    def params(self, u: np.ndarray) -> dict:
        """The free parameters at unit-box point ``u``."""
        return {n: float(v) for n, v in zip(self.names, self.lo + np.clip(u, 0.0, 1.0) * (self.hi - self.lo))}

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Scaled errors (model - paper) / half-width, one row per point (rows of ``points``)."""
        sets = [dict(self.base, **self.params(u)) for u in points]
        names = [t.name for t in self.targets]
        blocks = [{"grid": self.settings.grid, "targets": names, "params": sets[i:i + self.block_size]}
                  for i in range(0, len(sets), self.block_size)]
        values = [v for block in self.executor.map(evaluate_block, blocks, desc="fit-inertia", progress=False) for v in block]
        out = np.empty((len(sets), len(self.targets)))
        for k, v in enumerate(values):
            if v is None:
                self.failed += 1
                out[k] = 1e3  # a set that cannot be evaluated: far outside every band
            else:
                out[k] = [t.scaled_error(m) for t, m in zip(self.targets, v)]
        self.evaluations += len(sets)
        self.bar.update(len(sets))
        return out


def fit_inertia(
    base: Mapping[str, float] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    settings: FitSettings | None = None,
    *,
    executor: Executor | None = None,
    progress: bool | None = None,
) -> FitReport:
    """Fit the free parameters to the paper's inertia figures (see the module docstring).

    Args:
        base: Parameters held fixed (default: the shipped set); derived sides stay derived.
        bounds: Free parameter -> (low, high); default :data:`FIT_BOUNDS`.
        settings: Grids, sample size, starts, budget and seed.
        executor: Where the evaluations run (default: serial); the result does not depend on it.
        progress: Progress bar over the model evaluations (None: only on a terminal).
    """
    settings = settings or FitSettings()
    executor = executor or Executor()
    bounds = dict(FIT_BOUNDS if bounds is None else bounds)
    if not bounds:
        raise InputError("give at least one free parameter to fit")
    names = list(bounds)
    lo = np.array([float(bounds[n][0]) for n in names])
    hi = np.array([float(bounds[n][1]) for n in names])
    if not np.all(lo < hi):
        bad = [n for n, a, b in zip(names, lo, hi) if not a < b]
        raise InputError(f"bounds of {bad} must have low < high, got {[bounds[n] for n in bad]}")
    if settings.max_evaluations < len(names) + 1:
        raise InputError(f"max_evaluations = {settings.max_evaluations} is too small for {len(names)} free parameters: "
                         f"one Jacobian and one step take {len(names) + 1} evaluations")
    base_params = resolve_params(base)
    for corner in (lo, hi):  # names known and the whole box valid (walls thinner than their sections)
        resolve_params(base=dict(base_params, **{n: float(v) for n, v in zip(names, corner)}))
    for derived in DERIVED_SIDES:
        base_params[derived] = None
    fitted, left_out = fit_targets()
    from scipy.stats import qmc  # here, not at import: scipy.stats costs ~1 s to import

    started = time.perf_counter()
    with progress_bar(total=settings.budget, desc="fit-inertia", unit="model", enabled=progress) as bar:
        run = _Evaluator(names, lo, hi, base_params, fitted, settings, executor, bar)
        sample = qmc.Sobol(len(names), scramble=True, seed=settings.seed).random(settings.sobol)
        errors = run(sample)
        costs = np.array([0.5 * float(r @ r) for r in dead_zone_residual(errors, DEAD_ZONE)])
        best = None
        for index in np.argsort(costs, kind="stable")[: settings.starts]:
            result = broyden_lm(run, sample[index], errors[index], dead_zone=DEAD_ZONE, stop=STOP_AT,
                                max_evaluations=settings.max_evaluations)
            if best is None or result.cost < best.cost:
                best = result
            bar.set_postfix(cost=f"{best.cost:.4g}")
            if result.converged:
                break
        bar.total = bar.n  # the fit ended within its budget: the bar ends full
        bar.refresh()
    params = run.params(best.u)
    maps = _maps(resolve_params(base=dict(base_params, **params)), settings.report_grid)
    excess = jz_excess_c_over_b(maps)
    return FitReport(params, {n: (float(a), float(b)) for n, a, b in zip(names, lo, hi)}, settings,
                     compare_maps(maps, baseline="A"), best.cost, float(costs.min()), run.evaluations, run.failed,
                     best.converged, tuple(t.name for t in fitted), tuple(t.name for t in left_out),
                     (float(excess.min()), float(excess.max())), time.perf_counter() - started)
