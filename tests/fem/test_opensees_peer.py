"""Peer comparison with OpenSeesPy ``ElasticTimoshenkoBeam`` (3-D, consistent mass).

Conventions checked in the OpenSees source (ElasticTimoshenkoBeam3d::setUp):

* stiffness: Przemieniecki element with phiY = 12 E Iy/(G Avz L^2), phiZ = 12 E Iz/(G Avy L^2)
  -> identical to ours with Avy = Avz = A/k;
* consistent mass (``-cMass``; ``-mass`` is mass per unit length rho*A): translational + rotary
  inertia (rho/A*Iy, rho/A*Iz) of the same interdependent shape functions -> identical to ours;
* torsional inertia uses ``rho/A*Jx`` = rho*J (torsion constant), whereas our default is rho*Ip
  (polar moment).  The comparison therefore builds our model with
  ``torsional_inertia="torsion_constant"``; a separate test pins down the exact difference.
* ``geomTransf Linear vecxz``: local z = vecxz projected orthogonal to the member = our
  ``ref_vector`` with ``ref_axis="z"`` (we pass each element's resolved local z axis).
* Rayleigh ``rayleigh(alphaM, betaK, 0, 0)`` also damps nodal masses; ``zeroLength`` springs only
  join stiffness-proportional damping with ``-doRayleigh 1``.
* OpenSees Newmark starts with zero acceleration, so the load history starts at zero (half-sine).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

try:
    import openseespy.opensees as ops
except Exception as exc:  # ImportError, or OSError when the system BLAS/LAPACK is missing
    pytest.skip(f"openseespy cannot be imported ({exc!r}); the peer comparison needs openseespy and a "
                "system BLAS/LAPACK (libblas3, liblapack3)", allow_module_level=True)

from cmrobot import fem

AL = fem.ALUMINIUM_6061_T6
EPS = float(np.finfo(float).eps)


def lapack_bound_rad2_s2(system):
    """Absolute round-off bound of the eigenvalues omega^2 of (K, M) solved directly by a
    Cholesky-based LAPACK driver, as OpenSees' -fullGenLapack does: 10 n eps |K| |M^-1|."""
    K, M = system.stiffness_dense, system.mass_dense
    return 10 * system.n_dof * EPS * np.linalg.norm(K, 2) / np.linalg.eigvalsh(M).min()


def build_frame(*, hinge, torsional_inertia="torsion_constant"):
    """Frame with a vertical column (box), a rolled oblique arm, a z-axis hinge with spring,
    a horizontal arm oriented by a local-y reference and a rolled flat tip member."""
    f = fem.Frame()
    base = f.add_node(0, 0, 0)
    top = f.add_node(0, 0, 0.45)
    elbow = f.add_node(0.35, 0.15, 0.55)
    wrist = f.add_node(0.55, 0.45, 0.50)
    tip = f.add_node(0.75, 0.45, 0.50)
    kw = dict(torsional_inertia=torsional_inertia)
    f.add_member(base, top, 3, AL, fem.hollow_rectangle(0.08, 0.06, 0.005), ref_vector=(1, 0.3, 0), **kw)
    f.add_member(top, elbow, 3, AL, fem.rectangle(0.03, 0.05), roll_rad=0.4, **kw)
    start = elbow
    if hinge:
        start = f.add_node(0.35, 0.15, 0.55)
        f.add_hinge(elbow, start, (0, 0, 1), stiffness_nm_per_rad=2.0e4)
    f.add_member(start, wrist, 3, AL, fem.rectangle(0.025, 0.04), ref_vector=(0, 0, 1), ref_axis="y", **kw)
    f.add_member(wrist, tip, 3, AL, fem.rectangle(0.02, 0.012), roll_rad=-0.8, **kw)
    f.add_mass(top, 1.8, inertia_kgm2=(3e-3, 2.5e-3, 1.5e-3))
    f.add_mass(elbow, 1.2, inertia_kgm2=(1.2e-3, 1.1e-3, 0.8e-3))
    f.add_mass(tip, 0.4)
    f.fix(base)
    return f, tip


def to_opensees(frame, damping=None):
    """Rebuild ``frame`` in OpenSees (node/element tags = index + 1) with the project's builder."""
    from cmrobot.fem.opensees import build_opensees

    build_opensees(frame, damping)


def opensees_matrices(frame, system):
    """OpenSees M and K (via GimmeMCK + printA) permuted to our reduced DOF order."""
    to_opensees(frame)
    n = system.n_dof
    ops.wipeAnalysis()
    ops.system("FullGeneral")
    ops.numberer("Plain")
    ops.constraints("Plain")
    ops.algorithm("Linear")
    mats = []
    for mck in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)):
        ops.integrator("GimmeMCK", *mck)
        ops.analysis("Transient")
        ops.analyze(1, 0.0)
        mats.append(np.array(ops.printA("-ret")).reshape(n, n))
    T = system.transform.toarray()
    P = np.zeros((n, n))
    for node in range(system.n_nodes):
        for d, eq in enumerate(ops.nodeDOFs(node + 1)):
            if eq >= 0:
                P[eq, int(np.flatnonzero(T[6 * node + d])[0])] = 1.0
    return P.T @ mats[0] @ P, P.T @ mats[1] @ P


def test_element_and_assembled_matrices_match_opensees():
    frame, _ = build_frame(hinge=False)
    s = frame.assemble()
    M_ops, K_ops = opensees_matrices(frame, s)
    # the same element formulas in two codes: rounding of the 12x12 triple products R^T K R and of
    # the assembly sums, ~1e-15 of the largest entry; 1e-13 (a formula difference would be >= 1e-6)
    assert_allclose(s.stiffness_dense, K_ops, rtol=0, atol=1e-13 * np.abs(K_ops).max())
    assert_allclose(s.mass_dense, M_ops, rtol=0, atol=1e-13 * np.abs(M_ops).max())
    ops.wipe()


def test_polar_torsional_inertia_differs_from_opensees_exactly_by_rho_ip_minus_j():
    frame_j, _ = build_frame(hinge=False)
    frame_p, _ = build_frame(hinge=False, torsional_inertia="polar")
    s = frame_p.assemble()
    M_ops, _ = opensees_matrices(frame_j, frame_j.assemble())
    dM = np.zeros((s.n_full_dof, s.n_full_dof))
    for e in frame_p.elements:  # rho (Ip - J) L/6 [2 1; 1 2] on the torsion DOFs, rotated to world axes
        p = e.properties
        c = p.rho_kgm3 * (p.ip_m4 - p.j_m4) * e.length_m / 6.0
        x = e.rotation[0]
        for a, b, w in ((e.node_i, e.node_i, 2), (e.node_j, e.node_j, 2), (e.node_i, e.node_j, 1),
                        (e.node_j, e.node_i, 1)):
            dM[6 * a + 3: 6 * a + 6, 6 * b + 3: 6 * b + 6] += c * w * np.outer(x, x)
    T = s.transform.toarray()
    assert_allclose(s.mass_dense, M_ops + T.T @ dM @ T, rtol=0, atol=1e-13 * np.abs(M_ops).max())
    ops.wipe()


def test_natural_frequencies_match_opensees_with_hinge(eigen_rtol):
    frame, _ = build_frame(hinge=True)
    s = frame.assemble()
    to_opensees(frame)
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    lam = np.array(ops.eigen("-fullGenLapack", 20))
    ops.wipe()
    ours = fem.modal_analysis(s, 20)
    # the same eigenproblem: ours within eigen_rtol (inverted pencil), OpenSees' direct LAPACK solve
    # of (K, M) within an absolute bound on omega^2
    bound = lapack_bound_rad2_s2(s) + eigen_rtol(ours, 20) * ours.eigenvalues_rad2_s2
    assert np.all(np.abs(ours.eigenvalues_rad2_s2 - lam) <= bound)


def test_newmark_history_matches_opensees_with_hinge_and_rayleigh():
    frame, tip = build_frame(hinge=True)
    s = frame.assemble()
    d = fem.RayleighDamping.from_ratios(20.0, 0.01, 400.0, 0.02)
    dt, n = 1e-4, 600
    hist = fem.HalfSinePulse(-50.0, 0.004)
    g = hist.sample(dt * np.arange(n + 1), dt)
    to_opensees(frame, d)
    ops.timeSeries("Path", 1, "-dt", dt, "-values", *map(float, g))
    ops.pattern("Plain", 1, 1)
    ops.load(tip + 1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.algorithm("Linear")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    Y = np.zeros((n + 1, 3))
    for i in range(n):
        assert ops.analyze(1, dt) == 0
        Y[i + 1] = [ops.nodeDisp(tip + 1, 2), ops.nodeDisp(tip + 1, 3), ops.nodeDisp(tip + 1, 4)]
    ops.wipe()
    out = [(tip, "uy"), (tip, "uz"), (tip, "rx")]
    kw = dict(duration_s=n * dt, dt_s=dt, outputs=out, loads=[fem.NodalLoad(hist, tip, "uy")], damping=d)
    scale = np.abs(Y).max(axis=0)
    for method in ("newmark", "modal-newmark"):
        r = fem.simulate(s, method=method, **kw)
        # the same average-acceleration recurrence (OpenSees: BandGeneral LU of K_eff): 600 steps of
        # round-off, N eps kappa(K_eff) = 600 x 2.2e-16 x 1.6e6 = 2e-7 at worst, but the response
        # lives in the low modes whose recurrences are well conditioned: 1e-9 of the peak per output
        assert np.all(np.abs(r.displacement - Y) <= 1e-9 * scale), method


def test_eccentric_mass_matches_opensees_rigid_link(eigen_rtol):
    """An offset body (our coupled 6x6 block) against OpenSees' mass on its own node tied by a
    ``rigidLink beam``: the same rigid-body kinematics, two implementations."""
    from cmrobot.fem.opensees import opensees_frequencies_hz

    frame, tip = build_frame(hinge=True)
    frame.add_mass(tip, 2.5, inertia_kgm2=(4e-3, 2e-3, 3e-3), offset_m=(0.05, -0.02, -0.08))
    system = frame.assemble()
    ours = fem.modal_analysis(system, 12)
    theirs = (2 * np.pi * opensees_frequencies_hz(frame, 12)) ** 2
    # equal models (offset body = rigidly linked mass): the eigenvalue bounds as above; OpenSees'
    # extra node (constrained away by rigidLink) leaves the same reduced problem
    bound = lapack_bound_rad2_s2(system) + eigen_rtol(ours, 12) * ours.eigenvalues_rad2_s2
    assert np.all(np.abs(ours.eigenvalues_rad2_s2 - theirs) <= bound)
