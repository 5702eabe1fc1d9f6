"""The geometry of a frame, apart from its topology: where its parts are and how they turn.

A :class:`FrameGeometry` holds everything of a :class:`~fem.model.Frame` that changes when
its parts move while their connections, sections and lengths stay: node coordinates,
element section axes, hinge axes and the orientation and offset of the concentrated
bodies. :meth:`Frame.geometry` reads it, :meth:`Frame.with_geometry` builds the frame
with another one (same nodes, elements, hinges, masses and supports, in the same order),
and :class:`fem.reassembly.FrameAssembler` assembles it again without rebuilding the
frame. :func:`check_geometry` is the one validation both use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._types import FloatArray
from ._validate import finite_array
from .errors import FEMInputError

if TYPE_CHECKING:  # pragma: no cover
    from .model import Frame

__all__ = ["FrameGeometry", "check_geometry"]

#: Tolerance of the orthonormality of a section frame, of the agreement of its local x with
#: the element axis, and of the coincidence of hinge nodes (relative to the frame's size).
GEOMETRY_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class FrameGeometry:
    """Geometry of a frame (SI units, world axes); entity order is the frame's.

    Attributes:
        node_xyz_m: Node coordinates [m], shape (n_nodes, 3).
        element_rotations: Section frame of each element, rows = local x, y, z in world
            axes (dimensionless), shape (n_elements, 3, 3); local x along node i -> node j.
        hinge_axes: Unit pin axis of each hinge, shape (n_hinges, 3).
        mass_inertias_kgm2: Rotary inertia of each concentrated body about its centre of
            mass [kg m^2], shape (n_masses, 3, 3).
        mass_offsets_m: Centre of mass of each body relative to its node [m], shape (n_masses, 3).
    """

    node_xyz_m: FloatArray
    element_rotations: FloatArray
    hinge_axes: FloatArray
    mass_inertias_kgm2: FloatArray
    mass_offsets_m: FloatArray


def check_geometry(frame: Frame, geometry: FrameGeometry) -> tuple[FrameGeometry, FloatArray]:
    """Validate ``geometry`` for ``frame``; returns it as float arrays and the element lengths [m].

    Raises:
        FEMInputError: On a wrong shape or a non-finite entry, an element rotation that is
            not right-handed orthonormal or whose local x is not its axis, a zero-length
            element, a hinge whose nodes do not coincide or whose axis is not a unit
            vector, or an inertia that is not symmetric positive semi-definite (the
            offending entity is named).
    """
    if not isinstance(geometry, FrameGeometry):
        raise FEMInputError(f"geometry must be a fem.FrameGeometry, got {type(geometry).__name__}.")
    ne, nh, nm = len(frame.elements), len(frame.hinges), len(frame.masses)
    xyz = finite_array(geometry.node_xyz_m, "geometry node_xyz_m", "m", (frame.n_nodes, 3))
    rot = finite_array(geometry.element_rotations, "geometry element_rotations", "dimensionless", (ne, 3, 3))
    axes = finite_array(geometry.hinge_axes, "geometry hinge_axes", "dimensionless", (nh, 3))
    inertia = finite_array(geometry.mass_inertias_kgm2, "geometry mass_inertias_kgm2", "kg m^2", (nm, 3, 3))
    offset = finite_array(geometry.mass_offsets_m, "geometry mass_offsets_m", "m", (nm, 3))
    size = max(float(np.linalg.norm(xyz.max(axis=0) - xyz.min(axis=0))) if xyz.size else 1.0, 1e-9)
    lengths = np.zeros(ne)
    if ne:
        ij = np.array([(e.node_i, e.node_j) for e in frame.elements])
        d = xyz[ij[:, 1]] - xyz[ij[:, 0]]
        lengths = np.linalg.norm(d, axis=1)
        short = np.flatnonzero(lengths <= 1e-9 * size)
        if short.size:
            raise FEMInputError(f"{frame.elements[int(short[0])].label()} has zero length ({lengths[short[0]]:g} m) in this geometry.")
        err = np.abs(np.einsum("eij,ekj->eik", rot, rot) - np.eye(3)).max(axis=(1, 2))
        err = np.maximum(err, np.abs(rot[:, 0] - d / lengths[:, None]).max(axis=1))
        err = np.where(np.linalg.det(rot) > 0, err, np.inf)
        bad = np.flatnonzero(err > GEOMETRY_RTOL)
        if bad.size:
            e = frame.elements[int(bad[0])]
            raise FEMInputError(
                f"{e.label()}: its section frame {rot[bad[0]].tolist()} must be right-handed orthonormal with "
                f"local x along node {e.node_i} -> node {e.node_j} (error {err[bad[0]]:.3g})."
            )
    if nh:
        norms = np.linalg.norm(axes, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > GEOMETRY_RTOL)
        if bad.size:
            raise FEMInputError(f"{frame.hinges[int(bad[0])].label()}: axis {axes[bad[0]].tolist()} is not a unit vector.")
        ms = np.array([(h.master, h.slave) for h in frame.hinges])
        gap = np.linalg.norm(xyz[ms[:, 0]] - xyz[ms[:, 1]], axis=1)
        bad = np.flatnonzero(gap > GEOMETRY_RTOL * size + 1e-12)
        if bad.size:
            h = frame.hinges[int(bad[0])]
            raise FEMInputError(f"{h.label()}: nodes {h.master} and {h.slave} are {gap[bad[0]]:g} m apart in this geometry; hinge nodes must coincide.")
    if nm:
        scale = np.maximum(np.abs(inertia).max(axis=(1, 2)), 1e-300)
        asym = np.abs(inertia - inertia.transpose(0, 2, 1)).max(axis=(1, 2)) > 1e-12 * scale
        low = np.linalg.eigvalsh(0.5 * (inertia + inertia.transpose(0, 2, 1)))[:, 0] < -1e-12 * scale
        bad = np.flatnonzero(asym | low)
        if bad.size:
            raise FEMInputError(
                f"mass {int(bad[0])} ({frame.masses[int(bad[0])].name!r}): inertia {inertia[bad[0]].tolist()} kg m^2 "
                "must be symmetric positive semi-definite."
            )
        inertia = 0.5 * (inertia + inertia.transpose(0, 2, 1))
    return FrameGeometry(xyz, rot, axes, inertia, offset), lengths
