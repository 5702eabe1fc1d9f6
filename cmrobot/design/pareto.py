"""The Pareto set of logged evaluations and its knee.

Dominance is Deb's constraint-domination: a feasible design dominates every infeasible one,
and among feasible designs ``a`` dominates ``b`` when ``a`` is no worse in every objective
and better in one (objectives in their minimised form, ``-sense * value``). The Pareto set
is therefore the feasible evaluations that no feasible evaluation dominates; the knee is the
member nearest (Euclidean) to the ideal point once each objective is scaled to [0, 1] over
the set.
"""

from __future__ import annotations

import numpy as np

__all__ = ["dominates", "knee_index", "pareto_set"]


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    """True when ``a`` dominates ``b`` (both minimised objective vectors)."""
    return bool(np.all(a <= b) and np.any(a < b))


def _non_dominated(F: np.ndarray) -> np.ndarray:
    """Boolean mask of the rows of ``F`` (minimised) that no other row dominates."""
    keep = np.ones(len(F), dtype=bool)
    for i in range(len(F)):
        no_worse = np.all(F <= F[i], axis=1)
        better = np.any(F < F[i], axis=1)
        keep[i] = not np.any(no_worse & better)
    return keep


def pareto_set(evaluations, objectives) -> list:
    """The feasible evaluations no feasible evaluation dominates, in evaluation order; of
    several with the same objective vector the first evaluated only."""
    feasible = [e for e in evaluations if e.feasible]
    if not feasible:
        return []
    F = np.array([e.minimised(objectives) for e in feasible])
    front = [e for e, keep in zip(feasible, _non_dominated(F)) if keep]
    seen, unique = set(), []
    for e in front:
        key = tuple(e.minimised(objectives).tolist())
        if key not in seen:
            seen.add(key)
            unique.append(e)
    return unique


def knee_index(front, objectives) -> int:
    """Index in ``front`` of the member nearest the ideal point, each objective scaled to
    [0, 1] over the front (an objective constant over the front counts 0)."""
    F = np.array([e.minimised(objectives) for e in front])
    low, span = F.min(axis=0), np.ptp(F, axis=0)
    scaled = (F - low) / np.where(span > 0, span, 1.0)
    return int(np.argmin(np.linalg.norm(scaled, axis=1)))
