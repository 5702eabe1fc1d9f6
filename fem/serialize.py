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

Every other top-level key must hold an object: application metadata (e.g. where the
model came from), carried along but not read; a list or scalar under an unknown key,
or a key that nearly matches one of the schema's, is refused as a likely typo.  Inside
the entries, unknown keys are refused.

Element y/z are the section principal axes (Iy = ∫z²dA, Iz = ∫y²dA).  On
import ``local_axes`` is used if present (exact rebuild), otherwise
``ref_vector_z`` as local-z reference vector.  A hinge makes the slave node
share the master's translations and all rotations except about ``axis``;
the relative rotation has the spring ``stiffness_nm_per_rad`` (0 = free).
"""

from __future__ import annotations

import difflib
from typing import Any

import numpy as np

from ._types import FloatArray
from ._validate import boolean, choice, describe, finite_array, integer, non_negative, positive, text
from .elements import FORMULATIONS, TORSIONAL_INERTIA_OPTIONS
from .entities import DOF_NAMES
from .errors import FEMInputError
from .material import Material
from .model import Frame
from .sections import Section

__all__ = ["SCHEMA", "UNITS", "frame_from_dict", "frame_to_dict"]

#: Schema identifier written to and required from the dict.
SCHEMA = "fem-frame/2"


def frame_to_dict(frame: Frame) -> dict[str, Any]:
    """Export a frame to a JSON-serialisable dict (schema in module doc).

    Raises:
        FEMInputError: If ``frame`` is not a :class:`~fem.model.Frame`.
    """
    if not isinstance(frame, Frame):
        raise FEMInputError(f"frame must be a fem.Frame, got {describe(frame)}.")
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
        "units": dict(UNITS),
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


#: Units of every number in the document (SI); a document naming others is refused.
UNITS = {"length": "m", "mass": "kg", "time": "s", "force": "N", "angle": "rad", "stress": "Pa"}

# Keys of each kind of entry: {key: required}.
_TOP = {"schema": True, "units": False, "dof_order": False, "nodes": True, "elements": True, "masses": False,
        "supports": False, "hinges": False}
_NODE = {"index": True, "name": False, "xyz_m": True}
_ELEMENT = {"index": False, "name": False, "nodes": True, "formulation": False, "E_pa": True, "G_pa": True,
            "rho_kgm3": True, "area_m2": True, "iy_m4": True, "iz_m4": True, "j_m4": True, "ip_m4": False,
            "shear_area_y_m2": True, "shear_area_z_m2": True, "rotary_inertia": False, "torsional_inertia": False,
            "local_axes": False, "ref_vector_z": False}
_MASS = {"node": True, "mass_kg": True, "inertia_kgm2": False, "offset_m": False, "name": False}
_SUPPORT = {"node": True, "dofs": True}
_HINGE = {"index": False, "name": False, "master": True, "slave": True, "axis": True, "stiffness_nm_per_rad": False,
          "locked": False}
#: Positive numbers of an element entry and their units.
_ELEMENT_POSITIVE = {"E_pa": "Pa", "G_pa": "Pa", "rho_kgm3": "kg/m³", "area_m2": "m²", "iy_m4": "m⁴",
                     "iz_m4": "m⁴", "j_m4": "m⁴", "ip_m4": "m⁴", "shear_area_y_m2": "m²", "shear_area_z_m2": "m²"}


def _entry(value: Any, path: str, keys: dict[str, bool]) -> dict[str, Any]:
    """``value`` checked to be a dict with only the allowed keys and every required one."""
    allowed = ", ".join(f"{k!r}" + ("" if required else " (optional)") for k, required in keys.items())
    if not isinstance(value, dict):
        raise FEMInputError(f"{path} must be an object with the keys {allowed}; got {describe(value)}.")
    unknown = [k for k in value if k not in keys]
    if unknown:
        raise FEMInputError(
            f"{path} has unknown key(s) {', '.join(map(repr, unknown))}; allowed keys are {allowed}. "
            "Check the spelling: an unknown key would otherwise be ignored."
        )
    missing = [k for k, required in keys.items() if required and k not in value]
    if missing:
        raise FEMInputError(f"{path} is missing the key(s) {', '.join(map(repr, missing))}; its keys are {allowed}.")
    return value


def _list(value: Any, path: str) -> list[Any]:
    if not isinstance(value, (list, tuple)):
        raise FEMInputError(f"{path} must be a list, got {describe(value)}.")
    return list(value)


def _node_ref(value: Any, path: str, n_nodes: int) -> int:
    node = integer(value, path)
    if node >= n_nodes:
        raise FEMInputError(f"{path} = {node} is not a node of the document (it has nodes 0..{n_nodes - 1}).")
    return node


def _check_header(data: Any) -> dict[str, Any]:
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        got = data.get("schema") if isinstance(data, dict) else type(data).__name__
        raise FEMInputError(f"expected a dict with schema {SCHEMA!r}, got {got!r}.")
    for key, value in data.items():
        if key in _TOP:
            continue
        near = difflib.get_close_matches(str(key), list(_TOP), n=1, cutoff=0.75)
        if not isinstance(key, str) or not isinstance(value, dict) or near:
            hint = f" Did you mean {near[0]!r}?" if near else ""
            raise FEMInputError(
                f"model has an unknown key {key!r} holding {describe(value)[:60]}; the schema's keys are "
                f"{list(_TOP)}, and any other top-level key must hold an object (application metadata, not "
                f"read).{hint}"
            )
    doc = _entry({k: v for k, v in data.items() if k in _TOP}, "model", _TOP)
    if "units" in doc and doc["units"] != UNITS:
        raise FEMInputError(f"units must be {UNITS} (the document is read in SI units), got {doc['units']!r}.")
    if "dof_order" in doc and doc["dof_order"] != list(DOF_NAMES):
        raise FEMInputError(f"dof_order must be {list(DOF_NAMES)}, got {doc['dof_order']!r}.")
    return doc


def _add_element(f: Frame, e: Any, path: str, k: int) -> None:
    e = _entry(e, path, _ELEMENT)
    if "index" in e and integer(e["index"], f"{path}.index") != k:
        raise FEMInputError(f"{path}.index is {e['index']!r}; elements must be listed in index order 0..n-1.")
    values = {key: positive(e[key], f"{path}.{key}", unit) for key, unit in _ELEMENT_POSITIVE.items() if key in e}
    ends = _list(e["nodes"], f"{path}.nodes")
    if len(ends) != 2:
        raise FEMInputError(f"{path}.nodes must be a list [i, j] of two node indices, got {e['nodes']!r}.")
    i, j = (_node_ref(n, f"{path}.nodes[{q}]", f.n_nodes) for q, n in enumerate(ends))
    axes: FloatArray | None = None
    ref_vector: FloatArray | None = None
    if "local_axes" in e:
        axes = finite_array(e["local_axes"], f"{path}.local_axes", "rows: local x, y, z in world axes", (3, 3))
        if "ref_vector_z" in e:
            ref = finite_array(e["ref_vector_z"], f"{path}.ref_vector_z", "world axes", (3,))
            p = ref - float(ref @ axes[0]) * axes[0]
            pn = float(np.linalg.norm(p))
            if not pn > 0.0 or float(np.abs(p / pn - axes[2]).max()) > 1e-9:
                raise FEMInputError(
                    f"{path}.ref_vector_z {ref.tolist()} disagrees with local_axes[2] {axes[2].tolist()}; "
                    "give one of them, or both consistent (local z = ref_vector_z projected normal to the axis)."
                )
    elif "ref_vector_z" in e:
        ref_vector = finite_array(e["ref_vector_z"], f"{path}.ref_vector_z", "world axes", (3,))
    mat = Material(values["E_pa"], values["G_pa"], values["rho_kgm3"])
    sec = Section(
        area_m2=values["area_m2"],
        iy_m4=values["iy_m4"],
        iz_m4=values["iz_m4"],
        j_m4=values["j_m4"],
        ip_m4=values.get("ip_m4"),
        shear_area_y_m2=values["shear_area_y_m2"],
        shear_area_z_m2=values["shear_area_z_m2"],
    )
    f.add_element(
        i,
        j,
        mat,
        sec,
        formulation=choice(e.get("formulation", "timoshenko"), f"{path}.formulation", FORMULATIONS),
        rotary_inertia=boolean(e.get("rotary_inertia", True), f"{path}.rotary_inertia"),
        torsional_inertia=choice(
            e.get("torsional_inertia", "polar"), f"{path}.torsional_inertia", TORSIONAL_INERTIA_OPTIONS
        ),
        name=text(e.get("name", ""), f"{path}.name"),
        local_axes=axes,
        ref_vector=ref_vector,
    )


def frame_from_dict(data: dict[str, Any]) -> Frame:
    """Rebuild a frame from :func:`frame_to_dict` output.

    Every entry is checked before it is used: an unknown key (a typo would otherwise
    leave a default in place), a missing key, a value of the wrong type or outside its
    range, or a reference to a node that does not exist raises an error naming the
    path of the entry (e.g. ``elements[3].shear_area_y_m2``), the value and what is
    allowed.

    Raises:
        FEMInputError: On a wrong schema, unknown or missing keys, or invalid values.
    """
    doc = _check_header(data)
    f = Frame()
    for k, n in enumerate(_list(doc["nodes"], "nodes")):
        path = f"nodes[{k}]"
        n = _entry(n, path, _NODE)
        if integer(n["index"], f"{path}.index") != k:
            raise FEMInputError(f"{path}.index is {n['index']!r}; nodes must be listed in index order 0..n-1.")
        xyz = finite_array(n["xyz_m"], f"{path}.xyz_m", "m", (3,))
        f.add_node(*xyz.tolist(), name=text(n.get("name", ""), f"{path}.name"))
    for k, e in enumerate(_list(doc["elements"], "elements")):
        path = f"elements[{k}]"
        try:
            _add_element(f, e, path, k)
        except FEMInputError as exc:
            raise _at(path, exc) from None
    for k, m in enumerate(_list(doc.get("masses", []), "masses")):
        path = f"masses[{k}]"
        m = _entry(m, path, _MASS)
        try:
            f.add_mass(
                _node_ref(m["node"], f"{path}.node", f.n_nodes),
                non_negative(m["mass_kg"], f"{path}.mass_kg", "kg"),
                inertia_kgm2=finite_array(m["inertia_kgm2"], f"{path}.inertia_kgm2", "kg·m²") if "inertia_kgm2" in m else None,
                offset_m=finite_array(m["offset_m"], f"{path}.offset_m", "m", (3,)) if "offset_m" in m else None,
                name=text(m.get("name", ""), f"{path}.name"),
            )
        except FEMInputError as exc:
            raise _at(path, exc) from None
    for k, s in enumerate(_list(doc.get("supports", []), "supports")):
        path = f"supports[{k}]"
        s = _entry(s, path, _SUPPORT)
        node = _node_ref(s["node"], f"{path}.node", f.n_nodes)
        dofs = s["dofs"]
        if not (dofs == "all" or isinstance(dofs, (list, tuple))):
            raise FEMInputError(f"{path}.dofs must be a list of DOF names {list(DOF_NAMES)} or 'all', got {dofs!r}.")
        try:
            f.fix(node, dofs)
        except FEMInputError as exc:
            raise _at(f"{path}.dofs", exc) from None
    for k, h in enumerate(_list(doc.get("hinges", []), "hinges")):
        path = f"hinges[{k}]"
        h = _entry(h, path, _HINGE)
        if "index" in h and integer(h["index"], f"{path}.index") != k:
            raise FEMInputError(f"{path}.index is {h['index']!r}; hinges must be listed in index order 0..n-1.")
        try:
            f.add_hinge(
                _node_ref(h["master"], f"{path}.master", f.n_nodes),
                _node_ref(h["slave"], f"{path}.slave", f.n_nodes),
                finite_array(h["axis"], f"{path}.axis", "world axes", (3,)),
                stiffness_nm_per_rad=non_negative(
                    h.get("stiffness_nm_per_rad", 0.0), f"{path}.stiffness_nm_per_rad", "N·m/rad"
                ),
                locked=boolean(h.get("locked", False), f"{path}.locked"),
                name=text(h.get("name", ""), f"{path}.name"),
            )
        except FEMInputError as exc:
            raise _at(path, exc) from None
    return f


def _at(path: str, exc: FEMInputError) -> FEMInputError:
    """``exc`` with the document path in front (unless the message already starts with it)."""
    message = str(exc)
    return FEMInputError(message if message.startswith(path) else f"{path}: {message}")
