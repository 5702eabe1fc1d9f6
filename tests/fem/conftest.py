"""Shared fixtures for the fem test-suite.

Provides:

* ``timoshenko_cf`` — analytic natural frequencies of a clamped–free
  Timoshenko beam (shear + rotary inertia) from the 4×4 boundary-condition
  determinant, roots by ``scipy.optimize.brentq``;
* ``make_frame`` — a 3-D test frame with an oblique member, a vertical
  member, rolled/rectangular/box sections, motors (nodal masses with full
  inertia tensors) and optionally a hinge;
* ``eigen_rtol`` — the round-off bound of computed eigenvalues (:func:`_eigen_rtol`),
  the tolerance of tests that compare eigenvalues of equivalent models.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cmrobot import fem


def timoshenko_clamped_free_omegas(E, G, rho, A, I, shear_factor, L, n_roots=3):
    """Circular frequencies (rad/s) of a clamped–free Timoshenko beam.

    Governing equations (harmonic, shear stiffness κGA with κ = 1/k):
        κGA (v'' − θ') + ρA ω² v = 0
        EI θ'' + κGA (v' − θ) + ρI ω² θ = 0
    v = e^{λx}: κGA·EI λ⁴ + ω²(κGA ρI + ρA EI) λ² + ρAω²(ρIω² − κGA) = 0,
    giving λ = ±α and ±iβ below the cut-off ω² = κGA/(ρI).  With
    g = ρAω²/κGA the rotation belonging to each v-function follows from
    θ' = v'' + g v.  Boundary conditions: v(0) = θ(0) = 0, EIθ'(L) = 0,
    κGA(v'(L) − θ(L)) = 0.
    """
    kGA = G * A / shear_factor
    EI = E * I
    w_cut = math.sqrt(kGA / (rho * I))

    def det(w):
        a = kGA * EI
        b = w * w * (kGA * rho * I + rho * A * EI)
        c = rho * A * w * w * (rho * I * w * w - kGA)
        disc = math.sqrt(b * b - 4 * a * c)
        s1 = (-b + disc) / (2 * a)
        s2 = (-b - disc) / (2 * a)
        al, be = math.sqrt(s1), math.sqrt(-s2)
        g = rho * A * w * w / kGA
        P = al + g / al
        Q = be - g / be
        ch, sh = math.cosh(al * L), math.sinh(al * L)
        co, si = math.cos(be * L), math.sin(be * L)
        D = np.array(
            [
                [1.0, 0.0, 1.0, 0.0],
                [0.0, P, 0.0, Q],
                [P * al * ch, P * al * sh, -Q * be * co, -Q * be * si],
                [(al - P) * sh, (al - P) * ch, (Q - be) * si, (be - Q) * co],
            ]
        )
        # scale rows/cols to keep the determinant O(1)
        D[:, :2] /= max(ch, 1.0)
        return float(np.linalg.det(D))

    w_eb1 = 1.875**2 * math.sqrt(EI / (rho * A * L**4))
    grid = np.linspace(0.05 * w_eb1, min(0.999 * w_cut, 80.0 * w_eb1), 40000)
    vals = np.array([det(w) for w in grid])
    roots = []
    for k in range(grid.size - 1):
        if vals[k] == 0.0 or vals[k] * vals[k + 1] < 0.0:
            roots.append(brentq(det, grid[k], grid[k + 1], xtol=1e-14, rtol=1e-15, maxiter=200))
            if len(roots) == n_roots:
                return np.array(roots)
    raise AssertionError(f"found only {len(roots)} roots")


@pytest.fixture
def timoshenko_cf():
    """Analytic clamped–free Timoshenko frequencies (rad/s), see module doc."""
    return timoshenko_clamped_free_omegas


AL = fem.ALUMINIUM_6061_T6

#: float64 machine epsilon.
EPS = float(np.finfo(float).eps)


def _eigen_rtol(modes: fem.ModalResult, k: int | None = None) -> float:
    """Relative round-off bound of the k lowest computed eigenvalues ω² (all if None).

    The dense solver computes μ = 1/(ω² − σ) from the pencil (M, K − σM) by a
    Cholesky-based LAPACK solver, whose eigenvalue errors are bounded by about
    n ε ‖M‖₂ ‖(K − σM)⁻¹‖₂ (backward stability of the Cholesky reduction); an error δμ
    moves ω² by (ω² − σ)² δμ. σ = 0 for a supported structure, minus the lowest elastic
    ω² with rigid-body modes (as in :func:`fem.modal._dense_modes`). A factor 10 covers
    the constants of the bound; frequencies (∝ ω) are accurate to half of it.
    """
    system = modes.system
    K, M = system.stiffness_dense, system.mass_dense
    lam = modes.eigenvalues_rad2_s2
    elastic = lam[lam > 1e-8 * lam.max()]
    sigma = 0.0 if elastic.size == lam.size else -float(elastic.min())
    inv_norm = 1.0 / float(np.linalg.eigvalsh(K - sigma * M).min())
    dmu = 10.0 * system.n_dof * EPS * float(np.linalg.norm(M, 2)) * inv_norm
    chosen = elastic[: (elastic.size if k is None else k)]
    return float(np.max((chosen - sigma) ** 2 * dmu / chosen))




AL = fem.ALUMINIUM_6061_T6

#: float64 machine epsilon.
EPS = float(np.finfo(float).eps)


def _eigen_rtol(modes: fem.ModalResult, k: int | None = None) -> float:
    """Relative round-off bound of the k lowest computed eigenvalues ω² (all if None).

    A backward-stable symmetric eigen-solver errs by about n ε ‖A‖ in each eigenvalue.
    The dense solver works on the inverted pencil, whose largest eigenvalue is 1/ω²_min
    (ω²_min: the lowest elastic one), so eigenvalue i is accurate to n ε ω²_i/ω²_min;
    frequencies (∝ ω) to half of that. A factor 10 covers the constants of the bound.
    """
    lam = modes.eigenvalues_rad2_s2
    elastic = lam[lam > 1e-8 * lam.max()]
    top = lam[: (lam.size if k is None else k)].max()
    return float(10.0 * modes.system.n_dof * EPS * top / elastic.min())


def _make_frame(*, hinge: bool = False, hinge_spring: float = 2.0e4, torsional_inertia: str = "polar",
                n_per_member: int = 3, clamp: bool = True, formulation: str = "timoshenko") -> tuple:
    """A 3-D frame: vertical column, oblique arm (rolled section), horizontal arm, tip.

    Returns (frame, tip node index).
    """
    f = fem.Frame()
    base = f.add_node(0.0, 0.0, 0.0, name="base")
    top = f.add_node(0.0, 0.0, 0.45, name="column top")
    elbow = f.add_node(0.35, 0.15, 0.55, name="elbow")
    wrist = f.add_node(0.55, 0.45, 0.50, name="wrist")
    tip = f.add_node(0.75, 0.45, 0.50, name="tip")
    kw = dict(formulation=formulation, torsional_inertia=torsional_inertia)
    f.add_member(base, top, n_per_member, AL, fem.hollow_rectangle(0.08, 0.06, 0.005),
                 ref_vector=(1.0, 0.3, 0.0), **kw)                  # vertical member
    f.add_member(top, elbow, n_per_member, AL, fem.rectangle(0.03, 0.05), roll_rad=0.4, **kw)   # rolled
    if hinge:
        e2 = f.add_node(0.35, 0.15, 0.55, name="elbow (slave)")
        f.add_hinge(elbow, e2, (0.2, -0.1, 1.0), stiffness_nm_per_rad=hinge_spring, name="elbow joint")
        start = e2
    else:
        start = elbow
    f.add_member(start, wrist, n_per_member, AL, fem.rectangle(0.025, 0.04), ref_vector=(0.0, 0.0, 1.0),
                 ref_axis="y", **kw)
    f.add_member(wrist, tip, n_per_member, AL, fem.circle(0.02), **kw)
    f.add_mass(top, 1.8, inertia_kgm2=[[3e-3, 2e-4, 0.0], [2e-4, 2.5e-3, 1e-4], [0.0, 1e-4, 1.5e-3]], name="motor 1")
    f.add_mass(elbow, 1.2, inertia_kgm2=(1.2e-3, 1.1e-3, 0.8e-3), name="motor 2")
    f.add_mass(tip, 0.4, name="payload")
    if clamp:
        f.fix(base)
    return f, tip


@pytest.fixture
def eigen_rtol():
    """Round-off bound of computed eigenvalues, see :func:`_eigen_rtol`."""
    return _eigen_rtol


@pytest.fixture
def make_frame():
    """Builder of the 3-D test frame (see :func:`_make_frame`)."""
    return _make_frame
