"""Exact modal response to a rectangular force pulse, its residual-vibration metrics and a
bound on the error of truncating the modes.

A force ``F`` held at one DOF for ``0 <= t < T`` (then zero) acts on a system at rest with
Rayleigh damping ``C = αM + βK``. In mass-normalised modes every mode is a unit-mass
oscillator ``q̈ + c q̇ + ω² q = φ_l F`` (``c = α + βω²``, ``σ = c/2``, ``d = ω² − σ²``)
whose solution is closed-form: during the pulse ``q = F φ_l/ω² + e^{−σt}[a C(t) + b S(t)]``
from rest, and after it a free decay ``e^{−στ}[A C(τ) + B S(τ)]`` (``τ = t − T``) from the
state at the end of the pulse, with ``C = cos √d τ``, ``S = sin(√d τ)/√d`` (``cosh``,
``sinh`` when ``d < 0``; ``1`` and ``τ`` when ``d = 0``). An output DOF is the sum over
the modes. Nothing is time-stepped.

After the pulse (the residual vibration) :meth:`PulseResponse.metrics` finds

* the peak ``max |x(τ)|`` over ``τ >= 0``: the response is sampled at a step ``h`` well
  below the period of every mode that matters; the envelope ``E(τ) >= |x(τ)|`` (a sum of
  decaying exponentials) stops the search once no later value can exceed the best, the
  largest samples are refined where ``x' = 0``, and every interval is covered by the
  bound ``|x| <= max(|x_k|, |x_k+1|) + h²/8 · E''(τ_k)``, so that no peak between samples
  is missed;
* the dominant mode (the largest share of ``∫ x² dτ``, the response energy) and its
  damped period ``2π/√d``;
* the attenuation time: the last time ``|x|`` reaches the threshold (``threshold_ratio ×``
  the peak, or an absolute ``threshold_m``), searched backwards from where the envelope
  falls to the threshold (the envelope is evaluated analytically, so the record is as
  long as it needs to be). This is the settling rule of :func:`fem.metrics.settling_time`
  on an unbounded record: |x| stays within the threshold from then on, and the record
  runs any number of periods past it, so the response always settles (tested against
  :func:`~fem.metrics.settling_time` on a long sampled record: the same time to a sample).

**Truncation.** With only the lowest ``m`` modes, the contribution of the others is
bounded (:meth:`PulseResponse.truncation_bound_m`) by
``|F| (1 + D_E(T)) D_x(τ) √(r_oo r_ll)`` after the pulse, where ``r_oo``, ``r_ll`` are the
residual flexibilities at the output and load DOFs (the static flexibility ``K⁻¹`` minus
the part of the computed modes: exact, from one static solve) and ``D_x``, ``D_E`` are
decay factors valid for every mode above ``ω_m``: the free motion of a mode from energy
``E₀`` stays below ``√(2E₀)/ω`` and, for damping ratio ``ζ <= 1/2``, below
``√2 · √(2E₀)/ω · e^{−στ}`` (its energy below ``4E₀ e^{−2στ}``); for ``ζ > 1/2`` the
Lyapunov function ``E + ε q q̇`` with ``ε = min(c, ω²/c)/2`` decays at the rate
``λ = min(c, ω²/c)/3`` and gives ``|q| <= √3 · √(2E₀)/ω · e^{−λτ/2}``. Both ``σ`` and
``λ`` grow with ``ω`` under Rayleigh damping, so the values at ``ω_m`` (and at the
frequency where ``ζ = 1/2``) hold for every omitted mode. The peak of the truncated
response is then within ``peak_bound_m`` of the exact one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from ._validate import finite, finite_array, integer, positive
from .damping import RayleighDamping
from .entities import node_dof_pair, node_dof_pairs
from .errors import FEMInputError
from .modal import ModalResult

__all__ = ["PulseMetrics", "PulseResponse", "rectangular_pulse_response"]

#: Samples per evaluated chunk of the residual vibration.
CHUNK = 256
#: A chunk's basis functions come from their values at every FINE-th sample and at the FINE offsets between.
FINE = 16
#: Sampling: this many samples per period of the fastest mode that matters.
SAMPLES_PER_PERIOD = 16
#: A mode "matters" for the sampling step when its envelope is above this share of the total.
SIGNIFICANT = 1e-4
#: Longest residual window searched [s] before giving up (a nearly undamped response).
MAX_WINDOW_S = 3600.0
#: Halvings of a sampling interval before its maximum is only bounded, not found.
MAX_SPLITS = 6


@dataclass(frozen=True)
class PulseMetrics:
    """Residual-vibration metrics of one output after the pulse (SI; m, or rad).

    Attributes:
        output: ``(node, dof)``.
        max_amplitude_m: ``max |x|`` after the pulse.
        time_of_max_s: Its time from the start of the pulse [s].
        peak_bound_m: The exact (all-mode) peak lies within this of ``max_amplitude_m``
            (mode truncation and the sampled search together).
        dominant_mode: Index of the mode with the largest share of ``∫ x² dτ`` (None if no
            mode oscillates).
        dominant_frequency_hz: Its damped frequency ``√d / 2π`` [Hz].
        period_s: ``1 / dominant_frequency_hz`` [s].
        threshold_ratio: Attenuation threshold relative to the peak (None for an absolute one).
        threshold_m: The threshold: ``threshold_ratio × max_amplitude_m``, or the absolute one.
        attenuation_time_s: Time after the end of the pulse from which ``|x|`` stays within
            the threshold for ever [s] (:func:`fem.metrics.settling_time`'s rule on an
            unbounded record; 0 if it never exceeds it).
        threshold_kind: ``"relative"`` or ``"absolute"``.
    """

    output: tuple[int, str]
    max_amplitude_m: float
    time_of_max_s: float
    peak_bound_m: float
    dominant_mode: int | None
    dominant_frequency_hz: float
    period_s: float
    threshold_ratio: float | None
    threshold_m: float
    attenuation_time_s: float
    threshold_kind: str = "relative"


def _basis(sigma: FloatArray, d: FloatArray, tau: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``e^{−στ} C(τ)`` and ``e^{−στ} S(τ)`` for modes (m,) at times tau (n,): shapes (m, n)."""
    t = np.asarray(tau, float)[None, :]
    under = d > 0.0
    if under.all():  # the usual case: every mode oscillates
        w = np.sqrt(d)[:, None]
        decay = np.exp(-sigma[:, None] * t)
        wt = w * t
        return decay * np.cos(wt), decay * np.sin(wt) / w
    c = np.empty((d.size, t.shape[1]))
    s = np.empty_like(c)
    if under.any():
        c[under], s[under] = _basis(sigma[under], d[under], tau)
    over = d < 0.0
    if over.any():  # e^{-στ} cosh(wτ), e^{-στ} sinh(wτ)/w without overflow or cancellation
        sg, w = sigma[over][:, None], np.sqrt(-d[over])[:, None]
        slow = np.exp(-(sg - w) * t)
        c[over] = 0.5 * (slow + np.exp(-(sg + w) * t))
        s[over] = slow * -np.expm1(-2.0 * w * t) / (2.0 * w)
    critical = d == 0.0
    if critical.any():
        decay = np.exp(-sigma[critical][:, None] * t)
        c[critical], s[critical] = decay, t * decay
    return c, s


def _derivative(sigma: FloatArray, d: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Coefficients of d/dτ of ``e^{−στ}[a C + b S]`` in the same basis."""
    return b - sigma * a, -(sigma * b + d * a)


def _times(value: npt.ArrayLike, name: str, origin: str) -> FloatArray:
    """``value`` (a time or a 1-D array of times, each >= 0 s from ``origin``) as a 1-D float array.

    Raises:
        FEMInputError: On a non-numeric, NaN/inf or out-of-range entry, a negative time or
            an array of more than one dimension (the entry is named).
    """
    t = np.atleast_1d(finite_array(value, name, f"s from {origin}"))
    if t.ndim != 1:
        raise FEMInputError(f"{name} must be a time or a 1-D array of times [s], got shape {t.shape}.")
    negative = np.flatnonzero(t < 0.0)
    if negative.size:
        i = int(negative[0])
        raise FEMInputError(f"{name} must be times >= 0 s from {origin}; entry {i} is {float(t[i])!r}.")
    return t


@dataclass(frozen=True, eq=False)
class PulseResponse:
    """Response of the modes of a system to a rectangular pulse at one DOF (see the module docstring).

    Attributes:
        outputs: ``(node, dof)`` of each output.
        load: ``(node, dof)`` of the force.
        amplitude_n: Force F [N] (or moment [N m]).
        duration_s: Pulse duration T [s].
        damping: Rayleigh damping.
        omega_rad_s: Undamped circular frequency of each mode used [rad/s].
        sigma_per_s: Decay rate ``c/2`` of each mode [1/s].
        d_rad2_s2: ``ω² − σ²`` of each mode [rad²/s²] (> 0: oscillating).
        static_m: During the pulse, the static part ``Σ φ_o φ_l F/ω²`` of each output [m].
        pulse_a, pulse_b: During the pulse, coefficients (n_out, m) of ``e^{−σt} C, e^{−σt} S``.
        free_a, free_b: After the pulse, coefficients (n_out, m) of ``e^{−στ} C, e^{−στ} S``.
        residual_flexibility: ``r`` of each output and (last) of the load DOF [m/N]: the
            static flexibility the omitted modes carry.
        cutoff_rad_s: Every omitted mode is at least this fast (the fastest mode used).
    """

    outputs: tuple[tuple[int, str], ...]
    load: tuple[int, str]
    amplitude_n: float
    duration_s: float
    damping: RayleighDamping
    omega_rad_s: FloatArray = field(repr=False)
    sigma_per_s: FloatArray = field(repr=False)
    d_rad2_s2: FloatArray = field(repr=False)
    static_m: FloatArray = field(repr=False)
    pulse_a: FloatArray = field(repr=False)
    pulse_b: FloatArray = field(repr=False)
    free_a: FloatArray = field(repr=False)
    free_b: FloatArray = field(repr=False)
    residual_flexibility: FloatArray = field(repr=False)
    cutoff_rad_s: float = 0.0

    @property
    def n_modes(self) -> int:
        """Number of modes superposed."""
        return int(self.omega_rad_s.size)

    # -- histories ------------------------------------------------------------------------
    def displacement(self, t_s: npt.ArrayLike) -> FloatArray:
        """Output displacements (n_t, n_out) [m or rad] at times ``t_s`` >= 0 from the start of the pulse.

        Raises:
            FEMInputError: If ``t_s`` is not a time or a 1-D array of finite times >= 0 s.
        """
        t = _times(t_s, "t_s", "the start of the pulse")
        out = np.empty((t.size, len(self.outputs)))
        during = t < self.duration_s
        if during.any():
            c, s = _basis(self.sigma_per_s, self.d_rad2_s2, t[during])
            out[during] = (self.static_m[:, None] + self.pulse_a @ c + self.pulse_b @ s).T
        if (~during).any():
            out[~during] = self._residual(t[~during] - self.duration_s, 0)
        return out

    def residual(self, tau_s: npt.ArrayLike, order: int = 0) -> FloatArray:
        """After the pulse: outputs (n_t, n_out) at ``tau_s`` [s] after its end (``order``: time derivative 0-3).

        Raises:
            FEMInputError: If ``tau_s`` is not a time or a 1-D array of finite times >= 0 s,
                or ``order`` not an integer in 0..3.
        """
        tau = _times(tau_s, "tau_s", "the end of the pulse")
        return self._residual(tau, integer(order, "residual order", maximum=3))

    @cached_property
    def _damped_rad_s(self) -> FloatArray | None:
        """``√d`` of every mode when every mode oscillates (the usual case), else None."""
        d = self.d_rad2_s2
        return np.sqrt(d) if bool((d > 0.0).all()) else None

    def _basis_at(self, tau: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:func:`_basis` of these modes at the 1-D times ``tau`` (the oscillating case without its tests)."""
        w = self._damped_rad_s
        if w is None:
            return _basis(self.sigma_per_s, self.d_rad2_s2, tau)
        t = tau[None, :]
        decay = np.exp(-self.sigma_per_s[:, None] * t)
        wt = w[:, None] * t
        return decay * np.cos(wt), decay * np.sin(wt) / w[:, None]

    def _residual(self, tau_s: npt.ArrayLike, order: int) -> FloatArray:
        a, b = self._coefficients[order]
        c, s = self._basis_at(np.atleast_1d(np.asarray(tau_s, float)))
        x: FloatArray = (a @ c + b @ s).T
        return x

    @cached_property
    def _coefficients(self) -> list[tuple[FloatArray, FloatArray]]:
        """(a, b) of the response and of its first three time derivatives after the pulse."""
        out = [(self.free_a, self.free_b)]
        for _ in range(3):
            out.append(_derivative(self.sigma_per_s, self.d_rad2_s2, *out[-1]))
        return out

    @cached_property
    def _envelope_terms(self) -> list[tuple[FloatArray, FloatArray]]:
        """Per derivative order: (weights (n_out, m), rates (m,)) with ``|d^k x_o/dτ^k| <= Σ_i w_oi e^{−ρ_i τ}``."""
        sigma, d = self.sigma_per_s, self.d_rad2_s2
        under = d > 0
        w = np.sqrt(np.abs(d))
        slow = np.where(under, 1.0, sigma - w)  # d <= 0: e^{-στ}S <= τ e^{-(σ-w)τ} <= 2/(e(σ-w)) e^{-(σ-w)τ/2}
        rates = np.where(under, sigma, 0.5 * slow)
        out: list[tuple[FloatArray, FloatArray]] = []
        for a, b in self._coefficients:
            amp_under = np.sqrt(a**2 + b**2 / np.where(under, d, 1.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                amp_over = np.abs(a) + 2.0 * np.abs(b) / (math.e * slow)
            out.append((np.where(under, amp_under, amp_over), rates))
        return out

    def envelope(self, tau_s: npt.ArrayLike, order: int = 0) -> FloatArray:
        """Upper bound (n_t, n_out), decreasing in τ, of ``|d^k x/dτ^k|`` after the pulse (order 0-3).

        Raises:
            FEMInputError: If ``tau_s`` is not a time or a 1-D array of finite times >= 0 s,
                or ``order`` not an integer in 0..3.
        """
        tau = _times(tau_s, "tau_s", "the end of the pulse")
        return self._envelope(tau, integer(order, "envelope order", maximum=3))

    def _envelope(self, tau_s: npt.ArrayLike, order: int) -> FloatArray:
        weights, rates = self._envelope_terms[order]
        t = np.atleast_1d(np.asarray(tau_s, float))
        bound: FloatArray = (weights @ np.exp(-rates[:, None] * t[None, :])).T
        return bound

    def _envelope_1(self, k: int, order: int, tau: float) -> float:
        weights, rates = self._envelope_terms[order]
        return float(weights[k] @ np.exp(-rates * tau))

    # -- truncation -----------------------------------------------------------------------
    @cached_property
    def _decay_terms(self) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
        """(D_x, D_E) as lists of (prefactor, rate): ``D(t) = min(1, max_j p_j e^{-r_j t})``
        for every mode faster than the cutoff (module docstring)."""
        alpha, beta = self.damping.alpha_per_s, self.damping.beta_s
        wc = self.cutoff_rad_s
        cc = alpha + beta * wc**2
        zeta_c = cc / (2.0 * wc) if wc > 0 else math.inf
        if zeta_c <= 0.5 and (beta == 0.0 or 4.0 * alpha * beta < 1.0):
            # from the cutoff up to w* (zeta <= 1/2): amplitude rate sigma(w_c) = c(w_c)/2
            dx, de = [(math.sqrt(2.0), 0.5 * cc)], [(2.0, 0.5 * cc)]
            if beta > 0.0:  # above w* (zeta > 1/2): the Lyapunov rate lambda(w*) = w*/3
                w_star = (1.0 + math.sqrt(1.0 - 4.0 * alpha * beta)) / (2.0 * beta)
                dx.append((math.sqrt(3.0), w_star / 6.0))
                de.append((math.sqrt(3.0), w_star / 6.0))
            return dx, de
        lam = min(cc, wc**2 / cc) / 3.0 if cc > 0 else 0.0  # every omitted mode by the Lyapunov rate at the cutoff
        return [(math.sqrt(3.0), 0.5 * lam)], [(math.sqrt(3.0), 0.5 * lam)]

    @staticmethod
    def _decay(terms: list[tuple[float, float]], t: FloatArray) -> FloatArray:
        return PulseResponse._decay_of(np.array(terms).T[:, :, None], t)

    @staticmethod
    def _decay_of(terms: FloatArray, t: FloatArray) -> FloatArray:
        """``D(t)`` of terms ``(prefactors, rates)``, each (n_terms, 1): every term at every time in one product."""
        prefactor, rate = terms
        factor: FloatArray = np.minimum(1.0, (prefactor * np.exp(-rate * t[None, :])).max(axis=0))
        return factor

    @cached_property
    def _position_decay(self) -> FloatArray:
        """D_x's terms as :meth:`_decay_of` takes them (the truncation bound is asked at many times)."""
        terms: FloatArray = np.array(self._decay_terms[0], dtype=np.float64).T[:, :, None]
        return terms

    @cached_property
    def _truncation_scale(self) -> FloatArray:
        """|F| (1 + D_E(T)) sqrt(r_oo r_ll) per output [m]."""
        r = np.clip(self.residual_flexibility, 0.0, None)
        end = float(self._decay(self._decay_terms[1], np.array([self.duration_s]))[0])
        scale: FloatArray = abs(self.amplitude_n) * (1.0 + end) * np.sqrt(r[:-1] * r[-1])
        return scale

    def truncation_bound_m(self, tau_s: npt.ArrayLike) -> FloatArray:
        """Bound (n_t, n_out) [m] on |all-mode response − this response| at ``tau_s`` after the pulse.

        Raises:
            FEMInputError: If ``tau_s`` is not a time or a 1-D array of finite times >= 0 s.
        """
        return self._truncation_bound(_times(tau_s, "tau_s", "the end of the pulse"))

    def _truncation_bound(self, tau_s: npt.ArrayLike) -> FloatArray:
        t = np.atleast_1d(np.asarray(tau_s, float))
        return self._decay_of(self._position_decay, t)[:, None] * self._truncation_scale[None, :]

    # -- metrics --------------------------------------------------------------------------
    def _step_s(self, k: int, tau: float = 0.0) -> float:
        """Sampling step [s] for output k: SAMPLES_PER_PERIOD per period of the fastest
        mode whose envelope share at ``tau`` is above SIGNIFICANT."""
        weights, rates = self._envelope_terms[0]
        share = weights[k] * np.exp(-rates * tau)
        fast = self._fastest_rates
        significant = share >= SIGNIFICANT * share.sum()
        rate = float(fast[significant].max()) if significant.any() else float(fast.max())
        return 2.0 * math.pi / (SAMPLES_PER_PERIOD * rate)

    @cached_property
    def _fastest_rates(self) -> FloatArray:
        """``√|d| + σ`` of every mode [1/s]: how fast each mode's basis functions change (the sampling step's)."""
        rates: FloatArray = np.sqrt(np.abs(self.d_rad2_s2)) + self.sigma_per_s
        return rates

    @cached_property
    def _stacked(self) -> tuple[FloatArray, FloatArray]:
        """Coefficients of every derivative order, per output: (n_out, 4, m) twice."""
        return (np.stack([a for a, _ in self._coefficients], axis=1), np.stack([b for _, b in self._coefficients], axis=1))

    def _values(self, k: int, tau: float, orders: int = 3) -> FloatArray:
        """x_k and its first ``orders - 1`` time derivatives at one time ``tau`` after the pulse."""
        a, b = self._stacked
        w = self._damped_rad_s
        if w is None:
            c, s = _basis(self.sigma_per_s, self.d_rad2_s2, np.array([float(tau)]))
            return a[k, :orders] @ c[:, 0] + b[k, :orders] @ s[:, 0]
        decay = np.exp(-self.sigma_per_s * tau)  # _basis at one time, without its arrays of one column
        wt = w * tau
        values: FloatArray = a[k, :orders] @ (decay * np.cos(wt)) + b[k, :orders] @ (decay * np.sin(wt) / w)
        return values

    def _root(self, k: int, order: int, lo: float, hi: float, level: float = 0.0, *,
              ends: tuple[float, float] | None = None) -> float:
        """The root in [lo, hi] (a bracket) of the order-th derivative of x_k (order >= 1) or
        of ``|x_k| - level`` (order 0): Newton steps kept inside the bracket, bisection when
        they would leave it; from the secant point of the function's values at the ends,
        ``ends``, when the caller has them (an error of second order in the bracket's width
        where the midpoint leaves one of first: a Newton step fewer), else from the midpoint."""
        def g(t: float) -> tuple[float, float]:
            v = self._values(k, t, order + 2)
            if order == 0:
                sign = 1.0 if v[0] >= 0 else -1.0
                return sign * v[0] - level, sign * v[1]
            return float(v[order]), float(v[order + 1])

        low = g(lo)[0] if ends is None else ends[0]
        positive_low = low > 0
        xtol = 1e-12 * (hi - lo)  # a time to 1e-12 of the sampling step: far below any use of it
        t = 0.5 * (lo + hi)
        if ends is not None and lo < lo - low * (hi - lo) / (ends[1] - low) < hi:
            t = lo - low * (hi - lo) / (ends[1] - low)
        for _ in range(100):
            value, slope = g(t)
            if value == 0.0:
                return t
            if (value > 0) == positive_low:
                lo = t
            else:
                hi = t
            newton = t - value / slope if slope != 0.0 else math.nan
            if abs(newton - t) <= xtol:  # converged (the step may graze the bracket's end)
                return t
            step = newton if lo < newton < hi else 0.5 * (lo + hi)
            if hi - lo <= xtol:
                return step
            t = step
        return t

    def _sup(self, k: int, lo: float, hi: float, depth: int = 0) -> tuple[float, float, float]:
        """(upper, attained, where) for the supremum of |x_k| on [lo, hi].

        ``attained = |x_k(where)| <= sup <= upper``, with equality when the second
        derivative keeps one sign on the interval (its value at ``lo`` exceeds the interval
        length times the bound on the third derivative): then the first derivative has at
        most one root there. Otherwise the interval is halved, up to MAX_SPLITS times, and
        at the end bounded by the interpolation estimate.
        """
        v_lo, v_hi = self._values(k, lo), self._values(k, hi, 2)
        ends = max((abs(float(v_lo[0])), lo), (abs(float(v_hi[0])), hi))
        if abs(v_lo[2]) > (hi - lo) * self._envelope_1(k, 3, lo):
            if v_lo[1] * v_hi[1] < 0:
                root = self._root(k, 1, lo, hi, ends=(float(v_lo[1]), float(v_hi[1])))
                ends = max(ends, (abs(float(self._values(k, root, 1)[0])), root))
            return ends[0], ends[0], ends[1]
        if depth >= MAX_SPLITS:
            return ends[0] + (hi - lo) ** 2 / 8.0 * self._envelope_1(k, 2, lo), ends[0], ends[1]
        mid = 0.5 * (lo + hi)
        left, right = self._sup(k, lo, mid, depth + 1), self._sup(k, mid, hi, depth + 1)
        best = left if left[1] >= right[1] else right
        return max(left[0], right[0]), best[1], best[2]

    def peak(self, output: int = 0) -> tuple[float, float, float]:
        """``(max |x|, its time after the end of the pulse [s], bound)`` of one output after the
        pulse; the all-mode peak lies within ``bound`` of ``max |x|`` (truncation and search)."""
        k = self._check_output(output)
        starts: list[FloatArray] = []
        steps: list[FloatArray] = []
        refine: list[FloatArray] = []
        truncated: list[FloatArray] = []
        start, best = 0.0, 0.0
        while True:
            h = self._step_s(k, start)  # the fast modes die out: later chunks are sampled coarser
            tau = start + h * np.arange(CHUNK + 1, dtype=np.float64)
            x = np.abs(self._chunk(k, tau, (start, h)))
            pair = np.maximum(x[:-1], x[1:])
            interpolated = pair + h * h / 8.0 * self._envelope(tau[:-1], 2)[:, k]
            starts.append(tau[:-1])
            steps.append(np.full(CHUNK, h))
            refine.append(interpolated)
            truncated.append(self._truncation_bound(tau[:-1])[:, k])  # at each interval's start
            best = max(best, float(x.max()))
            end = float(tau[-1])
            if self._envelope_1(k, 0, end) + float(self._truncation_bound(end)[0, k]) <= best:
                break
            if end > MAX_WINDOW_S:
                raise FEMInputError(f"the response still exceeds its peak after {MAX_WINDOW_S:g} s; the damping is too light to bound it.")
            start = end
        lows, widths = np.concatenate(starts), np.concatenate(steps)
        refined, truncation = np.concatenate(refine), np.concatenate(truncated)
        peak, where, worst = 0.0, 0.0, 0.0
        for i in np.flatnonzero(refined >= best):  # intervals that may hold the maximum
            high, value, at = self._sup(k, float(lows[i]), float(lows[i] + widths[i]))
            if value > peak:
                peak, where = value, at
            worst = max(worst, high + float(truncation[i]))
        others = (refined + truncation)[refined < best]  # intervals below the best sample: bounded, not refined
        worst = max(worst, float(others.max()) if others.size else 0.0)
        return peak, where, max(float(self._truncation_bound(where)[0, k]), worst - peak, 0.0)

    def _uniform_basis(self, start: float, step: float, count: int) -> tuple[FloatArray, FloatArray]:
        """:meth:`_basis_at` at the times ``start + step j``, j < count, from the modes' values at the
        coarse times ``start + FINE step q`` and the fine offsets ``step r`` (j = FINE q + r):
        ``e^{-σ(T+τ)} = e^{-σT} e^{-στ}`` and the angle-addition formulas, so that 2 √count rather
        than count exponentials, cosines and sines are evaluated per mode (as accurate as the direct
        evaluation, whose phase ω t is itself rounded: they differ by ~1e-13 of e^{-σ start} at a
        phase of ~1e4 rad)."""
        w = self._damped_rad_s
        coarse = -(-count // FINE)
        if w is None or coarse < 2:
            return self._basis_at(start + step * np.arange(count, dtype=np.float64))
        fine_t = step * np.arange(FINE, dtype=np.float64)
        coarse_t = start + (FINE * step) * np.arange(coarse, dtype=np.float64)
        sigma, omega = self.sigma_per_s[:, None], w[:, None]
        decay = np.exp(-sigma * coarse_t)[:, :, None] * np.exp(-sigma * fine_t)[:, None, :]
        cos_c, sin_c = np.cos(omega * coarse_t)[:, :, None], np.sin(omega * coarse_t)[:, :, None]
        cos_f, sin_f = np.cos(omega * fine_t)[:, None, :], np.sin(omega * fine_t)[:, None, :]
        c = (decay * (cos_c * cos_f - sin_c * sin_f)).reshape(w.size, -1)[:, :count]
        s = (decay * (sin_c * cos_f + cos_c * sin_f)).reshape(w.size, -1)[:, :count] / omega
        return c, s

    def _chunk(self, k: int, tau: FloatArray, uniform: tuple[float, float] | None = None) -> FloatArray:
        """x_k at the times ``tau`` (``uniform``: ``(start, step)`` when ``tau = start + step j``)."""
        a, b = self._coefficients[0]
        c, s = self._basis_at(tau) if uniform is None else self._uniform_basis(*uniform, tau.size)
        x: FloatArray = a[k] @ c + b[k] @ s
        return x

    def _check_output(self, output: object) -> int:
        if not isinstance(output, (int, np.integer)) or isinstance(output, bool) or not 0 <= output < len(self.outputs):
            raise FEMInputError(f"output {output!r} must be an index in 0..{len(self.outputs) - 1}.")
        if not (self.sigma_per_s > 0).all():
            raise FEMInputError("every mode needs damping (alpha > 0 or beta > 0) for a residual-vibration peak and "
                                "attenuation time over an unbounded record.")
        return int(output)

    def metrics(self, output: int = 0, *, threshold_ratio: float = 0.05, threshold_m: float | None = None) -> PulseMetrics:
        """Residual-vibration metrics of output ``output`` (an index into :attr:`outputs`).

        Args:
            output: Index into :attr:`outputs`.
            threshold_ratio: Attenuation threshold, a fraction in (0, 1) of the peak
                (ignored if ``threshold_m`` is given).
            threshold_m: Absolute attenuation threshold [m, or rad], > 0, optional.

        Raises:
            FEMInputError: On a bad index or threshold, or an undamped mode (its residual
                vibration never ends).
        """
        k = self._check_output(output)
        ratio: float | None = None
        if threshold_m is not None:
            absolute = positive(threshold_m, "threshold_m", "m")
        else:
            ratio = positive(threshold_ratio, "threshold_ratio", "(fraction of the peak)")
            if ratio >= 1.0:
                raise FEMInputError(f"threshold_ratio = {threshold_ratio!r} must be < 1 (a fraction of the peak).")
        peak, where, bound = self.peak(k)
        mode, frequency = self._dominant(k)
        threshold = absolute if ratio is None else ratio * peak
        return PulseMetrics(
            output=self.outputs[k], max_amplitude_m=peak, time_of_max_s=self.duration_s + where, peak_bound_m=bound,
            dominant_mode=mode, dominant_frequency_hz=frequency, period_s=1.0 / frequency if frequency > 0 else math.nan,
            threshold_ratio=ratio, threshold_m=threshold, attenuation_time_s=self._attenuation(k, threshold),
            threshold_kind="relative" if ratio is not None else "absolute",
        )

    def _dominant(self, k: int) -> tuple[int | None, float]:
        """Mode with the largest ∫ x_i² dτ (oscillating modes) and its damped frequency [Hz]."""
        sigma, d = self.sigma_per_s, self.d_rad2_s2
        under = d > 0
        if not under.any():
            return None, math.nan
        w = np.sqrt(np.where(under, d, 1.0))
        a, bw = self.free_a[k], self.free_b[k] / w  # x_i = e^{-στ}(a cos wτ + bw sin wτ)
        q = 4.0 * (sigma**2 + w**2)
        energy = (a**2 * (1 / (4 * sigma) + sigma / q) + bw**2 * (1 / (4 * sigma) - sigma / q) + 2 * a * bw * w / q)
        energy = np.where(under, energy, -np.inf)
        i = int(np.argmax(energy))
        return i, float(w[i] / (2.0 * math.pi))

    def _attenuation(self, k: int, threshold: float) -> float:
        """Last time after the pulse at which |x_k| reaches ``threshold`` (0 if never)."""
        if threshold <= 0.0 or self._envelope_1(k, 0, 0.0) <= threshold:
            return 0.0
        hi = 1.0 / float(self.sigma_per_s.min())
        while self._envelope_1(k, 0, hi) > threshold:
            hi *= 2.0
        lo = 0.0
        for _ in range(200):  # the envelope decreases: bisection to the time it meets the threshold
            mid = 0.5 * (lo + hi)
            if self._envelope_1(k, 0, mid) > threshold:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-6 * hi:  # only a start for the backward search: env(hi) <= threshold holds
                break
        end = hi
        h = self._step_s(k, end)
        while end > 0.0:  # backwards from the envelope time, a chunk at a time
            first = end - h * CHUNK
            tau = np.maximum(end - h * np.arange(CHUNK, -1, -1), 0.0)
            x = np.abs(self._chunk(k, tau, (first, h) if first >= 0.0 else None))
            bounds = np.maximum(x[:-1], x[1:]) + h * h / 8.0 * self._envelope(tau[:-1], 2)[:, k]
            for i in np.flatnonzero(bounds >= threshold)[::-1]:
                lo_i, hi_i = float(tau[i]), float(tau[i + 1])
                high, value, at = self._sup(k, lo_i, hi_i)
                if value >= threshold:  # the last crossing follows the largest value of the interval
                    at_end = abs(float(self._values(k, hi_i, 1)[0]))
                    if at_end >= threshold:
                        return hi_i
                    return self._root(k, 0, at, hi_i, threshold, ends=(value - threshold, at_end - threshold))
                if high >= threshold:  # not resolved after MAX_SPLITS halvings: the interval's end
                    return hi_i
            end = float(tau[0])
        return 0.0


def rectangular_pulse_response(
    modal: ModalResult,
    *,
    load: tuple[int, str | int],
    amplitude_n: float,
    duration_s: float,
    damping: RayleighDamping,
    outputs: Sequence[tuple[int, str | int]],
) -> PulseResponse:
    """The exact response of the modes in ``modal`` to a rectangular pulse (module docstring).

    Args:
        modal: The lowest modes of a system (:func:`fem.modal_analysis`); no zero-frequency mode.
        load: ``(node, dof)`` where the force acts.
        amplitude_n: Force [N] (moment [N m] at a rotational DOF), held for ``duration_s``.
        duration_s: Pulse duration [s], > 0.
        damping: Rayleigh damping.
        outputs: ``(node, dof)`` of the outputs.

    Raises:
        FEMInputError: On bad arguments (a ``modal`` that is not a :class:`~fem.modal.ModalResult`,
            a ``load`` or ``outputs`` item that is not a (node, dof) pair of the system, a
            non-finite amplitude, a duration that is not > 0) or a zero-frequency (rigid-body) mode.
        FEMError: If the system's stiffness is singular (for the residual flexibility).
    """
    if not isinstance(modal, ModalResult):
        raise FEMInputError(f"modal must be a fem.ModalResult (from fem.modal_analysis), got {type(modal).__name__}.")
    F = finite(amplitude_n, "pulse amplitude_n", "N")
    T = positive(duration_s, "pulse duration_s", "s")
    if not isinstance(damping, RayleighDamping):
        raise FEMInputError(f"damping must be a fem.RayleighDamping, got {damping!r}.")
    keys = node_dof_pairs(outputs, "outputs")
    load_key = node_dof_pair(load, "pulse load")
    system = modal.system
    rows = [system.dof_index(n, d) for n, d in (*keys, load_key)]
    lam = np.asarray(modal.eigenvalues_rad2_s2, float)
    if not (lam > 0).all():
        raise FEMInputError(f"mode {int(np.argmin(lam))} has zero frequency (eigenvalue {lam.min():g}); a pulse moves "
                            "a rigid-body mode without bound. Support the structure.")
    shapes = np.asarray(modal.modes_full)[rows]  # (n_out + 1, m)
    phi_out, phi_load = shapes[:-1], shapes[-1]
    omega = np.sqrt(lam)
    c = damping.alpha_per_s + damping.beta_s * lam
    sigma = 0.5 * c
    d = lam - sigma**2
    p = F * phi_load / lam  # static modal displacement under F
    a0, b0 = -p, -sigma * p  # q - p/w^2 from rest: x0 = -p/w^2, v0 = 0
    cT, sT = _basis(sigma, d, np.array([T]))
    qT = p + a0 * cT[:, 0] + b0 * sT[:, 0]
    da, db = _derivative(sigma, d, a0, b0)
    vT = da * cT[:, 0] + db * sT[:, 0]
    A, B = qT, vT + sigma * qT
    flexibility = np.diag(system.flexibility([*keys, load_key]))
    modal_part = (shapes**2 / lam).sum(axis=1)
    return PulseResponse(
        outputs=keys, load=load_key, amplitude_n=F, duration_s=T, damping=damping, omega_rad_s=omega, sigma_per_s=sigma,
        d_rad2_s2=d, static_m=phi_out @ p, pulse_a=phi_out * a0, pulse_b=phi_out * b0, free_a=phi_out * A,
        free_b=phi_out * B, residual_flexibility=flexibility - modal_part, cutoff_rad_s=float(omega.max()),
    )
