"""Which parameters a set of calibration targets can determine.

The *scaled sensitivity matrix* ``S[i, j] = d r_i / d ln p_j`` holds the change of each
residual ``r_i = (model_i - target_i) / uncertainty_i`` per relative change of each
parameter: targets scaled by their uncertainties, parameters by their own size. In the
linearised problem around the optimum, ``S^T S`` is the information matrix and its
inverse the covariance of ``ln p`` (a target's uncertainty being one standard
deviation), so:

* ``relative_std[j] = sqrt(C[j, j])`` is the parameter's 1-sigma relative uncertainty
  (0.1 = +-10 %); ``correlation`` is ``C`` normalised;
* a parameter whose column of S is (numerically) zero has **no effect** on the targets;
* a small singular value ``s_k`` with right singular vector ``v_k`` is a **trade-off**:
  moving ``ln p`` by ``v_k / s_k`` changes the residuals by one uncertainty only, so only
  the combinations orthogonal to ``v_k`` are determined;
* a parameter is **undetermined** when it has no effect or its ``relative_std`` exceeds
  ``max_relative_std`` (default 1: the data cannot tell it within a factor of e).

``C = V diag(1/s^2) V^T`` is formed from the SVD so that a rank-deficient S gives infinite
standard deviations (and correlations of +-1 along the null space), never a silent number.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import InputError

__all__ = ["DEFAULT_MAX_RELATIVE_STD", "NO_EFFECT_TOL", "RANK_TOL", "Identifiability", "analyse_sensitivity"]

#: A parameter is undetermined beyond this 1-sigma relative uncertainty (a factor of e).
DEFAULT_MAX_RELATIVE_STD = 1.0
#: A column of S below this norm (or below ``RANK_TOL`` times the largest column) has no
#: effect: a factor-e change of the parameter moves the targets by less than a millionth
#: of their uncertainties.
NO_EFFECT_TOL = 1e-6
#: Singular values below this fraction of the largest are taken as zero (finite
#: differences with steps of 1e-4 in ln p and a smooth model resolve ~1e-8).
RANK_TOL = 1e-7
#: A parameter takes part in a trade-off when its component in v_k is at least this.
_COMPONENT = 0.2


@dataclass(frozen=True)
class Identifiability:
    """Identifiability of parameters from targets at one point.

    Attributes:
        names: Parameter names (columns of S).
        residual_labels: One label per row of S (a target, or ``"series y"`` for samples).
        sensitivity: S, shape (residuals, parameters) [1 per unit ln p].
        singular_values: Of S, descending.
        condition_number: ``s_max / s_min`` (inf when rank-deficient).
        rank: Numerical rank (singular values above ``RANK_TOL * s_max``).
        relative_std: 1-sigma relative uncertainty of each parameter (inf: undetermined).
        correlation: Correlation matrix of ``ln p`` (between two parameters of infinite std:
            that of the null space; between a finite and an infinite one: 0).
        no_effect: Names of the parameters with no effect on the targets.
        trade_offs: Poorly determined directions: ``{"std": 1/s_k, "direction": {name: v_jk}}``.
        undetermined: Names the targets cannot determine (no effect, or relative_std
            above ``max_relative_std``).
        max_relative_std: The threshold used.
    """

    names: tuple
    residual_labels: tuple = field(repr=False)
    sensitivity: np.ndarray = field(repr=False)
    singular_values: np.ndarray
    condition_number: float
    rank: int
    relative_std: np.ndarray
    correlation: np.ndarray = field(repr=False)
    no_effect: tuple
    trade_offs: tuple
    undetermined: tuple
    max_relative_std: float

    @property
    def determined(self) -> tuple:
        """Names the targets determine."""
        return tuple(n for n in self.names if n not in self.undetermined)

    def explain(self) -> list[str]:
        """One sentence per finding (empty when every parameter is determined)."""
        lines = []
        if self.no_effect:
            lines.append(f"{', '.join(self.no_effect)} {'has' if len(self.no_effect) == 1 else 'have'} no effect on the targets "
                         "(zero sensitivity): they cannot be calibrated from them")
        rows = self.sensitivity.shape[0]
        if len(self.names) > rows:
            lines.append(f"{rows} target value(s) cannot determine {len(self.names)} parameters: at most {rows} combination(s)")
        for trade in self.trade_offs:
            combo = " ".join(f"{v:+.2f} ln {n}" for n, v in trade["direction"].items())
            if np.isfinite(trade["std"]):
                lines.append(f"trade-off: a change of {trade['std']:.3g} along {combo} moves the targets by one uncertainty "
                             "only: just the orthogonal combinations are determined")
            else:
                lines.append(f"trade-off: along {combo} the targets do not change (a null direction): "
                             "just the orthogonal combinations are determined")
        for name, std in zip(self.names, self.relative_std):
            if name in self.undetermined and name not in self.no_effect:
                lines.append(f"{name} is undetermined: 1-sigma relative uncertainty "
                             f"{'infinite' if not np.isfinite(std) else f'{std:.3g}'} > {self.max_relative_std:g}")
        return lines

    def to_dict(self) -> dict:
        """JSON-ready summary (infinite values as null)."""
        def finite(v):
            return float(v) if np.isfinite(v) else None

        return {
            "parameters": list(self.names),
            "singular_values": [float(s) for s in self.singular_values],
            "condition_number": finite(self.condition_number),
            "rank": self.rank,
            "relative_std": {n: finite(s) for n, s in zip(self.names, self.relative_std)},
            "correlation": [[finite(c) for c in row] for row in self.correlation],
            "no_effect": list(self.no_effect),
            "trade_offs": [{"std_ln_p": finite(t["std"]), "direction": t["direction"]} for t in self.trade_offs],
            "undetermined": list(self.undetermined),
            "determined": list(self.determined),
            "max_relative_std": self.max_relative_std,
            "sensitivity_rows": list(self.residual_labels),
            "sensitivity": [[float(v) for v in row] for row in self.sensitivity] if self.sensitivity.shape[0] <= 50 else None,
            "findings": self.explain(),
        }


def analyse_sensitivity(sensitivity, names, residual_labels=None, *,
                        max_relative_std: float = DEFAULT_MAX_RELATIVE_STD) -> Identifiability:
    """Identifiability from a scaled sensitivity matrix (see the module docstring).

    Args:
        sensitivity: S, shape (residuals, parameters): d residual / d ln p, residuals
            already divided by their uncertainties.
        names: Parameter names, one per column.
        residual_labels: One label per row (default ``r0, r1, ...``).
        max_relative_std: Threshold of "undetermined" (1-sigma relative uncertainty).

    Raises:
        InputError: shapes that do not match, non-finite entries, a bad threshold.
    """
    S = np.asarray(sensitivity, float)
    names = tuple(names)
    if S.ndim != 2 or S.shape[1] != len(names) or S.shape[0] == 0:
        raise InputError(f"sensitivity must be (residuals, {len(names)}) for parameters {list(names)}; got shape {S.shape}")
    if not np.all(np.isfinite(S)):
        raise InputError("sensitivity holds NaN or infinite entries: a model evaluation failed near the point")
    if not (np.isfinite(max_relative_std) and max_relative_std > 0):
        raise InputError(f"max_relative_std = {max_relative_std!r} must be finite and > 0")
    labels = tuple(residual_labels) if residual_labels is not None else tuple(f"r{i}" for i in range(S.shape[0]))
    n = len(names)
    # V must be n x n (the null directions too); U is never needed: with many residuals
    # (a series) the thin SVD of the n x n triangular factor of S gives the same s and V
    small = S if S.shape[0] <= n else np.linalg.qr(S, mode="r")
    _, s, vt = np.linalg.svd(small, full_matrices=True)
    values = np.zeros(n)
    values[: s.size] = s  # more parameters than residuals: the missing singular values are 0
    v = vt.T
    s_max = float(values.max()) if n else 0.0
    zero = values <= RANK_TOL * s_max if s_max > 0 else np.ones(n, bool)
    rank = int(np.count_nonzero(~zero))
    condition = float(s_max / values.min()) if n and values.min() > 0 and not zero.any() else float("inf")
    kept, null = v[:, ~zero], v[:, zero]
    covariance = kept @ np.diag(1.0 / values[~zero] ** 2) @ kept.T  # the finite part of C
    null_weight = np.sum(null**2, axis=1)  # how much of each parameter lies in the null space
    infinite = null_weight > 1e-12
    std = np.where(infinite, np.inf, np.sqrt(np.clip(np.diag(covariance), 0.0, None)))
    correlation = np.zeros((n, n))
    gram = null @ null.T
    for i in range(n):
        for j in range(n):
            if i == j:
                correlation[i, j] = 1.0
            elif infinite[i] and infinite[j]:  # both dominated by the null space
                correlation[i, j] = gram[i, j] / np.sqrt(gram[i, i] * gram[j, j])
            elif not infinite[i] and not infinite[j] and std[i] > 0 and std[j] > 0:
                correlation[i, j] = covariance[i, j] / (std[i] * std[j])
    column = np.linalg.norm(S, axis=0)
    negligible = max(NO_EFFECT_TOL, RANK_TOL * float(column.max()))
    no_effect = tuple(name for name, c in zip(names, column) if c <= negligible)
    trade_offs = []
    for k in np.argsort(values):
        std_k = float("inf") if zero[k] else 1.0 / values[k]
        if std_k <= max_relative_std:
            continue
        direction = {name: round(float(v[j, k]), 4) for j, name in enumerate(names)
                     if abs(v[j, k]) >= _COMPONENT and name not in no_effect}
        if len(direction) >= 2:
            trade_offs.append({"std": std_k, "direction": direction})
    undetermined = tuple(name for name, sd in zip(names, std) if name in no_effect or not sd <= max_relative_std)
    return Identifiability(names, labels, S, values, condition, rank, std, correlation, no_effect, tuple(trade_offs),
                           undetermined, float(max_relative_std))
