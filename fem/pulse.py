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

The searches run on many responses at once (:func:`pulse_metrics`, :func:`pulse_peaks`: a map's
grid row; :mod:`fem.pulse_search`), one response's metrics being the searches on it alone.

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
from .pulse_search import Lanes, attenuation_times, peaks

__all__ = ["PulseMetrics", "PulseResponse", "pulse_metrics", "pulse_peaks", "rectangular_pulse_response"]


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
    @cached_property
    def _fastest_rates(self) -> FloatArray:
        """``√|d| + σ`` of every mode [1/s]: how fast each mode's basis functions change (the sampling step's)."""
        rates: FloatArray = np.sqrt(np.abs(self.d_rad2_s2)) + self.sigma_per_s
        return rates

    def peak(self, output: int = 0) -> tuple[float, float, float]:
        """``(max |x|, its time after the end of the pulse [s], bound)`` of one output after the
        pulse; the all-mode peak lies within ``bound`` of ``max |x|`` (truncation and search)."""
        return pulse_peaks([self], self._check_output(output))[0]

    def _check_output(self, output: object) -> int:
        if not isinstance(output, (int, np.integer)) or isinstance(output, bool) or not 0 <= output < len(self.outputs):
            raise FEMInputError(f"output {output!r} must be an index in 0..{len(self.outputs) - 1}.")
        if not (self.sigma_per_s > 0).all():
            raise FEMInputError("every mode needs damping (alpha > 0 or beta > 0) for a residual-vibration peak and "
                                "attenuation time over an unbounded record.")
        return int(output)

    def metrics(self, output: int = 0, *, threshold_ratio: float = 0.05, threshold_m: float | None = None) -> PulseMetrics:
        """Residual-vibration metrics of output ``output`` (an index into :attr:`outputs`;
        :func:`pulse_metrics` of this response alone).

        Args:
            output: Index into :attr:`outputs`.
            threshold_ratio: Attenuation threshold, a fraction in (0, 1) of the peak
                (ignored if ``threshold_m`` is given).
            threshold_m: Absolute attenuation threshold [m, or rad], > 0, optional.

        Raises:
            FEMInputError: On a bad index or threshold, or an undamped mode (its residual
                vibration never ends).
        """
        return pulse_metrics([self], output, threshold_ratio=threshold_ratio, threshold_m=threshold_m)[0]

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


def _lanes(responses: Sequence[PulseResponse], k: int) -> Lanes:
    """Output ``k`` of each response as a lane of :mod:`fem.pulse_search` (modes padded with copies
    of the last, with zero coefficients and envelope weights: they add exact zeros)."""
    m = max(r.n_modes for r in responses)
    j = max(r._position_decay.shape[1] for r in responses)

    def padded(x: FloatArray, size: int, fill: float | None) -> FloatArray:
        """``x`` (..., n) padded along its last axis to ``size`` with ``fill`` (None: its last entry)."""
        missing = size - x.shape[-1]
        if missing == 0:
            return x
        pad = np.repeat(x[..., -1:], missing, axis=-1) if fill is None else np.full((*x.shape[:-1], missing), fill)
        return np.concatenate([x, pad], axis=-1)

    rows = []
    for r in responses:
        coefficients, envelopes = r._coefficients, r._envelope_terms
        decay = r._position_decay[:, :, 0]
        rows.append((padded(r.sigma_per_s, m, None), padded(r.d_rad2_s2, m, None),
                     padded(np.array([a[k] for a, _ in coefficients]), m, 0.0), padded(np.array([b[k] for _, b in coefficients]), m, 0.0),
                     padded(np.array([w[k] for w, _ in envelopes]), m, 0.0), padded(envelopes[0][1], m, None),
                     padded(r._fastest_rates, m, None), padded(decay[0], j, 0.0), padded(decay[1], j, 0.0), r._truncation_scale[k]))
    return Lanes(*(np.array(column) for column in zip(*rows)))


def pulse_peaks(responses: Sequence[PulseResponse], output: int = 0) -> list[tuple[float, float, float]]:
    """:meth:`PulseResponse.peak` of output ``output`` of every response (the searches of all of
    them at once: :mod:`fem.pulse_search`), ``(max |x|, its time after the pulse [s], bound)`` each.

    Raises:
        FEMInputError: On a bad index, an undamped mode, or a response too lightly damped to bound.
    """
    if len(responses) == 0:
        return []
    k = responses[0]._check_output(output)
    for r in responses[1:]:
        r._check_output(k)
    peak, where, bound = peaks(_lanes(responses, k))
    return [(float(p), float(w), float(b)) for p, w, b in zip(peak, where, bound)]


def pulse_metrics(responses: Sequence[PulseResponse], output: int = 0, *, threshold_ratio: float = 0.05,
                  threshold_m: float | None = None) -> list[PulseMetrics]:
    """:meth:`PulseResponse.metrics` of output ``output`` of every response: the peak and
    attenuation searches of all of them at once (:mod:`fem.pulse_search`: the same algorithms,
    numpy calls over the responses instead of per response -- a map's grid row at a time).

    Raises:
        FEMInputError: On a bad index or threshold, or an undamped mode (its residual vibration never ends).
    """
    ratio: float | None = None
    if threshold_m is not None:
        absolute = positive(threshold_m, "threshold_m", "m")
    else:
        ratio = positive(threshold_ratio, "threshold_ratio", "(fraction of the peak)")
        if ratio >= 1.0:
            raise FEMInputError(f"threshold_ratio = {threshold_ratio!r} must be < 1 (a fraction of the peak).")
    if len(responses) == 0:
        return []
    k = responses[0]._check_output(output)
    for r in responses[1:]:
        r._check_output(k)
    lanes = _lanes(responses, k)
    peak, where, bound = peaks(lanes)
    threshold = np.full(lanes.size, absolute) if ratio is None else ratio * peak
    attenuation = attenuation_times(lanes, threshold)
    out = []
    for i, r in enumerate(responses):
        mode, frequency = r._dominant(k)
        out.append(PulseMetrics(
            output=r.outputs[k], max_amplitude_m=float(peak[i]), time_of_max_s=r.duration_s + float(where[i]),
            peak_bound_m=float(bound[i]), dominant_mode=mode, dominant_frequency_hz=frequency,
            period_s=1.0 / frequency if frequency > 0 else math.nan, threshold_ratio=ratio, threshold_m=float(threshold[i]),
            attenuation_time_s=float(attenuation[i]), threshold_kind="relative" if ratio is not None else "absolute",
        ))
    return out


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
