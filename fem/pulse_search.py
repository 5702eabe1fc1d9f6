"""The residual-vibration searches of :mod:`fem.pulse` run on many responses at once ("lanes").

A lane is one output of one :class:`~fem.pulse.PulseResponse` (a pose of a map, an output DOF):
its modes' decay rates and damped frequencies, the coefficients of the response and of its
first three time derivatives, the envelope's weights and rates, the truncation bound's terms
(:class:`Lanes`; the modes of lanes with fewer are padded with copies of their last mode with
zero coefficients, which add exact zeros). Every step of the searches -- the sampled chunks,
the Newton iterations, the supremum's refinement, the bisection of the envelope -- is evaluated
for all the lanes that still need it in one numpy call, each lane with its own convergence:
the algorithms (module docstring of :mod:`fem.pulse`) are the same, only the Python calls per
lane are fewer (a grid row of a map: ~40 poses' peaks in the calls one pose's took).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from ._types import BoolArray, FloatArray, IntArray
from .errors import FEMInputError

__all__ = ["Lanes", "attenuation_times", "peaks"]

#: Real or complex arrays (the chunks' phasors).
InexactArray: TypeAlias = npt.NDArray[np.inexact[Any]]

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
class Lanes:
    """Stacked modal data of L lanes (one output of one response each) over m modes.

    Attributes:
        sigma: Decay rates (L, m) [1/s].
        d: ``ω² − σ²`` (L, m) [rad²/s²].
        a, b: Coefficients (L, 4, m) of ``e^{−στ} C`` and ``e^{−στ} S`` of the response and its
            first three derivatives after the pulse.
        env_weights: Envelope weights (L, 4, m) per derivative order; env_rates: their rates (L, m).
        fastest: ``√|d| + σ`` (L, m) [1/s] (the sampling step's).
        decay_prefactor, decay_rate: The truncation's decay terms D_x (L, j), padded with prefactor 0.
        truncation_scale: ``|F| (1 + D_E(T)) √(r_oo r_ll)`` (L,) [m].
    """

    sigma: FloatArray
    d: FloatArray
    a: FloatArray
    b: FloatArray
    env_weights: FloatArray
    env_rates: FloatArray
    fastest: FloatArray
    decay_prefactor: FloatArray
    decay_rate: FloatArray
    truncation_scale: FloatArray

    @property
    def size(self) -> int:
        """Number of lanes."""
        return int(self.sigma.shape[0])

    @property
    def oscillating(self) -> bool:
        """Every mode of every lane oscillates (d > 0): the basis without its other cases."""
        return bool((self.d > 0.0).all())


def _basis(lanes: Lanes, idx: IntArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``e^{−στ} C`` and ``e^{−στ} S`` of the lanes ``idx`` (J,) at times ``t`` (J,) or (J, n):
    shapes (J, m) or (J, m, n)."""
    sigma, d = lanes.sigma[idx], lanes.d[idx]
    if t.ndim == 2:
        sigma, d, t = sigma[:, :, None], d[:, :, None], t[:, None, :]
    else:
        t = t[:, None]
    if lanes.oscillating:
        w = np.sqrt(d)
        decay = np.exp(-sigma * t)
        wt = w * t
        return decay * np.cos(wt), decay * np.sin(wt) / w
    shape = np.broadcast_shapes(sigma.shape, t.shape)
    c, s = np.empty(shape), np.empty(shape)
    sigma, d, t = np.broadcast_to(sigma, shape), np.broadcast_to(d, shape), np.broadcast_to(t, shape)
    under, over, critical = d > 0.0, d < 0.0, d == 0.0
    w = np.sqrt(d[under])
    decay = np.exp(-sigma[under] * t[under])
    c[under], s[under] = decay * np.cos(w * t[under]), decay * np.sin(w * t[under]) / w
    sg, w, tt = sigma[over], np.sqrt(-d[over]), t[over]  # e^{-στ} cosh, sinh/w without overflow or cancellation
    slow = np.exp(-(sg - w) * tt)
    c[over], s[over] = 0.5 * (slow + np.exp(-(sg + w) * tt)), slow * -np.expm1(-2.0 * w * tt) / (2.0 * w)
    decay = np.exp(-sigma[critical] * t[critical])
    c[critical], s[critical] = decay, t[critical] * decay
    return c, s


def values(lanes: Lanes, idx: IntArray, t: FloatArray) -> FloatArray:
    """x and its first three derivatives of the lanes ``idx`` at one time each ``t``: (J, 4)."""
    c, s = _basis(lanes, idx, t)
    out: FloatArray = np.einsum("jom,jm->jo", lanes.a[idx], c) + np.einsum("jom,jm->jo", lanes.b[idx], s)
    return out


def envelope(lanes: Lanes, idx: IntArray, order: int, t: FloatArray) -> FloatArray:
    """The envelope of the order-th derivative of the lanes ``idx`` at ``t`` (J,) or (J, n)."""
    weights, rates = lanes.env_weights[idx, order], lanes.env_rates[idx]
    if t.ndim == 2:
        bound: FloatArray = np.einsum("jm,jmn->jn", weights, np.exp(-rates[:, :, None] * t[:, None, :]))
        return bound
    out: FloatArray = np.einsum("jm,jm->j", weights, np.exp(-rates * t[:, None]))
    return out


def truncation(lanes: Lanes, idx: IntArray, t: FloatArray) -> FloatArray:
    """The truncation bound of the lanes ``idx`` at ``t`` (J,) or (J, n) [m]."""
    p, r = lanes.decay_prefactor[idx], lanes.decay_rate[idx]
    if t.ndim == 2:
        factor = np.minimum(1.0, (p[:, :, None] * np.exp(-r[:, :, None] * t[:, None, :])).max(axis=1))
        bound: FloatArray = factor * lanes.truncation_scale[idx, None]
        return bound
    out: FloatArray = np.minimum(1.0, (p * np.exp(-r * t[:, None])).max(axis=1)) * lanes.truncation_scale[idx]
    return out


def step(lanes: Lanes, idx: IntArray, tau: FloatArray) -> FloatArray:
    """Sampling step [s] of the lanes ``idx`` at ``tau``: SAMPLES_PER_PERIOD per period of the
    fastest mode whose envelope share there is above SIGNIFICANT (of all modes if none is)."""
    share = lanes.env_weights[idx, 0] * np.exp(-lanes.env_rates[idx] * tau[:, None])
    fast = lanes.fastest[idx]
    significant = share >= SIGNIFICANT * share.sum(axis=1, keepdims=True)
    rate = np.where(significant.any(axis=1), np.where(significant, fast, -np.inf).max(axis=1), fast.max(axis=1))
    out: FloatArray = 2.0 * math.pi / (SAMPLES_PER_PERIOD * rate)
    return out


def _sampled(weights: InexactArray, rates: InexactArray, start: FloatArray, h: FloatArray, n: int) -> InexactArray:
    """``Σ_m w_m e^{r_m t}`` of each lane (rows of ``weights``, ``rates``: (J, m), real or complex) at its
    times ``t = start + h j``, j < n: the exponentials at every FINE-th time and at the FINE offsets
    between, multiplied (``e^{r (T + τ)} = e^{r T} e^{r τ}``) and summed over the modes in one batched
    product: 2 √n rather than n exponentials per mode (as accurate as the direct form, whose phase
    ω t is itself rounded)."""
    coarse = -(-n // FINE)
    steps = np.arange(max(coarse, FINE), dtype=np.float64)
    at_coarse = np.exp(rates[:, :, None] * (start[:, None, None] + (FINE * h)[:, None, None] * steps[None, None, :coarse]))
    at_fine = np.exp(rates[:, :, None] * (h[:, None, None] * steps[None, None, :FINE]))
    out = np.matmul(np.swapaxes(weights[:, :, None] * at_coarse, 1, 2), at_fine)  # (J, coarse, FINE)
    sampled: InexactArray = out.reshape(out.shape[0], out.shape[1] * out.shape[2])[:, :n]
    return sampled


def chunk(lanes: Lanes, idx: IntArray, start: FloatArray, h: FloatArray, tau: FloatArray, uniform: BoolArray) -> FloatArray:
    """x of the lanes ``idx`` at their times ``tau`` (J, n); where ``uniform``, ``tau = start + h j``
    and x is :func:`_sampled` (``x = Re Σ (a − i b/√d) e^{(−σ + i√d) τ}`` when every mode oscillates)."""
    out = np.empty(tau.shape)
    fast = uniform & lanes.oscillating
    if fast.any():
        j = idx[fast]
        w = np.sqrt(lanes.d[j])
        out[fast] = _sampled(lanes.a[j, 0] - 1j * lanes.b[j, 0] / w, -lanes.sigma[j] + 1j * w, start[fast], h[fast], tau.shape[1]).real
    if (~fast).any():
        j = idx[~fast]
        c, s = _basis(lanes, j, tau[~fast])
        out[~fast] = np.einsum("jm,jmn->jn", lanes.a[j, 0], c) + np.einsum("jm,jmn->jn", lanes.b[j, 0], s)
    return out


def sampled_envelope(lanes: Lanes, idx: IntArray, order: int, start: FloatArray, h: FloatArray, n: int) -> FloatArray:
    """:func:`envelope` of the order-th derivative at the times ``start + h j``, j < n (J, n), as :func:`_sampled`."""
    return np.asarray(_sampled(lanes.env_weights[idx, order], -lanes.env_rates[idx], start, h, n), dtype=np.float64)


def roots(lanes: Lanes, idx: IntArray, order: int, lo: FloatArray, hi: FloatArray, low: FloatArray, high: FloatArray,
          level: FloatArray | float = 0.0) -> FloatArray:
    """The root in each bracket [lo, hi] of the order-th derivative of x (order >= 1) or of
    ``|x| - level`` (order 0), whose values at the ends are ``low``, ``high``: Newton steps from
    the secant point, kept inside the bracket, bisection when they would leave it; each lane
    to 1e-12 of its bracket's width."""
    lo, hi = lo.astype(float, copy=True), hi.astype(float, copy=True)
    level = np.broadcast_to(np.asarray(level, float), lo.shape)
    positive_low = low > 0
    xtol = 1e-12 * (hi - lo)  # a time to 1e-12 of the sampling step: far below any use of it
    t = 0.5 * (lo + hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        secant = lo - low * (hi - lo) / (high - low)
    t = np.where((lo < secant) & (secant < hi), secant, t)
    out: FloatArray = t.copy()
    active = np.arange(lo.size)
    for _ in range(100):
        if active.size == 0:
            break
        v = values(lanes, idx[active], t[active])
        if order == 0:
            sign = np.where(v[:, 0] >= 0, 1.0, -1.0)
            value, slope = sign * v[:, 0] - level[active], sign * v[:, 1]
        else:
            value, slope = v[:, order], v[:, order + 1]
        ta = t[active]
        out[active] = ta
        done = value == 0.0
        same = (value > 0) == positive_low[active]
        lo[active] = np.where(same, ta, lo[active])
        hi[active] = np.where(same, hi[active], ta)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = np.where(slope != 0.0, ta - value / slope, np.nan)
        done |= np.abs(newton - ta) <= xtol[active]  # converged (the step may graze the bracket's end)
        la, ha = lo[active], hi[active]
        stepped = np.where((la < newton) & (newton < ha), newton, 0.5 * (la + ha))
        narrow = ~done & (ha - la <= xtol[active])
        out[active[narrow]] = stepped[narrow]
        done |= narrow
        t[active] = stepped
        active = active[~done]
    return out


def sups(lanes: Lanes, idx: IntArray, lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(upper, attained, where) of the supremum of |x| on each interval [lo, hi] of the lanes ``idx``.

    ``attained = |x(where)| <= sup <= upper``, with equality when the second derivative keeps
    one sign on the interval (its value at ``lo`` exceeds the interval length times the bound on
    the third derivative): then the first derivative has at most one root there. Otherwise the
    interval is halved, up to MAX_SPLITS times, and at the end bounded by the interpolation
    estimate; of equal values the leftmost piece's counts.
    """
    n = lo.size
    job = np.arange(n)
    leaves: list[tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray]] = []
    a, b, lane = lo.astype(float), hi.astype(float), idx
    for depth in range(MAX_SPLITS + 1):
        if job.size == 0:
            break
        v_lo, v_hi = values(lanes, lane, a), values(lanes, lane, b)
        x_lo, x_hi = np.abs(v_lo[:, 0]), np.abs(v_hi[:, 0])
        take_hi = x_hi >= x_lo  # max((|x(lo)|, lo), (|x(hi)|, hi))
        best, where = np.where(take_hi, x_hi, x_lo), np.where(take_hi, b, a)
        resolved = np.abs(v_lo[:, 2]) > (b - a) * envelope(lanes, lane, 3, a)
        upper = best.copy()
        turning = np.flatnonzero(resolved & (v_lo[:, 1] * v_hi[:, 1] < 0))
        if turning.size:
            r = roots(lanes, lane[turning], 1, a[turning], b[turning], v_lo[turning, 1], v_hi[turning, 1])
            x_r = np.abs(values(lanes, lane[turning], r)[:, 0])
            better = (x_r > best[turning]) | ((x_r == best[turning]) & (r > where[turning]))
            best[turning] = np.where(better, x_r, best[turning])
            where[turning] = np.where(better, r, where[turning])
            upper[turning] = best[turning]
        last = depth >= MAX_SPLITS
        if last:
            upper = np.where(resolved, upper, best + (b - a) ** 2 / 8.0 * envelope(lanes, lane, 2, a))
        kept = resolved | last
        leaves.append((job[kept], a[kept], upper[kept], best[kept], where[kept]))
        split = ~kept
        mid = 0.5 * (a[split] + b[split])
        job, lane = np.repeat(job[split], 2), np.repeat(lane[split], 2)
        a, b = np.column_stack([a[split], mid]).ravel(), np.column_stack([mid, b[split]]).ravel()
    jobs, starts, uppers, attained, wheres = (np.concatenate(p) for p in zip(*leaves))
    order = np.lexsort((starts, jobs))  # every job's pieces from left to right
    jobs, uppers, attained, wheres = jobs[order], uppers[order], attained[order], wheres[order]
    first = np.searchsorted(jobs, np.arange(n))
    out_upper = np.maximum.reduceat(uppers, first)
    out_attained = np.maximum.reduceat(attained, first)
    leftmost = _first_of_max(jobs, attained, out_attained, first)
    return out_upper, out_attained, wheres[leftmost]


def _first_of_max(groups: IntArray, values: FloatArray, maxima: FloatArray, first: IntArray) -> IntArray:
    """Per group (sorted ``groups``, starting at ``first``): the position of its first entry equal to its maximum."""
    position = np.where(values == maxima[groups], np.arange(values.size), values.size)
    found: IntArray = np.minimum.reduceat(position, first)
    return found


def peaks(lanes: Lanes) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(max |x|, its time after the end of the pulse [s], bound)`` of every lane after the pulse
    (the module docstring of :mod:`fem.pulse`): the all-mode peak lies within ``bound`` of
    ``max |x|`` (truncation and search).

    Raises:
        FEMInputError: a response still above its peak after MAX_WINDOW_S.
    """
    L = lanes.size
    start, best = np.zeros(L), np.zeros(L)
    pieces: list[list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]]] = [[] for _ in range(L)]
    active = np.arange(L)
    offsets = np.arange(CHUNK + 1, dtype=np.float64)
    while active.size:
        h = step(lanes, active, start[active])  # the fast modes die out: later chunks are sampled coarser
        tau = start[active, None] + h[:, None] * offsets[None, :]
        x = np.abs(chunk(lanes, active, start[active], h, tau, np.ones(active.size, bool)))
        pair = np.maximum(x[:, :-1], x[:, 1:])
        interpolated = pair + (h * h / 8.0)[:, None] * sampled_envelope(lanes, active, 2, start[active], h, CHUNK)
        truncated = truncation(lanes, active, tau[:, :-1])  # at each interval's start
        for row, lane in enumerate(active):
            pieces[lane].append((tau[row, :-1], np.full(CHUNK, h[row]), interpolated[row], truncated[row]))
        best[active] = np.maximum(best[active], x.max(axis=1))
        end = tau[:, -1]
        done = envelope(lanes, active, 0, end) + truncation(lanes, active, end) <= best[active]
        if (~done & (end > MAX_WINDOW_S)).any():
            raise FEMInputError(f"the response still exceeds its peak after {MAX_WINDOW_S:g} s; the damping is too light to bound it.")
        start[active] = end
        active = active[~done]
    lane_of, lows, highs, truncs, worst = [], [], [], [], np.zeros(L)
    for one in range(L):
        lo, width, refined, trunc = (np.concatenate(p) for p in zip(*pieces[one]))
        candidate = refined >= best[one]  # intervals that may hold the maximum
        others = (refined + trunc)[~candidate]  # intervals below the best sample: bounded, not refined
        worst[one] = float(others.max()) if others.size else 0.0
        lane_of.append(np.full(int(candidate.sum()), one))
        lows.append(lo[candidate])
        highs.append(lo[candidate] + width[candidate])
        truncs.append(trunc[candidate])
    lane_idx = np.concatenate(lane_of)
    upper, attained, where = sups(lanes, lane_idx, np.concatenate(lows), np.concatenate(highs))
    first = np.searchsorted(lane_idx, np.arange(L))
    peak = np.maximum(np.maximum.reduceat(attained, first), 0.0)
    at = np.where(peak > 0.0, where[_first_of_max(lane_idx, attained, peak, first)], 0.0)
    worst = np.maximum(worst, np.maximum.reduceat(upper + np.concatenate(truncs), first))
    bound = np.maximum(np.maximum(truncation(lanes, np.arange(L), at), worst - peak), 0.0)
    return peak, at, bound


def attenuation_times(lanes: Lanes, threshold: FloatArray) -> FloatArray:
    """Last time after the pulse at which |x| of each lane reaches its ``threshold`` (0 if never)."""
    L = lanes.size
    out = np.zeros(L)
    every = np.arange(L)
    active = every[(threshold > 0.0) & (envelope(lanes, every, 0, np.zeros(L)) > threshold)]
    if active.size == 0:
        return out
    hi = 1.0 / lanes.sigma[active].min(axis=1)
    above = envelope(lanes, active, 0, hi) > threshold[active]
    while above.any():
        hi = np.where(above, 2.0 * hi, hi)
        above &= envelope(lanes, active, 0, hi) > threshold[active]
    lo = np.zeros(active.size)
    open_ = np.ones(active.size, bool)
    for _ in range(200):  # the envelope decreases: bisection to the time it meets the threshold
        mid = 0.5 * (lo + hi)
        over = envelope(lanes, active, 0, mid) > threshold[active]
        lo, hi = np.where(open_ & over, mid, lo), np.where(open_ & ~over, mid, hi)
        open_ &= ~(hi - lo <= 1e-6 * hi)  # only a start for the backward search: env(hi) <= threshold holds
        if not open_.any():
            break
    end = hi
    h = step(lanes, active, end)
    backwards = np.arange(CHUNK, -1, -1, dtype=np.float64)
    queue: list[IntArray] = [np.zeros(0, np.intp)] * L  # per lane: the chunk's candidate intervals still to examine, last first
    taus: list[FloatArray] = [np.zeros(0)] * L
    while active.size:  # backwards from the envelope time, a chunk at a time
        first = end - h * CHUNK
        tau = np.maximum(end[:, None] - h[:, None] * backwards[None, :], 0.0)
        x = np.abs(chunk(lanes, active, first, h, tau, first >= 0.0))
        uniform = first >= 0.0
        second = np.empty((active.size, CHUNK))
        second[uniform] = sampled_envelope(lanes, active[uniform], 2, first[uniform], h[uniform], CHUNK)
        second[~uniform] = envelope(lanes, active[~uniform], 2, tau[~uniform, :-1])
        bounds = np.maximum(x[:, :-1], x[:, 1:]) + (h * h / 8.0)[:, None] * second
        for row, lane in enumerate(active):
            queue[lane], taus[lane] = np.flatnonzero(bounds[row] >= threshold[lane])[::-1], tau[row]
        examining = active.copy()
        while examining.size:  # every lane's next candidate from the end, all lanes at once
            has = np.array([queue[lane].size > 0 for lane in examining], bool)
            examining = examining[has]
            if examining.size == 0:
                break
            i = np.array([queue[lane][0] for lane in examining])
            for lane in examining:
                queue[lane] = queue[lane][1:]
            lo_i = np.array([taus[lane][k] for lane, k in zip(examining, i)])
            hi_i = np.array([taus[lane][k + 1] for lane, k in zip(examining, i)])
            high, value, at = sups(lanes, examining, lo_i, hi_i)
            thr = threshold[examining]
            crossing = value >= thr  # the last crossing follows the largest value of the interval
            unresolved = ~crossing & (high >= thr)  # not resolved after MAX_SPLITS halvings: the interval's end
            out[examining[unresolved]] = hi_i[unresolved]
            if crossing.any():
                c = np.flatnonzero(crossing)
                at_end = np.abs(values(lanes, examining[c], hi_i[c])[:, 0])
                beyond = at_end >= thr[c]
                out[examining[c[beyond]]] = hi_i[c[beyond]]
                inside = c[~beyond]
                if inside.size:
                    out[examining[inside]] = roots(lanes, examining[inside], 0, at[inside], hi_i[inside], value[inside] - thr[inside],
                                                   at_end[~beyond] - thr[inside], level=thr[inside])
            settled = crossing | unresolved
            for lane in examining[settled]:
                queue[lane] = np.zeros(0, np.intp)
                end[np.flatnonzero(active == lane)] = -1.0  # this lane's time is found
            examining = examining[~settled]
        moved = end >= 0.0
        rows = np.flatnonzero(moved)
        end[rows] = tau[rows, 0]
        keep = moved & (end > 0.0)
        active, end, h = active[keep], end[keep], h[keep]
    return out
