"""Time-dependent loads for :func:`fem.transient.simulate`.

A load is a *history* g(t) (force in N, or moment in N·m at a rotational
DOF) applied either at one node DOF (:class:`NodalLoad`) or distributed by a
dimensionless full-DOF shape vector (:class:`VectorLoad`, force = shape ×
g(t)).  :class:`StaticRelease` describes the initial condition "release from
the static deflection under a force", u0 = K⁻¹ F, v0 = 0.

Sampling: the solvers use the load values at the time steps t_n = n·dt.
At a jump located exactly on a sample (within 1e-9·dt) the sample takes the
average of the left and right limits, except at t = 0 where the right limit
is used; with this convention the trapezoidal impulse of the samples of a
rectangular pulse whose ends lie on samples is exactly amplitude × duration.
The modal-exact solver integrates the piecewise-linear interpolation of
these samples exactly; Newmark uses them at the step ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from ._validate import finite, finite_array, integer, non_negative, positive
from .entities import dof_code
from .errors import FEMInputError

__all__ = [
    "HalfSinePulse",
    "History",
    "NodalLoad",
    "RectangularPulse",
    "SampledHistory",
    "StaticRelease",
    "VectorLoad",
]


@dataclass(frozen=True)
class _Pulse:
    """A pulse of amplitude ``amplitude_n`` (N or N·m) from ``start_s`` for ``duration_s`` (s).

    Raises:
        FEMInputError: If the amplitude is not finite, the duration not > 0
            or the start < 0.
    """

    amplitude_n: float
    duration_s: float
    start_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude_n", finite(self.amplitude_n, "pulse amplitude_n", "N"))
        object.__setattr__(self, "duration_s", positive(self.duration_s, "pulse duration_s", "s"))
        object.__setattr__(self, "start_s", non_negative(self.start_s, "pulse start_s", "s"))

    @property
    def end_s(self) -> float:
        """Time (s) after which the load is zero."""
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class RectangularPulse(_Pulse):
    """Constant force ``amplitude_n`` (N or N·m) on [start_s, start_s + duration_s)."""

    def sample(self, t_s: npt.ArrayLike, dt_s: float) -> FloatArray:
        """Load values (N) at the sample times ``t_s`` (jump convention in module doc)."""
        t = np.asarray(t_s, dtype=np.float64)
        eps = 1e-9 * dt_s
        a0, a1 = self.start_s, self.end_s
        g = np.where((t > a0 + eps) & (t < a1 - eps), self.amplitude_n, 0.0)
        on0 = np.abs(t - a0) <= eps
        on1 = np.abs(t - a1) <= eps
        g = np.where(on0, self.amplitude_n if a0 <= eps else 0.5 * self.amplitude_n, g)
        out: FloatArray = np.where(on1, 0.5 * self.amplitude_n, g)
        return out


@dataclass(frozen=True)
class HalfSinePulse(_Pulse):
    """``amplitude_n · sin(π (t − start)/duration)`` on [start, start + duration], else 0 (N)."""

    def sample(self, t_s: npt.ArrayLike, dt_s: float) -> FloatArray:
        """Load values (N) at the sample times ``t_s``."""
        t = np.asarray(t_s, dtype=np.float64)
        x = (t - self.start_s) / self.duration_s
        out: FloatArray = np.where(
            (x >= 0.0) & (x <= 1.0), self.amplitude_n * np.sin(math.pi * np.clip(x, 0, 1)), 0.0
        )
        return out


@dataclass(frozen=True, eq=False)
class SampledHistory:
    """Arbitrary sampled history: values (N) at increasing times (s).

    Linearly interpolated between the given samples and zero outside
    [t_s[0], t_s[-1]].

    Raises:
        FEMInputError: On NaN/inf, mismatched lengths, fewer than two
            samples or non-increasing times.
    """

    t_s: FloatArray
    values_n: FloatArray

    def __post_init__(self) -> None:
        t = finite_array(self.t_s, "SampledHistory t_s", "s")
        v = finite_array(self.values_n, "SampledHistory values_n", "N")
        if t.ndim != 1 or v.shape != t.shape or t.size < 2:
            raise FEMInputError(
                f"SampledHistory needs 1-D t_s and values_n of equal length >= 2, got shapes {t.shape} and {v.shape}."
            )
        dtt = np.diff(t)
        if (dtt <= 0).any():
            i = int(np.flatnonzero(dtt <= 0)[0])
            raise FEMInputError(
                f"SampledHistory t_s must be strictly increasing; t_s[{i}] = {float(t[i])!r} s, t_s[{i + 1}] = {float(t[i + 1])!r} s."
            )
        t.flags.writeable = False
        v.flags.writeable = False
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "values_n", v)

    @property
    def end_s(self) -> float:
        """Time (s) of the last non-zero sample (0 if all zero)."""
        nz = np.flatnonzero(self.values_n != 0.0)
        return float(self.t_s[min(nz[-1] + 1, self.t_s.size - 1)]) if nz.size else 0.0

    def sample(self, t_s: npt.ArrayLike, dt_s: float) -> FloatArray:
        """Load values (N) at the sample times ``t_s`` (linear interpolation)."""
        out: FloatArray = np.interp(np.asarray(t_s, np.float64), self.t_s, self.values_n, left=0.0, right=0.0)
        return out


History = RectangularPulse | HalfSinePulse | SampledHistory


def _check_history(history: Any) -> None:
    if not isinstance(history, (RectangularPulse, HalfSinePulse, SampledHistory)):
        raise FEMInputError(
            f"history must be a RectangularPulse, HalfSinePulse or SampledHistory, got {history!r}."
        )


@dataclass(frozen=True)
class NodalLoad:
    """Force history at one node DOF (``ux``..``uz`` in N, ``rx``..``rz`` in N·m).

    Raises:
        FEMInputError: On an unknown history type, a node that is not an integer >= 0
            or an unknown DOF (whether the node exists is checked by ``simulate``).
    """

    history: History
    node: int
    dof: str | int

    def __post_init__(self) -> None:
        _check_history(self.history)
        integer(self.node, "NodalLoad node")
        dof_code(self.dof)


@dataclass(frozen=True, eq=False)
class VectorLoad:
    """Force history distributed by a full-DOF shape vector: f(t) = shape · g(t).

    ``shape`` has length 6·n_nodes (dimensionless weights; g in N).
    """

    history: History
    shape: FloatArray

    def __post_init__(self) -> None:
        _check_history(self.history)
        s = finite_array(self.shape, "VectorLoad shape", "dimensionless")
        if s.ndim != 1:
            raise FEMInputError(f"VectorLoad shape must be a 1-D full-DOF vector, got shape {s.shape}.")
        s.flags.writeable = False
        object.__setattr__(self, "shape", s)


@dataclass(frozen=True, eq=False)
class StaticRelease:
    """Initial condition: static deflection under a force, released at t = 0.

    Give either ``node``, ``dof`` and ``force_n`` (N or N·m) or a full force
    vector ``vector_n`` (length 6·n_nodes).  The initial displacement is
    u0 = K⁻¹ Tᵀ F, the initial velocity is zero and the force is removed.
    """

    node: int | None = None
    dof: str | int | None = None
    force_n: float | None = None
    vector_n: FloatArray | None = field(default=None)

    def __post_init__(self) -> None:
        point = self.node is not None or self.dof is not None or self.force_n is not None
        if point == (self.vector_n is not None):
            raise FEMInputError("StaticRelease needs either node, dof and force_n, or vector_n (not both).")
        if point:
            if self.node is None or self.dof is None or self.force_n is None:
                raise FEMInputError(
                    f"StaticRelease needs node, dof and force_n together; got node={self.node!r}, "
                    f"dof={self.dof!r}, force_n={self.force_n!r}."
                )
            integer(self.node, "StaticRelease node")
            dof_code(self.dof)
            object.__setattr__(self, "force_n", finite(self.force_n, "StaticRelease force_n", "N"))
        else:
            v = finite_array(self.vector_n, "StaticRelease vector_n", "N or N·m")
            if v.ndim != 1:
                raise FEMInputError(f"StaticRelease vector_n must be a 1-D full-DOF vector, got shape {v.shape}.")
            v.flags.writeable = False
            object.__setattr__(self, "vector_n", v)
