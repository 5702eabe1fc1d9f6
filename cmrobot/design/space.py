"""Design spaces: which model parameters a search may change, within which bounds, for which
configuration(s), judged by which objectives and constraints -- read from YAML and checked
before any evaluation runs.

A space file (SI units as each parameter's name says: ``_m`` metres, ``_kg`` kilograms,
``_deg`` degrees, ``_nm_per_rad`` N m/rad, ...)::

    name: sections and reducers of D          # label (optional)
    config: D                                 # one of A-D, or a list [A, B, C, D]: the
                                              # configuration becomes a discrete variable
    fixed:                                    # parameter values every design shares (optional;
      motor4_mass_kg: 3.0                     # the rest are the shipped set's)
    free:                                     # the design variables: name: [lower, upper]
      big_arm_h_m: [0.05, 0.12]               # in the parameter's unit, or a mapping
      reducer_stiffness_nm_per_rad:           # {lower, upper, unit} whose unit must be
        {lower: 1.0e5, upper: 1.0e7, unit: N m/rad}   # the parameter's own
    objectives: [extreme_cycles_per_hour, moving_mass_kg]   # at least two (OBJECTIVES)
    constraints: [reach, ratings, payload]    # optional, default all three (CONSTRAINTS)
    evaluation:                               # the cheap evaluation's settings (optional)
      frequency_grid: 3                       # points per axis of the (theta2, thetaA3) grid
      tolerance_m: 1.0e-4                     # settling tolerance of A13 [m]
      rate_hz: 500                            # sampling rate of the legs [Hz]
      n_modes: 20                             # modes of the flexible responses
      payload_kg: null                        # box mass [kg]; null: the pattern's box_mass_kg
      shaper: zv                              # scheduled shaper of extreme_shaped_cycles_per_hour:
                                              # zv, zvd or ei
      shaper_grid: 5                          # its mode map's points per axis (host angles)
      section_elements_per_area: 400          # mesh of the sections' warping analysis (largest
                                              # triangle = area / this; the library's 400 by
                                              # default; 100: 3 x faster sections, objectives
                                              # within 1.3e-4, see docs/design.md)

Everything is refused with an :class:`~cmrobot.errors.InputError` naming the key, the value
and what is allowed: an unknown parameter, a bound outside the parameter's physical range
(:attr:`cmrobot.rigid.params.ParameterSpec.bounds`, lengths and masses > 0), ``lower >=
upper``, a parameter both fixed and free, no free parameter, fewer than two objectives, and a
space whose centre is not a valid parameter set (e.g. a tube wall thicker than half its
section everywhere).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cmrobot.errors import InputError, ParameterError
from cmrobot.io import read_yaml_file

__all__ = ["CONFIGURATION_VARIABLE", "EVALUATION_DEFAULTS", "DesignSpace", "FreeParameter", "load_space", "space_from_dict"]

#: The name of the discrete configuration variable when ``config`` is a list.
CONFIGURATION_VARIABLE = "config"
#: Keys of a space file.
KEYS = ("name", "config", "fixed", "free", "objectives", "constraints", "evaluation")
#: The cheap evaluation's settings and their defaults (see :mod:`cmrobot.design.evaluate`).
EVALUATION_DEFAULTS = {"frequency_grid": 3, "tolerance_m": 1.0e-4, "rate_hz": 500.0, "n_modes": 20, "payload_kg": None,
                       "shaper": "zv", "shaper_grid": 5, "section_elements_per_area": 400}
#: The shapers of the ``extreme_shaped_cycles_per_hour`` objective (scheduled from the mode map).
SHAPERS = ("zv", "zvd", "ei")
#: Allowed ranges of the evaluation settings.
_EVALUATION_RANGES = {"frequency_grid": (2, 21), "tolerance_m": (1e-7, 1e-1), "rate_hz": (50.0, 5000.0), "n_modes": (1, 200),
                      "payload_kg": (0.0, 1000.0), "shaper_grid": (2, 41),
                      "section_elements_per_area": (10, 20000)}


@dataclass(frozen=True)
class FreeParameter:
    """One design variable.

    Attributes:
        name: The parameter's key (:data:`cmrobot.rigid.params.PARAMETERS`).
        lower, upper: Its bounds, in :attr:`unit`.
        unit: The parameter's unit (from its name).
    """

    name: str
    lower: float
    upper: float
    unit: str

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"name": self.name, "lower": self.lower, "upper": self.upper, "unit": self.unit}


@dataclass(frozen=True)
class DesignSpace:
    """A checked design space (module docstring).

    Attributes:
        name: Label.
        configs: The configurations a design may have (one: fixed; several: a discrete variable).
        fixed: Parameter values every design shares (on top of the shipped set).
        free: The design variables, in file order.
        objectives: Objective names (:data:`cmrobot.design.evaluate.OBJECTIVES`).
        constraints: Constraint names (:data:`cmrobot.design.evaluate.CONSTRAINTS`).
        evaluation: The cheap evaluation's settings (:data:`EVALUATION_DEFAULTS`).
        source: The file it was read from ("" when built from a mapping).
    """

    name: str
    configs: tuple[str, ...]
    fixed: dict
    free: tuple[FreeParameter, ...]
    objectives: tuple[str, ...]
    constraints: tuple[str, ...]
    evaluation: dict
    source: str = field(default="", compare=False)

    @property
    def n_var(self) -> int:
        """Number of design variables (free parameters, plus one for several configurations)."""
        return len(self.free) + (1 if len(self.configs) > 1 else 0)

    @property
    def variable_names(self) -> list[str]:
        """Names of the design variables, in the order of a design vector."""
        return [p.name for p in self.free] + ([CONFIGURATION_VARIABLE] if len(self.configs) > 1 else [])

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of a design vector (the configuration variable: 0)."""
        return np.array([p.lower for p in self.free] + ([0.0] if len(self.configs) > 1 else []))

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of a design vector (the configuration variable: the number of configurations)."""
        return np.array([p.upper for p in self.free] + ([float(len(self.configs))] if len(self.configs) > 1 else []))

    def decode(self, x) -> tuple[str, dict]:
        """``(config, parameter overrides)`` of a design vector ``x`` (the configuration
        variable in [0, n) is floored to an index of :attr:`configs`)."""
        x = np.asarray(x, dtype=float)
        params = dict(self.fixed)
        params.update({p.name: float(v) for p, v in zip(self.free, x[: len(self.free)])})
        if len(self.configs) == 1:
            return self.configs[0], params
        index = min(int(math.floor(float(x[-1]))), len(self.configs) - 1)
        return self.configs[max(index, 0)], params

    def digest(self) -> str:
        """SHA-256 of what the space is (everything but its file name)."""
        text = json.dumps(self.to_dict(with_source=False), sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def to_dict(self, *, with_source: bool = True) -> dict:
        """JSON-ready."""
        out = {"name": self.name, "configs": list(self.configs), "fixed": dict(self.fixed),
               "free": [p.to_dict() for p in self.free], "objectives": list(self.objectives),
               "constraints": list(self.constraints), "evaluation": dict(self.evaluation)}
        if with_source:
            out["source"] = self.source
        return out


def _where(source: str) -> str:
    return f" in {source}" if source else ""


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(float(value))


def _configs(value, source: str) -> tuple[str, ...]:
    from cmrobot.rigid import CONFIGURATIONS

    names = [value] if isinstance(value, str) else value
    allowed = f"one of {', '.join(CONFIGURATIONS)} or a list of them, e.g. D or [A, D]"
    if not isinstance(names, (list, tuple)) or not names or not all(isinstance(c, str) for c in names):
        raise InputError(f"design space key 'config' = {value!r}{_where(source)} must be {allowed}")
    bad = [c for c in names if c not in CONFIGURATIONS]
    if bad:
        raise InputError(f"design space key 'config' = {value!r}{_where(source)}: unknown configuration(s) {bad}; {allowed}")
    if len(set(names)) != len(names):
        raise InputError(f"design space key 'config' = {value!r}{_where(source)} names a configuration twice")
    return tuple(names)


def _bounds(name: str, value, source: str) -> FreeParameter:
    from cmrobot.rigid.params import PARAMETERS

    if name not in PARAMETERS:
        raise InputError(f"design space{_where(source)}: unknown parameter {name!r} in 'free'; valid names are: "
                         f"{', '.join(sorted(PARAMETERS))}")
    spec = PARAMETERS[name]
    shape = f"[lower, upper] in {spec.unit} or {{lower: ..., upper: ..., unit: {spec.unit}}}"
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"lower", "upper", "unit"})
        if unknown or "lower" not in value or "upper" not in value:
            raise InputError(f"free parameter {name!r} = {dict(value)!r}{_where(source)} must be {shape}")
        if "unit" in value and value["unit"] != spec.unit:
            raise InputError(f"free parameter {name!r}{_where(source)} is given in {value['unit']!r}, but its unit is "
                             f"{spec.unit!r} ({spec.doc}); give the bounds in {spec.unit}")
        lower, upper = value["lower"], value["upper"]
    elif isinstance(value, (list, tuple)) and len(value) == 2:
        lower, upper = value
    else:
        raise InputError(f"free parameter {name!r} = {value!r}{_where(source)} must be {shape}")
    if not (_number(lower) and _number(upper)):
        raise InputError(f"free parameter {name!r} = {value!r}{_where(source)}: the bounds must be finite numbers ({shape})")
    lower, upper = float(lower), float(upper)
    low, high = spec.bounds
    physical = f"[{low:g}, {high:g}] {spec.unit}" + (" and > 0" if spec.kind == "positive" else "")
    for what, bound in (("lower", lower), ("upper", upper)):
        if not (low <= bound <= high) or (spec.kind == "positive" and bound <= 0):
            raise InputError(f"free parameter {name!r}{_where(source)}: {what} bound {bound:g} {spec.unit} is outside the "
                             f"parameter's physical range {physical} ({spec.doc})")
    if not lower < upper:
        raise InputError(f"free parameter {name!r}{_where(source)}: lower bound {lower:g} must be < upper bound {upper:g} "
                         f"{spec.unit} (an interval of one value is not free: put it in 'fixed')")
    return FreeParameter(name, lower, upper, spec.unit)


def _names(key: str, value, allowed: Mapping, source: str, *, minimum: int) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise InputError(f"design space key {key!r} = {value!r}{_where(source)} must be a list of names from "
                         f"{', '.join(allowed)}")
    unknown = [v for v in value if v not in allowed]
    if unknown:
        raise InputError(f"design space key {key!r}{_where(source)}: unknown name(s) {unknown}; allowed: {', '.join(allowed)}")
    if len(set(value)) != len(value):
        raise InputError(f"design space key {key!r} = {list(value)!r}{_where(source)} names one twice")
    if len(value) < minimum:
        raise InputError(f"design space key {key!r} = {list(value)!r}{_where(source)} needs at least {minimum} names "
                         f"(a multi-objective search; allowed: {', '.join(allowed)})")
    return tuple(value)


def _evaluation(value, source: str) -> dict:
    if value is None:
        return dict(EVALUATION_DEFAULTS)
    if not isinstance(value, Mapping):
        raise InputError(f"design space key 'evaluation' = {value!r}{_where(source)} must be a mapping of "
                         f"{', '.join(EVALUATION_DEFAULTS)}")
    unknown = sorted(set(value) - set(EVALUATION_DEFAULTS))
    if unknown:
        raise InputError(f"design space key 'evaluation'{_where(source)}: unknown setting(s) {unknown}; allowed: "
                         f"{', '.join(EVALUATION_DEFAULTS)}")
    out = {**EVALUATION_DEFAULTS, **value}
    if out["shaper"] not in SHAPERS:
        raise InputError(f"evaluation setting 'shaper' = {out['shaper']!r}{_where(source)} must be one of {', '.join(SHAPERS)} "
                         "(the scheduled shaper of the extreme_shaped_cycles_per_hour objective)")
    for key, (low, high) in _EVALUATION_RANGES.items():
        v = out[key]
        if v is None and key == "payload_kg":
            continue
        integer = key in ("frequency_grid", "n_modes", "shaper_grid", "section_elements_per_area")
        if not _number(v) or (integer and not isinstance(v, int)) or not low <= v <= high or (key == "payload_kg" and v <= 0):
            raise InputError(f"evaluation setting {key!r} = {v!r}{_where(source)} must be {'an integer' if integer else 'a number'} "
                             f"in [{low:g}, {high:g}]" + (" (> 0), or null for the pattern's box mass" if key == "payload_kg" else ""))
        out[key] = int(v) if integer else float(v)
    return out


def space_from_dict(data, *, source: str = "") -> DesignSpace:
    """A :class:`DesignSpace` from a mapping (the YAML's content); see the module docstring.

    Raises:
        InputError: anything the module docstring lists, naming the key and the value.
    """
    from cmrobot.design.evaluate import CONSTRAINTS, OBJECTIVES
    from cmrobot.rigid.params import resolve_params

    if not isinstance(data, Mapping):
        raise InputError(f"a design space{_where(source)} must be a mapping of keys ({', '.join(KEYS)}), got "
                         f"{type(data).__name__}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise InputError(f"design space{_where(source)} has unknown key(s) {unknown}; allowed: {', '.join(KEYS)}")
    for key in ("config", "free", "objectives"):
        if key not in data:
            raise InputError(f"design space{_where(source)} lacks the key {key!r} (it needs config, free, objectives)")
    name = data.get("name", "design space")
    if not isinstance(name, str):
        raise InputError(f"design space key 'name' = {name!r}{_where(source)} must be a text")
    configs = _configs(data["config"], source)
    free_data = data["free"]
    if not isinstance(free_data, Mapping) or not free_data:
        raise InputError(f"design space{_where(source)} is empty: 'free' = {free_data!r} must map at least one parameter "
                         "name to [lower, upper], e.g. big_arm_h_m: [0.05, 0.12]")
    free = tuple(_bounds(str(k), v, source) for k, v in free_data.items())
    fixed = data.get("fixed") or {}
    if not isinstance(fixed, Mapping):
        raise InputError(f"design space key 'fixed' = {fixed!r}{_where(source)} must map parameter names to values")
    both = sorted(set(fixed) & {p.name for p in free})
    if both:
        raise InputError(f"design space{_where(source)} is contradictory: {both} both fixed and free; keep each in one place")
    try:
        fixed = {k: float(v) for k, v in resolve_params(fixed).items() if k in fixed}
    except (ParameterError, TypeError) as exc:
        raise InputError(f"design space{_where(source)}: 'fixed' is not a valid parameter set: {exc}") from exc
    objectives = _names("objectives", data["objectives"], OBJECTIVES, source, minimum=2)
    constraints = _names("constraints", data.get("constraints", list(CONSTRAINTS)), CONSTRAINTS, source, minimum=0)
    space = DesignSpace(name, configs, fixed, free, objectives, constraints, _evaluation(data.get("evaluation"), source), source)
    centre = 0.5 * (space.lower + space.upper)
    try:
        resolve_params(space.decode(centre)[1])
    except ParameterError as exc:
        raise InputError(f"design space{_where(source)} is contradictory: its centre is not a valid parameter set ({exc}); "
                         "narrow the bounds") from exc
    return space


def load_space(path) -> DesignSpace:
    """Read and check a design space file (YAML; module docstring). ``path`` may also name a
    shipped space (:data:`cmrobot.design.SHIPPED_SPACES`) where no such file exists.

    Raises:
        InputError: the file cannot be read or parsed, or the space is bad.
    """
    from cmrobot.design import SHIPPED_SPACES

    if not Path(path).exists() and str(path) in SHIPPED_SPACES:
        path = SHIPPED_SPACES[str(path)]
    source = str(Path(path))
    data = read_yaml_file(path, what="the design space", error=InputError)
    return space_from_dict(data, source=source)
