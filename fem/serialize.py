"""Export/import of a :class:`~fem.model.Frame` to/from a JSON-able dict.

The dict fully determines the model, so another FE code can rebuild exactly
the same K and M.  Schema ``"fem-frame/2"`` (all SI units; indices 0-based)::

    {
      "schema": "fem-frame/2",
      "units": {"length": "m", "mass": "kg", "time": "s", "force": "N",
                "angle": "rad", "stress": "Pa"},
      "dof_order": ["ux", "uy", "uz", "rx", "ry", "rz"],
      "nodes": [{"index": 0, "name": "", "xyz_m": [x, y, z]}, ...],
      "elements": [{
          "index": 0, "name": "", "nodes": [i, j],
          "formulation": "timoshenko" | "euler-bernoulli" | "paper",
          "E_pa": E, "G_pa": G, "rho_kgm3": rho,
          "area_m2": A, "iy_m4": Iy, "iz_m4": Iz, "j_m4": J, "ip_m4": Ip,
          "shear_area_y_m2": Asy, "shear_area_z_m2": Asz,  # shear along local y, z
          "rotary_inertia": true,            # bending rotary inertia rho*I
          "torsional_inertia": "polar" | "torsion_constant",   # rho*Ip | rho*J
          "local_axes": [[x...], [y...], [z...]],  # rows: local axes in world
          "ref_vector_z": [zx, zy, zz]       # = local_axes[2] (OpenSees vecxz)
      }, ...],
      "masses": [{"node": n, "mass_kg": m, "inertia_kgm2": [[3x3]] (about the centre of mass),
                  "offset_m": [dx, dy, dz] (centre of mass from the node; optional), "name": ""}],
      "supports": [{"node": n, "dofs": ["ux", ...]}],
      "hinges": [{"index": h, "name": "", "master": a, "slave": b,
                  "axis": [ax, ay, az], "stiffness_nm_per_rad": k_rot,
                  "locked": false}]
    }

Element y/z are the section principal axes (Iy = ∫z²dA, Iz = ∫y²dA).  On
import ``local_axes`` is used if present (exact rebuild), otherwise
``ref_vector_z`` as local-z reference vector.  A hinge makes the slave node
share the master's translations and all rotations except about ``axis``;
the relative rotation has the spring ``stiffness_nm_per_rad`` (0 = free).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .entities import DOF_NAMES
from .errors import FEMInputError
from .material import Material
from .model import Frame
from .sections import Section

__all__ = ["SCHEMA", "frame_from_dict", "frame_to_dict"]

#: Schema identifier written to and required from the dict.
SCHEMA = "fem-frame/2"


def frame_to_dict(frame: Frame) -> dict[str, Any]:
    """Export a frame to a JSON-serialisable dict (schema in module doc)."""
    elems = []
    for e in frame.elements:
        p = e.properties
        elems.append(
            {
                "index": e.index,
                "name": e.name,
                "nodes": [e.node_i, e.node_j],
                "formulation": e.formulation,
                "E_pa": p.E_pa,
                "G_pa": p.G_pa,
                "rho_kgm3": p.rho_kgm3,
                "area_m2": p.area_m2,
                "iy_m4": p.iy_m4,
                "iz_m4": p.iz_m4,
                "j_m4": p.j_m4,
                "ip_m4": p.ip_m4,
                "shear_area_y_m2": p.shear_area_y_m2,
                "shear_area_z_m2": p.shear_area_z_m2,
                "rotary_inertia": e.rotary_inertia,
                "torsional_inertia": e.torsional_inertia,
                "local_axes": np.asarray(e.rotation).tolist(),
                "ref_vector_z": np.asarray(e.rotation[2]).tolist(),
            }
        )
    return {
        "schema": SCHEMA,
        "units": {"length": "m", "mass": "kg", "time": "s", "force": "N", "angle": "rad", "stress": "Pa"},
        "dof_order": list(DOF_NAMES),
        "nodes": [{"index": n.index, "name": n.name, "xyz_m": n.xyz_m.tolist()} for n in frame.nodes],
        "elements": elems,
        "masses": [
            {"node": m.node, "mass_kg": m.mass_kg, "inertia_kgm2": m.inertia_kgm2.tolist(),
             "offset_m": m.offset_m.tolist(), "name": m.name}
            for m in frame.masses
        ],
        "supports": [{"node": n, "dofs": list(d)} for n, d in frame.supports.items()],
        "hinges": [
            {
                "index": h.index,
                "name": h.name,
                "master": h.master,
                "slave": h.slave,
                "axis": h.axis.tolist(),
                "stiffness_nm_per_rad": h.stiffness_nm_per_rad,
                "locked": h.locked,
            }
            for h in frame.hinges
        ],
    }


def _get(d: dict, key: str, where: str):
    try:
        return d[key]
    except (KeyError, TypeError):
        raise FEMInputError(f"{where}: missing key {key!r}.") from None


def frame_from_dict(data: dict[str, Any]) -> Frame:
    """Rebuild a frame from :func:`frame_to_dict` output.

    Raises:
        FEMInputError: On a wrong schema, missing keys or invalid values.
    """
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        got = data.get("schema") if isinstance(data, dict) else type(data).__name__
        raise FEMInputError(f"expected a dict with schema {SCHEMA!r}, got {got!r}.")
    f = Frame()
    for k, n in enumerate(_get(data, "nodes", "model")):
        if _get(n, "index", f"nodes[{k}]") != k:
            raise FEMInputError(f"nodes[{k}] has index {n['index']!r}; nodes must be listed in index order 0..n-1.")
        f.add_node(*_get(n, "xyz_m", f"nodes[{k}]"), name=n.get("name", ""))
    for k, e in enumerate(_get(data, "elements", "model")):
        w = f"elements[{k}]"
        mat = Material(_get(e, "E_pa", w), _get(e, "G_pa", w), _get(e, "rho_kgm3", w))
        sec = Section(
            area_m2=_get(e, "area_m2", w),
            iy_m4=_get(e, "iy_m4", w),
            iz_m4=_get(e, "iz_m4", w),
            j_m4=_get(e, "j_m4", w),
            ip_m4=e.get("ip_m4"),
            shear_area_y_m2=_get(e, "shear_area_y_m2", w),
            shear_area_z_m2=_get(e, "shear_area_z_m2", w),
        )
        i, j = _get(e, "nodes", w)
        orient: dict[str, Any] = {}
        if "local_axes" in e:
            orient["local_axes"] = e["local_axes"]
        elif "ref_vector_z" in e:
            orient["ref_vector"] = e["ref_vector_z"]
        f.add_element(
            i,
            j,
            mat,
            sec,
            formulation=e.get("formulation", "timoshenko"),
            rotary_inertia=e.get("rotary_inertia", True),
            torsional_inertia=e.get("torsional_inertia", "polar"),
            name=e.get("name", ""),
            **orient,
        )
    for k, m in enumerate(data.get("masses", [])):
        f.add_mass(
            _get(m, "node", f"masses[{k}]"),
            _get(m, "mass_kg", f"masses[{k}]"),
            inertia_kgm2=m.get("inertia_kgm2"),
            offset_m=m.get("offset_m"),
            name=m.get("name", ""),
        )
    for k, s in enumerate(data.get("supports", [])):
        f.fix(_get(s, "node", f"supports[{k}]"), _get(s, "dofs", f"supports[{k}]"))
    for k, h in enumerate(data.get("hinges", [])):
        w = f"hinges[{k}]"
        f.add_hinge(
            _get(h, "master", w),
            _get(h, "slave", w),
            _get(h, "axis", w),
            stiffness_nm_per_rad=h.get("stiffness_nm_per_rad", 0.0),
            locked=h.get("locked", False),
            name=h.get("name", ""),
        )
    return f
