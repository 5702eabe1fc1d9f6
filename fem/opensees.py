"""Peer code: rebuild a :class:`~fem.model.Frame` in OpenSeesPy (optional dependency).

Every element becomes an ``ElasticTimoshenkoBeam`` with consistent mass (``-cMass``),
its two shear areas (Avy, Avz), and a ``Linear`` geometric transformation whose ``vecxz`` is the
element's local z axis; nodal masses are diagonal (``ops.mass``), an eccentric one sits
on its own node at its centre of mass joined by a ``rigidLink beam``; a hinge is an
``equalDOF`` of every DOF but the rotation about its (axis-aligned) pin, with a
``zeroLength`` spring of its stiffness (or all six DOF when locked).

Conventions to know when comparing: OpenSees' consistent mass uses the torsion
constant for the torsional inertia (rho J), ours defaults to the polar moment
(rho Ip) -- build the frame with ``torsional_inertia="torsion_constant"`` for an
apples-to-apples comparison; OpenSees' Newmark starts from zero acceleration, so use a
load history that starts at zero (e.g. a half-sine pulse).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from types import ModuleType

import numpy as np
import numpy.typing as npt

from ._types import FloatArray
from .damping import RayleighDamping
from .entities import DOF_NAMES
from .errors import FEMError
from .model import Frame

__all__ = ["build_opensees", "opensees_frequencies_hz", "opensees_newmark", "require_opensees"]


def require_opensees() -> ModuleType:
    """Import ``openseespy.opensees`` or raise FEMError saying how to get it.

    (Imported by name: OpenSeesPy ships no type information, so its functions are
    untyped attributes of the module.)
    """
    try:
        ops = importlib.import_module("openseespy.opensees")
    except (ImportError, RuntimeError) as exc:  # RuntimeError: missing system BLAS
        raise FEMError(
            f"OpenSeesPy is not available ({exc}); install it with `pip install openseespy` "
            "and the system BLAS/LAPACK (Debian: apt-get install libblas3 liblapack3)"
        ) from exc
    return ops


def build_opensees(frame: Frame, damping: RayleighDamping | None = None) -> ModuleType:
    """Define ``frame`` in a fresh OpenSees domain (node/element tags = index + 1)."""
    ops = require_opensees()
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    for n in frame.nodes:
        ops.node(n.index + 1, *map(float, n.xyz_m))
    for node, dofs in frame.supports.items():
        ops.fix(node + 1, *[int(d in dofs) for d in DOF_NAMES])
    for e in frame.elements:
        p, tag = e.properties, e.index + 1
        ops.geomTransf("Linear", tag, *map(float, e.rotation[2]))
        ops.element("ElasticTimoshenkoBeam", tag, e.node_i + 1, e.node_j + 1, p.E_pa, p.G_pa, p.area_m2,
                    p.j_m4, p.iy_m4, p.iz_m4, p.shear_area_y_m2, p.shear_area_z_m2, tag,
                    "-mass", p.rho_kgm3 * p.area_m2, "-cMass")
    extra = len(frame.nodes)
    lumped: dict[int, np.ndarray] = {}  # ops.mass replaces a node's mass: sum per node first
    for m in frame.masses:
        inertia = np.asarray(m.inertia_kgm2)
        off = inertia - np.diag(np.diag(inertia))
        if np.abs(off).max() > 1e-12 * max(1.0, np.abs(inertia).max()):
            raise FEMError(f"nodal mass {m.name!r} has a non-diagonal inertia; OpenSees' ops.mass is diagonal")
        carrier = m.node + 1
        if np.linalg.norm(m.offset_m) > 1e-12 * frame.characteristic_length_m:  # eccentric: own node, rigidly linked
            extra += 1
            ops.node(extra, *map(float, frame.nodes[m.node].xyz_m + m.offset_m))
            ops.rigidLink("beam", m.node + 1, extra)
            carrier = extra
        lumped[carrier] = lumped.get(carrier, np.zeros(6)) + np.r_[[m.mass_kg] * 3, np.diag(inertia)]
    for carrier, values in lumped.items():
        ops.mass(carrier, *map(float, values))
    tag = len(frame.elements) + 1
    for h in frame.hinges:
        axis = int(np.argmax(np.abs(h.axis)))
        if not np.isclose(abs(h.axis[axis]), 1.0, atol=1e-12):
            raise FEMError(f"hinge {h.name!r} axis {h.axis.tolist()} is not along a world axis; this builder handles axis-aligned pins only")
        if h.locked:
            ops.equalDOF(h.master + 1, h.slave + 1, 1, 2, 3, 4, 5, 6)
            continue
        ops.equalDOF(h.master + 1, h.slave + 1, *[k + 1 for k in range(6) if k != 3 + axis])
        if h.stiffness_nm_per_rad > 0:
            ops.uniaxialMaterial("Elastic", 100000 + h.index, h.stiffness_nm_per_rad)
            ops.element("zeroLength", tag, h.master + 1, h.slave + 1, "-mat", 100000 + h.index, "-dir", 4 + axis, "-doRayleigh", 1)
            tag += 1
    if damping is not None:
        ops.rayleigh(damping.alpha_per_s, damping.beta_s, 0.0, 0.0)
    return ops


def opensees_frequencies_hz(frame: Frame, n_modes: int) -> FloatArray:
    """Lowest natural frequencies [Hz] of ``frame`` computed by OpenSees (full generalised LAPACK)."""
    ops = build_opensees(frame)
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("FullGeneral")
    eigen = np.array(ops.eigen("-fullGenLapack", int(n_modes)))
    ops.wipe()
    frequencies: FloatArray = np.sqrt(eigen) / (2 * np.pi)
    return frequencies


def opensees_newmark(
    frame: Frame,
    node: int,
    dof: str,
    values_n: npt.ArrayLike,
    dt_s: float,
    n_steps: int,
    outputs: Sequence[tuple[int, str]],
    damping: RayleighDamping | None = None,
) -> FloatArray:
    """Newmark (average acceleration) history in OpenSees: BandSPD, ``Linear -factorOnce``.

    Args:
        node, dof: Where the force acts; ``values_n`` its samples at 0, dt, 2 dt, ... [N].
        outputs: ``(node, dof)`` pairs to record.

    Returns:
        Array (n_steps + 1, len(outputs)) [m or rad], first row the initial state (zero).
    """
    ops = build_opensees(frame, damping)
    ops.timeSeries("Path", 1, "-dt", float(dt_s), "-values", *map(float, np.ravel(values_n)))
    ops.pattern("Plain", 1, 1)
    load = [0.0] * 6
    load[DOF_NAMES.index(dof)] = 1.0
    ops.load(node + 1, *load)
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandSPD")
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    out = np.zeros((n_steps + 1, len(outputs)))
    codes = [(n + 1, DOF_NAMES.index(d) + 1) for n, d in outputs]
    for step in range(n_steps):
        if ops.analyze(1, float(dt_s)) != 0:
            raise FEMError(f"OpenSees analysis failed at step {step + 1}")
        out[step + 1] = [ops.nodeDisp(n, d) for n, d in codes]
    ops.wipe()
    return out
