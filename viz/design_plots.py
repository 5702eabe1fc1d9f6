"""Figures of a design search: the Pareto front with the paper's configurations on the same axes."""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["plot_design_front"]


def plot_design_front(evaluations, front, references, objectives, *, knee=None, fig=None):
    """The front in every pair of objectives: all feasible evaluations (grey), the Pareto set
    (blue; one colour per configuration when the search varied it), the knee (star) and the
    reference designs (the paper's A-D, labelled).

    Args:
        evaluations: Every logged :class:`~cmrobot.design.evaluate.Evaluation`.
        front: The Pareto set (evaluations).
        references: ``{label: Evaluation}`` of the reference designs (penalised ones skipped).
        objectives: The objective names (:data:`cmrobot.design.evaluate.OBJECTIVES`), units in the names.
        knee: The knee evaluation (or None).
        fig: A matplotlib figure (new one when omitted).

    Returns:
        The figure (one panel per pair of objectives).
    """
    import matplotlib.pyplot as plt

    from cmrobot.design.evaluate import OBJECTIVES

    pairs = list(itertools.combinations(objectives, 2))
    columns = min(3, len(pairs))
    rows = -(-len(pairs) // columns)
    if fig is None:
        fig = plt.figure(figsize=(4.2 * columns, 3.6 * rows), constrained_layout=True)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    feasible = [e for e in evaluations if e.feasible]
    configs = sorted({e.config for e in evaluations})

    def values(items, name):
        return np.array([e.objectives[name] for e in items], dtype=float)

    for ax, (a, b) in zip(axes, pairs):
        ax.scatter(values(feasible, a), values(feasible, b), s=6, color="0.75", label="feasible evaluations")
        if len(configs) == 1:
            ax.scatter(values(front, a), values(front, b), s=14, color="tab:blue", label="Pareto set")
        for k, config in enumerate(configs if len(configs) > 1 else ()):
            mine = [e for e in front if e.config == config]
            if not mine:  # no design of this configuration on the front: no legend entry for it
                continue
            ax.scatter(values(mine, a), values(mine, b), s=14, color=f"C{k}", label=f"Pareto set, configuration {config}")
        if knee is not None:
            ax.scatter([knee.objectives[a]], [knee.objectives[b]], marker="*", s=160, color="tab:red", label="knee", zorder=3)
        for label, ref in references.items():
            if ref.error:
                continue
            ax.scatter([ref.objectives[a]], [ref.objectives[b]], marker="s", s=36, color="black", zorder=3)
            ax.annotate(label, (ref.objectives[a], ref.objectives[b]), textcoords="offset points", xytext=(4, 4), fontsize=9)
        for setter, name in ((ax.set_xlabel, a), (ax.set_ylabel, b)):
            o = OBJECTIVES[name]
            setter(f"{name} [{o.unit}] ({'max' if o.sense > 0 else 'min'})", fontsize=8)
    for ax in axes[len(pairs):]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"design search: {len(evaluations)} evaluations, {len(front)} Pareto designs\n"
                 "squares: the paper's A-D (shipped parameters)", fontsize=9)
    return fig
