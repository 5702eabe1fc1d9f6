"""Extra-insensitive shapers: EI and the 2- and 3-hump EI (Singhose et al.).

W. Singhose, W. Seering and N. Singer, "Residual vibration reduction using vector diagrams
to generate shaping inputs", ASME J. Mech. Des. 116(2), 654-659, 1994 (EI);
W. Singhose, L. Porter, T. Tuttle and N. Singer, "Vibration reduction using multi-hump
input shapers", ASME J. Dyn. Syst. Meas. Control 119(2), 320-326, 1997 (2- and 3-hump EI).

Instead of V = 0 at the design frequency, an EI shaper lets the residual rise to a
tolerable V_tol on humps and puts zeros on either side, which widens the band where
V <= V_tol (at V_tol = 5 %, zeta = 0: EI +-20 % against ZVD's +-14 %). The designs here
solve the defining constraints exactly (scipy.optimize.fsolve with their analytic
Jacobian), for any damping; r is the
ratio of the mode's frequency to the design frequency and the mode's damping is the
design damping:

    EI    (3 impulses)  V(1) = V_tol, dV/dr(1) = 0 (the hump at the design frequency),
                        V = 0 at one r < 1 and one r > 1;
    EI2   (4 impulses)  V(1) = 0; humps V = V_tol, dV/dr = 0 at one r < 1 and one r > 1;
                        V = 0 at one r below the lower and one above the upper hump;
    EI3   (5 impulses)  the EI hump at r = 1, humps V = V_tol at one r < 1 and one r > 1,
                        V = 0 between neighbouring humps and beyond the outer ones.

Undamped closed forms (impulses every half period T/2), which the solution reproduces:
EI A = [(1+V)/4, (1-V)/2, (1+V)/4]; EI2 A1 = A4 = (3X^2 + 2X + 3V^2) / (16X),
A2 = A3 = 1/2 - A1, X = (V^2 (sqrt(1 - V^2) + 1))^(1/3); EI3 A1 = A5 =
(1 + 3V + 2 sqrt(2V(V + 1))) / 16, A2 = A4 = (1 - V)/4, A3 = 1 - 2(A1 + A2).
They are the solver's starting point (times stretched to the damped period); a damping
above 0.05 is reached by continuation in zeta (steps of 0.05), so that every damping
follows the branch of the undamped design. The branch ends where damping lifts the
outer minima of V off zero (V_tol = 5 %: EI at zeta ~0.6, EI2 ~0.37, EI3 ~0.27; V_tol =
10 %: 0.55, 0.29, 0.20); beyond, :class:`ShapingError` says to use ZVD or ZVDD. Designs are solved in time units of 1/omega
(so once per damping ratio and V_tol) and cached.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import fsolve

from cmrobot.errors import ShapingError
from cmrobot.shaping.residual import check_damping_ratio, check_frequency_hz
from cmrobot.shaping.shaper import Shaper, ShaperDesign

__all__ = ["ei", "three_hump_ei", "two_hump_ei"]

#: Largest constraint residual accepted from the solver (V and dV/dr are O(1) there).
CONSTRAINT_TOLERANCE = 1e-10
#: Step of the continuation in zeta when the direct solve fails.
CONTINUATION_STEP = 0.05

#: kind -> (impulses, what holds at r = 1, number of free zeros, number of free humps)
_LAYOUT = {"EI": (3, "hump", 2, 0), "EI2": (4, "zero", 2, 2), "EI3": (5, "hump", 4, 2)}


def ei(frequency_hz: float, *, damping_ratio: float = 0.0, tolerable_vibration: float = 0.05) -> Shaper:
    """Extra-insensitive shaper (3 impulses, about one damped period; Singhose, Seering &
    Singer 1994): V = ``tolerable_vibration`` at the design frequency (a hump), zeros on
    either side.

    Args:
        frequency_hz: Undamped natural frequency of the mode [Hz], > 0.
        damping_ratio: Its damping ratio [-], in [0, 1).
        tolerable_vibration: V_tol [-], in (0, 1) (0.05 = 5 % of the unshaped residual).
    """
    return _design("EI", frequency_hz, damping_ratio, tolerable_vibration)


def two_hump_ei(frequency_hz: float, *, damping_ratio: float = 0.0, tolerable_vibration: float = 0.05) -> Shaper:
    """2-hump EI shaper (4 impulses, about 1.5 damped periods; Singhose et al. 1997): V = 0
    at the design frequency, humps of ``tolerable_vibration`` either side. Arguments as :func:`ei`."""
    return _design("EI2", frequency_hz, damping_ratio, tolerable_vibration)


def three_hump_ei(frequency_hz: float, *, damping_ratio: float = 0.0, tolerable_vibration: float = 0.05) -> Shaper:
    """3-hump EI shaper (5 impulses, about 2 damped periods; Singhose et al. 1997): three
    humps of ``tolerable_vibration``, the middle one at the design frequency. Arguments as :func:`ei`."""
    return _design("EI3", frequency_hz, damping_ratio, tolerable_vibration)


def _design(kind: str, frequency_hz, damping_ratio, tolerable_vibration) -> Shaper:
    name = {"EI": "ei", "EI2": "two_hump_ei", "EI3": "three_hump_ei"}[kind]
    f = check_frequency_hz(frequency_hz, what=f"{name}: frequency_hz")
    zeta = check_damping_ratio(damping_ratio, what=f"{name}: damping_ratio")
    try:
        v = float(tolerable_vibration)
    except (TypeError, ValueError) as exc:
        raise ShapingError(f"{name}: tolerable_vibration must be a number in (0, 1), got {tolerable_vibration!r}") from exc
    if not (0.0 < v < 1.0):
        raise ShapingError(f"{name}: tolerable_vibration = {tolerable_vibration!r} is outside (0, 1); it is the residual "
                           "allowed at the humps as a fraction of the unshaped one, e.g. 0.05 for 5 %")
    tau, amplitudes = normalised_design(kind, zeta, v)
    times_s = np.asarray(tau) / (2.0 * math.pi * f)
    return Shaper(times_s, np.asarray(amplitudes), (ShaperDesign(kind, f, zeta, v),))


# -- the constraint equations, in time units of 1/omega_design ---------------------------------
def _phasor(tau: np.ndarray, amplitudes: np.ndarray, r, zeta: float):
    """Z(r) = sum A_i exp(r c_i), c_i = -zeta (tau_N - tau_i) + j sqrt(1 - zeta^2) tau_i, and
    dZ/dr: |Z| is V at the frequency ratio r (module :mod:`cmrobot.shaping.residual`)."""
    c = -zeta * (tau[-1] - tau) + 1j * math.sqrt(1.0 - zeta * zeta) * tau
    terms = amplitudes * np.exp(np.multiply.outer(np.atleast_1d(r), c))
    return terms.sum(axis=-1), (terms * c).sum(axis=-1)


def _unpack(x: np.ndarray, n: int):
    amplitudes = np.append(x[:n - 1], 1.0 - x[:n - 1].sum())
    tau = np.concatenate([[0.0], x[n - 1:2 * n - 2]])
    return amplitudes, tau, x[2 * n - 2:]


def _equations(x: np.ndarray, kind: str, zeta: float, v: float) -> np.ndarray:
    n, centre, n_zeros, n_humps = _LAYOUT[kind]
    amplitudes, tau, ratios = _unpack(x, n)
    z, dz = _phasor(tau, amplitudes, np.concatenate([[1.0], ratios]), zeta)
    slope = (np.conj(z) * dz).real  # (d|Z|^2/dr) / 2
    first = [z[0].real, z[0].imag] if centre == "zero" else [abs(z[0]) - v, slope[0]]
    zeros, humps = z[1:1 + n_zeros], slice(1 + n_zeros, None)
    return np.concatenate([first, zeros.real, zeros.imag, np.abs(z[humps]) - v, slope[humps]])


def _jacobian(x: np.ndarray, kind: str, zeta: float, v: float) -> np.ndarray:
    """d(_equations)/dx, analytically: with E_i = exp(r c_i), dZ/dA_k = E_k - E_N,
    dZ/dtau_j = sum_i A_i r E_i dc_i/dtau_j (dc_i/dtau_j = (zeta + j beta) delta_ij -
    zeta delta_jN), dZ/dr = Z'; Z' = sum A_i c_i E_i likewise."""
    n, centre, n_zeros, n_humps = _LAYOUT[kind]
    amplitudes, tau, ratios = _unpack(x, n)
    beta = math.sqrt(1.0 - zeta * zeta)
    c = -zeta * (tau[-1] - tau) + 1j * beta * tau
    rho = np.concatenate([[1.0], ratios])
    e = np.exp(np.multiply.outer(rho, c))                         # (R, n)
    ae, ace = amplitudes * e, amplitudes * c * e
    z, zp = ae.sum(axis=1), ace.sum(axis=1)
    d = np.zeros((n, n - 1), dtype=complex)                      # dc_i / dtau_j, j = 2..N
    d[np.arange(1, n), np.arange(n - 1)] = zeta + 1j * beta
    d[:, -1] -= zeta
    m = ratios.size
    dz = np.zeros((rho.size, 2 * n - 2 + m), dtype=complex)
    dzp = np.zeros_like(dz)
    dz[:, :n - 1] = e[:, :-1] - e[:, -1:]
    dzp[:, :n - 1] = (c * e)[:, :-1] - (c * e)[:, -1:]
    dz[:, n - 1:2 * n - 2] = (ae * rho[:, None]) @ d
    dzp[:, n - 1:2 * n - 2] = (ae * (1.0 + rho[:, None] * c)) @ d
    rows = np.arange(1, rho.size)
    dz[rows, 2 * n - 2 + rows - 1] = zp[1:]
    dzp[rows, 2 * n - 2 + rows - 1] = (ace * c).sum(axis=1)[1:]
    modulus = np.abs(z)[:, None]
    dmod = (np.conj(z)[:, None] * dz).real / np.where(modulus > 0, modulus, 1.0)
    dslope = (np.conj(dz) * zp[:, None] + np.conj(z)[:, None] * dzp).real
    first = [dz[0].real, dz[0].imag] if centre == "zero" else [dmod[0], dslope[0]]
    zeros, humps = slice(1, 1 + n_zeros), slice(1 + n_zeros, None)
    return np.vstack([*first, dz[zeros].real, dz[zeros].imag, dmod[humps], dslope[humps]])


def _undamped_amplitudes(kind: str, v: float) -> np.ndarray:
    if kind == "EI":
        return np.array([(1 + v) / 4, (1 - v) / 2, (1 + v) / 4])
    if kind == "EI2":
        x = (v * v * (math.sqrt(1 - v * v) + 1)) ** (1 / 3)
        a1 = (3 * x * x + 2 * x + 3 * v * v) / (16 * x)
        return np.array([a1, 0.5 - a1, 0.5 - a1, a1])
    a1 = (1 + 3 * v + 2 * math.sqrt(2 * v * (v + 1))) / 16
    a2 = (1 - v) / 4
    return np.array([a1, a2, 1 - 2 * (a1 + a2), a2, a1])


def _initial_guess(kind: str, zeta: float, v: float) -> np.ndarray:
    """Undamped amplitudes weighted by K^i (K = exp(-zeta pi / sqrt(1 - zeta^2)), which
    makes the phasor at r = 1 exactly the undamped one, as for the ZV family), impulses every
    half damped period; zeros and humps where that sequence's curve has its minima and
    maxima nearest r = 1."""
    n = _LAYOUT[kind][0]
    root = math.sqrt(1.0 - zeta * zeta)
    weights = math.exp(-zeta * math.pi / root) ** np.arange(n)
    amplitudes = _undamped_amplitudes(kind, v) * weights
    amplitudes = amplitudes / amplitudes.sum()
    tau = np.arange(n) * math.pi / root
    return _with_extrema(amplitudes, tau, kind, zeta)


def _with_extrema(amplitudes: np.ndarray, tau: np.ndarray, kind: str, zeta: float) -> np.ndarray:
    n, centre, n_zeros, n_humps = _LAYOUT[kind]
    r = np.linspace(0.05, 1.95, 951)  # 0.002 apart: the solver refines them
    value = np.abs(_phasor(tau, amplitudes, r, zeta)[0])
    inner = np.arange(1, r.size - 1)
    minima = r[inner[(value[inner] < value[inner - 1]) & (value[inner] <= value[inner + 1])]]
    maxima = r[inner[(value[inner] > value[inner - 1]) & (value[inner] >= value[inner + 1])]]
    away = 0.01  # the extremum at r = 1 is the fixed condition, not a free one
    minima, maxima = minima[np.abs(minima - 1) > away], maxima[np.abs(maxima - 1) > away]
    zeros = np.sort(minima[np.argsort(np.abs(minima - 1))][:n_zeros])
    humps = np.sort(maxima[np.argsort(np.abs(maxima - 1))][:n_humps])
    if zeros.size != n_zeros or humps.size != n_humps:
        raise ShapingError(f"{kind}: no starting point for the design (found {zeros.size} zeros, {humps.size} humps); "
                           "the damping ratio is too high for an EI-family shaper, use zvd() or zvdd()")
    return np.concatenate([amplitudes[:-1], tau[1:], zeros, humps])


def _solve(kind: str, zeta: float, v: float, guess: np.ndarray) -> np.ndarray | None:
    n = _LAYOUT[kind][0]
    x, info, ier, _ = fsolve(_equations, guess, args=(kind, zeta, v), fprime=_jacobian, xtol=1e-14, full_output=True)
    if ier != 1 and np.max(np.abs(info["fvec"])) > CONSTRAINT_TOLERANCE:
        return None
    if np.max(np.abs(_equations(x, kind, zeta, v))) > CONSTRAINT_TOLERANCE:
        return None
    amplitudes, tau, ratios = _unpack(x, n)
    if np.any(amplitudes < 0) or np.any(np.diff(tau) <= 0) or np.any(ratios <= 0):
        return None
    return x


@functools.lru_cache(maxsize=1024)
def _solution(kind: str, zeta: float, v: float) -> tuple[float, ...] | None:
    """The solved unknowns (amplitudes, times, zero and hump ratios) or ``None``. Up to
    :data:`CONTINUATION_STEP` the solve starts from :func:`_initial_guess`; beyond, from
    the solution at the multiple of the step below ``zeta`` (itself cached), so that every
    damping follows the same branch of solutions from the undamped closed form."""
    if zeta <= CONTINUATION_STEP:
        try:
            guess = _initial_guess(kind, zeta, v)
        except ShapingError:
            return None
    else:
        below = round(math.ceil(zeta / CONTINUATION_STEP - 1.0 - 1e-9) * CONTINUATION_STEP, 12)
        previous = _solution(kind, below, v)
        if previous is None:
            return None
        guess = np.asarray(previous)
    x = _solve(kind, zeta, v, guess)
    return None if x is None else tuple(float(value) for value in x)


def normalised_design(kind: str, zeta: float, v: float) -> tuple[np.ndarray, np.ndarray]:
    """(times in units of 1/omega, amplitudes) of the ``kind`` design at damping ``zeta`` and
    tolerance ``v``; :class:`ShapingError` when no positive solution is found."""
    x = _solution(kind, float(zeta), float(v))
    if x is None:
        raise ShapingError(f"{kind}: no positive shaper satisfies the constraints at damping_ratio = {zeta!r}, "
                           f"tolerable_vibration = {v!r} (the branch from the undamped design ends below it); "
                           "lower the damping or tolerance, or use zvd() / zvdd()")
    amplitudes, tau, _ = _unpack(np.asarray(x), _LAYOUT[kind][0])
    return tau, amplitudes
