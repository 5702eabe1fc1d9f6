"""Fuzz test of the FEM layer's entry points (hypothesis).

Property, for every generated input: the call either raises one of the FEM layer's own
errors (:class:`fem.FEMError`, whose subclasses are ``FEMInputError`` and
``MechanismError``) or returns a valid result — never another exception type, never
NaN/inf in a result.  The inputs are mutated model documents for
:func:`fem.frame_from_dict`, random sequences of :class:`fem.Frame` building calls, and
random :func:`fem.simulate` options on a small model.

Deterministic and bounded: ``derandomize=True`` (the examples follow from the test's
code, not from a random seed or a saved database), a fixed number of examples per test,
and inputs whose accepted step counts stay small (the step and memory limits of
``simulate`` are exercised by counts far above them, refused before any work).
"""

from __future__ import annotations

import copy
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cmrobot import fem

FUZZ = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

AL = fem.ALUMINIUM_6061_T6

#: Values that replace a document entry: wrong types, non-finite and extreme numbers,
#: empty and nested containers, and ordinary numbers.
ODD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-3, max_value=12),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 1e-100, 1e100, 5e-324]),
    st.text(max_size=4),
    st.sampled_from(["ux", "all", "timoshenko", "paper", "polar", "fem-frame/2"]),
    st.lists(st.floats(min_value=-2.0, max_value=2.0), max_size=4),
    st.lists(st.lists(st.floats(min_value=-2.0, max_value=2.0), min_size=3, max_size=3), max_size=4),
    st.lists(st.integers(min_value=-1, max_value=12), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


def mostly(valid, odd=ODD_VALUES, weight=6):
    """``valid`` about ``weight`` times out of ``weight + 1``, else an odd value (so that a
    call with several arguments is often valid as a whole and reaches the computation)."""
    return st.sampled_from(range(weight + 1)).flatmap(lambda i: odd if i == weight else valid)


def often(valid, odd=ODD_VALUES):
    """``valid`` 12 times out of 13: for calls with many arguments (simulate has ten)."""
    return mostly(valid, odd, weight=12)


def base_document() -> dict:
    """A valid document: two members joined by a sprung hinge, masses, a clamp."""
    f = fem.Frame()
    a = f.add_node(0.0, 0.0, 0.0, name="base")
    b = f.add_node(0.3, 0.0, 0.1)
    c = f.add_node(0.3, 0.0, 0.1)
    d = f.add_node(0.5, 0.2, 0.1, name="tip")
    f.add_member(a, b, 2, AL, fem.rectangle(0.02, 0.03), ref_vector=(0.0, 0.0, 1.0))
    f.add_member(c, d, 2, AL, fem.hollow_rectangle(0.04, 0.03, 0.003), roll_rad=0.3)
    f.add_hinge(b, c, (0.0, 0.0, 1.0), stiffness_nm_per_rad=500.0, name="joint")
    f.add_mass(d, 0.4, inertia_kgm2=(1e-4, 2e-4, 3e-4), offset_m=(0.01, 0.0, 0.0))
    f.add_mass(b, 1.0)
    f.fix(a)
    return fem.frame_to_dict(f)


BASE = base_document()


def paths(node, prefix=()):
    """Every path (tuple of keys/indices) into a nested dict/list document."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += paths(v, prefix + (i,))
    return out


PATHS = paths(BASE)


def apply(doc, path, op, value):
    """Scale (numbers), replace, delete or add-next-to the entry at ``path`` (no-op if the path is gone)."""
    parent = doc
    for key in path[:-1]:
        try:
            parent = parent[key]
        except (KeyError, IndexError, TypeError):
            return
    last = path[-1]
    if not isinstance(parent, (dict, list)) or (isinstance(parent, list) and not (
            isinstance(last, int) and 0 <= last < len(parent))) or (isinstance(parent, dict) and last not in parent):
        return
    if op == "scale":
        old = parent[last]
        if isinstance(old, (int, float)) and not isinstance(old, bool) and isinstance(value, float):
            parent[last] = old * value  # a plausible edit: same type, another magnitude or sign
    elif op == "replace":
        parent[last] = value
    elif op == "delete":
        del parent[last]
    elif op == "add" and isinstance(parent, dict):
        parent[f"{last}_x"] = value  # an unknown key next to a known one (a typo)
    elif op == "add":
        parent.append(copy.deepcopy(parent[last]))  # a duplicated entry


def assert_valid_system(system: fem.AssembledSystem) -> None:
    for A in (system.stiffness, system.mass, system.transform):
        assert np.all(np.isfinite(A.data))


def analyse(frame: fem.Frame) -> None:
    """Assemble and solve a frame; every step must give finite numbers or raise FEMError."""
    system = frame.assemble()
    assert_valid_system(system)
    modes = fem.modal_analysis(system, min(6, system.n_dof))
    assert np.all(np.isfinite(modes.frequencies_hz)) and np.all(np.isfinite(modes.modes_full))
    assert np.all(modes.frequencies_hz >= 0.0)
    again = fem.frame_from_dict(fem.frame_to_dict(frame))
    assert again.n_nodes == frame.n_nodes and len(again.elements) == len(frame.elements)


def clean_or_valid(call):
    """Run ``call``; an FEMError is a clean refusal, anything else must propagate to fail."""
    try:
        call()
    except fem.FEMError as exc:
        assert str(exc)  # a message, naming what was wrong
        return False
    return True


@FUZZ
@given(st.lists(
    st.one_of(
        st.tuples(st.sampled_from(PATHS), st.just("scale"), st.sampled_from([0.5, 2.0, 1e-3, 1e3, -1.0, 0.0, 1e-60, 1e60])),
        st.tuples(st.sampled_from(PATHS), st.just("scale"), st.floats(0.9, 1.1)),
        st.tuples(st.sampled_from(PATHS), st.sampled_from(["replace", "delete", "add"]), ODD_VALUES),
    ),
    min_size=1, max_size=3))
def test_mutated_documents(mutations):
    doc = copy.deepcopy(BASE)
    for path, op, value in mutations:
        apply(doc, path, op, value)
    clean_or_valid(lambda: analyse(fem.frame_from_dict(doc)))


#: Arguments of Frame building calls: mostly plausible, sometimes wrong.
#: Accepted (|x| <= 1e100, positives >= 1e-100) but extreme magnitudes: they must not
#: overflow to inf/NaN inside the computation.
EXTREME = st.sampled_from([1e-100, 1e-60, 1e-20, 1e20, 1e60, 1e100])
COORD = mostly(st.floats(min_value=-1.0, max_value=1.0))
NODE = mostly(st.integers(min_value=0, max_value=6), weight=10)
MATERIAL = mostly(st.one_of(
    st.just(AL),
    st.builds(fem.Material, st.floats(1e5, 1e12), st.floats(1e5, 1e12), st.floats(1.0, 1e4)),
    st.builds(fem.Material, EXTREME, EXTREME, EXTREME),
))
SECTION = mostly(st.one_of(
    st.just(fem.rectangle(0.02, 0.03)),
    st.builds(fem.circle, st.floats(1e-3, 0.1)),
    st.builds(fem.Section, st.floats(1e-6, 1e-2), st.floats(1e-12, 1e-5), st.floats(1e-12, 1e-5), st.floats(1e-12, 1e-5)),
    st.builds(fem.Section, EXTREME, EXTREME, EXTREME, EXTREME, shear_area_y_m2=st.one_of(st.none(), EXTREME)),
))
VECTOR = mostly(st.lists(st.floats(min_value=-1.0, max_value=1.0), min_size=3, max_size=3))
ADD_NODE = st.tuples(st.just("add_node"), st.tuples(COORD, COORD, COORD),
                     st.fixed_dictionaries({}, optional={"name": mostly(st.text(max_size=3))}))
CALLS = st.one_of(
    ADD_NODE,
    st.tuples(st.just("add_element"), st.tuples(NODE, NODE, MATERIAL, SECTION),
              st.fixed_dictionaries({}, optional={"formulation": mostly(st.sampled_from(fem.FORMULATIONS)),
                                                  "ref_vector": VECTOR, "roll_rad": COORD,
                                                  "rotary_inertia": mostly(st.booleans())})),
    st.tuples(st.just("add_member"), st.tuples(NODE, NODE, mostly(st.integers(1, 4)), MATERIAL, SECTION),
              st.fixed_dictionaries({}, optional={"ref_vector": VECTOR})),
    st.tuples(st.just("add_mass"), st.tuples(NODE, mostly(st.one_of(st.floats(0.0, 5.0), EXTREME))),
              st.fixed_dictionaries({}, optional={"inertia_kgm2": VECTOR, "offset_m": VECTOR})),
    st.tuples(st.just("fix"), st.tuples(NODE, mostly(st.one_of(st.just("all"), st.lists(st.sampled_from(fem.DOF_NAMES), max_size=3)))),
              st.just({})),
    st.tuples(st.just("add_hinge"), st.tuples(NODE, NODE, VECTOR),
              st.fixed_dictionaries({}, optional={"stiffness_nm_per_rad": mostly(st.floats(0.0, 1e4)),
                                                  "locked": mostly(st.booleans())})),
)


@FUZZ
@given(st.lists(ADD_NODE, min_size=2, max_size=5), st.lists(CALLS, min_size=1, max_size=10))
def test_frame_building_calls(nodes, calls):
    f = fem.Frame()
    for method, args, kwargs in nodes + calls:
        clean_or_valid(lambda m=method, a=args, k=kwargs: getattr(f, m)(*a, **k))
    # whatever was accepted must be a model that analyses cleanly
    clean_or_valid(lambda: analyse(f))


def small_system(material, tip_mass_kg):
    f = fem.Frame()
    a, b = f.add_node(0.0, 0.0, 0.0), f.add_node(0.4, 0.0, 0.1)
    f.add_member(a, b, 3, material, fem.rectangle(0.02, 0.03), ref_vector=(0.0, 0.3, 1.0))
    f.add_mass(b, tip_mass_kg, inertia_kgm2=(1e-4 * tip_mass_kg,) * 3)
    f.fix(a)
    return f.assemble(), b


# an aluminium cantilever, and an extreme one (E = 1e100 Pa, rho = 1e-100 kg/m^3: omega ~ 1e100
# rad/s, omega dt ~ 1e96) that must still give finite responses or clean errors
SYSTEMS = [small_system(AL, 0.5), small_system(fem.Material(1e100, 4e99, 1e-100), 1e-100)]
SYSTEM, TIP = SYSTEMS[0]
MODES = [fem.modal_analysis(system) for system, _ in SYSTEMS]

HISTORY = mostly(st.one_of(
    st.builds(fem.RectangularPulse, mostly(st.floats(-100.0, 100.0)), mostly(st.floats(1e-4, 0.01))),
    st.builds(fem.HalfSinePulse, st.floats(-100.0, 100.0), st.floats(1e-4, 0.01), mostly(st.floats(0.0, 0.01))),
    st.builds(fem.SampledHistory, st.just([0.0, 1e-3, 2e-3]), st.lists(mostly(st.floats(-50.0, 50.0)), min_size=3, max_size=3)),
))
LOAD = mostly(st.one_of(
    st.builds(fem.NodalLoad, HISTORY, mostly(st.one_of(st.just(TIP), st.integers(0, SYSTEM.n_nodes))),
              mostly(st.sampled_from(fem.DOF_NAMES))),
    st.builds(fem.VectorLoad, HISTORY, mostly(st.just(np.eye(SYSTEM.n_full_dof)[6 * TIP + 1]))),
))
#: (dt_s, number of steps): accepted runs stay below a few hundred steps; extreme
#: counts must be refused up front.
STEPPING = mostly(
    st.tuples(st.floats(1e-5, 1e-3), st.integers(1, 300).map(float)),
    st.one_of(st.tuples(st.floats(1e-5, 1e-3), st.sampled_from([1.1e7, 1e9, 1e30, 0.5, 1e-3])),
              st.tuples(ODD_VALUES, st.just(100.0))),
)


def catching(builder):
    """A strategy drawing from ``builder`` that yields the FEMError instead when the build is refused."""
    def build(draw):
        try:
            return draw(builder)
        except fem.FEMError as exc:
            return exc
    return st.composite(lambda draw: build(draw))()


@FUZZ
@given(
    stepping=STEPPING,
    method=often(st.sampled_from(fem.METHODS)),
    loads=often(st.lists(catching(LOAD), max_size=2)),
    damping=often(st.one_of(st.none(), catching(st.builds(fem.RayleighDamping, often(st.floats(0.0, 50.0)),
                                                           often(st.floats(0.0, 1e-4)))))),
    gamma=often(st.one_of(st.just(0.5), st.floats(0.5, 1.0)), st.one_of(st.floats(0.3, 1.2), ODD_VALUES)),
    beta=often(st.one_of(st.just(0.25), st.floats(0.05, 0.6)), st.one_of(st.floats(-0.1, 1.2), ODD_VALUES)),
    n_modes=often(st.one_of(st.none(), st.integers(-1, SYSTEM.n_dof + 1))),
    outputs=often(st.one_of(st.just([(TIP, "uy")]),
                             st.lists(st.tuples(NODE, often(st.sampled_from(fem.DOF_NAMES))), min_size=1, max_size=3))),
    extra=st.fixed_dictionaries({}, optional={
        "record_energy": often(st.booleans()),
        "newmark_solver": often(st.sampled_from(["auto", "dense", "banded", "sparse"])),
        "initial_velocity": often(st.just(1e-3 * MODES[0].modes_full[:, 0])),
        "modal": often(st.sampled_from(MODES)),
    }),
    which=st.sampled_from([0, 0, 1]),
)
def test_simulate_options(stepping, method, loads, damping, gamma, beta, n_modes, outputs, extra, which):
    system = SYSTEMS[which][0]
    dt, steps = stepping
    if isinstance(loads, list) and any(isinstance(ld, fem.FEMError) for ld in loads):
        return  # building a load was refused cleanly: nothing to simulate
    if isinstance(damping, fem.FEMError):
        return
    duration = dt * steps if isinstance(dt, float) and math.isfinite(dt) else 0.01

    def run():
        r = fem.simulate(system, duration_s=duration, dt_s=dt, outputs=outputs, loads=loads, damping=damping,
                         method=method, gamma=gamma, beta=beta, n_modes=n_modes, **extra)
        assert r.displacement.shape == (r.t_s.size, len(r.outputs))
        assert np.all(np.isfinite(r.displacement)) and np.all(np.isfinite(r.t_s))
        assert r.energy_j is None or np.all(np.isfinite(r.energy_j))
        assert np.all(np.diff(r.t_s) > 0.0)

    clean_or_valid(run)
