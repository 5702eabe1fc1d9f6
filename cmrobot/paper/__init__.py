"""The published figures: targets, claims and known inconsistencies of the paper.

They are typed in once, in ``targets.yaml`` beside this module (package data), each with
its value, unit, band, kind of comparison and citation (section / table / figure of the
paper, or the companion study's doi); :func:`load_targets` reads them into frozen
dataclasses. The inertia fit and the reproduction report read their targets from here.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources

import yaml

from cmrobot.errors import InputError, ModelError

__all__ = ["COMPARISONS", "Band", "Citation", "Claim", "Inconsistency", "Limit", "PaperTargets", "Target", "load_targets"]

#: Kinds of comparison: ``within_band`` (a verdict) or ``reference`` (shown, not judged).
COMPARISONS = ("within_band", "reference")
SOURCES = ("paper", "companion")


@dataclass(frozen=True)
class Citation:
    """Where a figure is published.

    Attributes:
        source: ``"paper"`` or ``"companion"`` (see :attr:`PaperTargets.sources`).
        where: Section / table / figure (or the doi).
        quote: The sentence of the text that carries the number (may be empty).
    """

    source: str
    where: str
    quote: str = ""


@dataclass(frozen=True)
class Band:
    """Accepted deviation: ``relative`` (a fraction of |value|) or ``absolute`` (target unit)."""

    kind: str
    size: float

    def half_width(self, value: float) -> float:
        """Half-width of the band around ``value``, in the target's unit."""
        return self.size * abs(value) if self.kind == "relative" else self.size


@dataclass(frozen=True)
class Target:
    """One published number.

    Attributes:
        name: Unique dotted name, e.g. ``inertia_range.A.Jx.min``.
        group: ``inertia_range``, ``inertia_change``, ``residual_vibration``,
            ``section_factor`` or ``frequency_ratio``.
        value: The published value, in ``unit``.
        unit: ``kg m^2``, ``%`` (a change or ratio; bands in percentage points), ``mm`` or ``1``.
        comparison: One of :data:`COMPARISONS`.
        band: Accepted deviation (None for ``reference``).
        citation: Where it is published.
        config, quantity, statistic, baseline, method: What it measures (empty when not
            applicable), e.g. config ``D``, quantity ``Jx``, statistic ``mean``, baseline ``A``.
        inconsistency: Name of the :class:`Inconsistency` it is part of ("" if none).
        limit: Name of the :class:`Limit` of this project's layout that keeps it out of reach.
    """

    name: str
    group: str
    value: float
    unit: str
    comparison: str
    band: Band | None
    citation: Citation
    config: str = ""
    quantity: str = ""
    statistic: str = ""
    baseline: str = ""
    method: str = ""
    inconsistency: str = ""
    limit: str = ""

    @property
    def consistent(self) -> bool:
        """False when the paper contradicts itself about this number."""
        return not self.inconsistency

    @property
    def half_width(self) -> float:
        """Half-width of the band [unit] (InputError for a ``reference`` target)."""
        if self.band is None:
            raise InputError(f"target {self.name!r} is a reference value: it has no band")
        return self.band.half_width(self.value)

    def scaled_error(self, model_value: float) -> float:
        """(model - value) / half-width: within the band when |result| <= 1."""
        return (float(model_value) - self.value) / self.half_width

    def within(self, model_value: float) -> bool:
        """True when ``model_value`` [unit] lies in the band."""
        return abs(self.scaled_error(model_value)) <= 1.0


@dataclass(frozen=True)
class Claim:
    """A qualitative statement of the paper and how it is measured."""

    name: str
    statement: str
    measure: str
    citation: Citation
    inconsistency: str = ""


@dataclass(frozen=True)
class Inconsistency:
    """Published figures that contradict each other, and the arithmetic that shows it."""

    name: str
    statement: str
    measure: str
    targets: tuple[str, ...]
    citation: Citation


@dataclass(frozen=True)
class Limit:
    """A published figure this project's (own) layout cannot reach, and why."""

    name: str
    statement: str
    measure: str
    targets: tuple[str, ...]


@dataclass(frozen=True)
class PaperTargets:
    """Everything in ``targets.yaml``.

    Attributes:
        sources: ``paper`` / ``companion`` -> description fields (text file, doi).
        targets, claims, inconsistencies, limits: The entries, in file order.
    """

    sources: dict
    targets: tuple[Target, ...]
    claims: tuple[Claim, ...]
    inconsistencies: tuple[Inconsistency, ...]
    limits: tuple[Limit, ...]

    def target(self, name: str) -> Target:
        """The target called ``name`` (InputError lists the valid names)."""
        for target in self.targets:
            if target.name == name:
                return target
        raise InputError(f"unknown target {name!r}; targets are: {', '.join(t.name for t in self.targets)}")

    def group(self, group: str) -> tuple[Target, ...]:
        """The targets of one group, in file order (InputError for an unknown group)."""
        found = tuple(t for t in self.targets if t.group == group)
        if not found:
            groups = sorted({t.group for t in self.targets})
            raise InputError(f"unknown target group {group!r}; groups are: {', '.join(groups)}")
        return found


def _citation(entry: dict, where: str) -> Citation:
    data = entry.get("citation")
    if not isinstance(data, dict) or data.get("source") not in SOURCES or not data.get("where"):
        raise ModelError(f"{where}: citation must give source ({' or '.join(SOURCES)}) and where, got {data!r}")
    return Citation(data["source"], str(data["where"]), str(data.get("quote", "")))


def _band(entry: dict, where: str) -> Band | None:
    data = entry.get("band")
    if entry["comparison"] == "reference":
        if data is not None:
            raise ModelError(f"{where}: a reference value has no band, got {data!r}")
        return None
    if not (isinstance(data, dict) and len(data) == 1 and next(iter(data)) in ("relative", "absolute")):
        raise ModelError(f"{where}: band must be {{relative: fraction}} or {{absolute: size}}, got {data!r}")
    kind, size = next(iter(data.items()))
    if not (isinstance(size, (int, float)) and math.isfinite(size) and size > 0):
        raise ModelError(f"{where}: band {kind} = {size!r} must be a positive number")
    return Band(kind, float(size))


def _target(entry: dict) -> Target:
    where = f"target {entry.get('name')!r} in targets.yaml"
    for key in ("name", "group", "value", "unit", "comparison"):
        if entry.get(key) in (None, ""):
            raise ModelError(f"{where}: {key} is missing")
    if entry["comparison"] not in COMPARISONS:
        raise ModelError(f"{where}: comparison {entry['comparison']!r} must be one of {', '.join(COMPARISONS)}")
    optional = {key: str(entry.get(key, "")) for key in ("config", "quantity", "statistic", "baseline", "method", "inconsistency", "limit")}
    return Target(str(entry["name"]), str(entry["group"]), float(entry["value"]), str(entry["unit"]), entry["comparison"],
                  _band(entry, where), _citation(entry, where), **optional)


def _parse(data: dict) -> PaperTargets:
    targets = tuple(_target(e) for e in data["targets"])
    names = [t.name for t in targets]
    if len(set(names)) != len(names):
        raise ModelError(f"targets.yaml: duplicate target names {sorted({n for n in names if names.count(n) > 1})}")
    claims = tuple(Claim(c["name"], c["statement"], c["measure"], _citation(c, f"claim {c['name']!r}"), c.get("inconsistency", ""))
                   for c in data["claims"])
    inconsistencies = tuple(Inconsistency(i["name"], " ".join(i["statement"].split()), i["measure"], tuple(i["targets"]),
                                          _citation(i, f"inconsistency {i['name']!r}")) for i in data["inconsistencies"])
    limits = tuple(Limit(m["name"], " ".join(m["statement"].split()), m["measure"], tuple(m["targets"])) for m in data["limits"])
    known = {i.name for i in inconsistencies}
    known_limits = {m.name for m in limits}
    for item in (*targets, *claims):
        if item.inconsistency and item.inconsistency not in known:
            raise ModelError(f"{item.name!r} names an unknown inconsistency {item.inconsistency!r}")
    for target in targets:
        if target.limit and target.limit not in known_limits:
            raise ModelError(f"{target.name!r} names an unknown limit {target.limit!r}")
    for item in (*inconsistencies, *limits):
        unknown = set(item.targets) - set(names)
        if unknown:
            raise ModelError(f"{item.name!r} refers to unknown targets {sorted(unknown)}")
    return PaperTargets(dict(data["sources"]), targets, claims, inconsistencies, limits)


@functools.lru_cache(maxsize=1)
def load_targets() -> PaperTargets:
    """The published targets (read once per process from the package's ``targets.yaml``).

    Raises:
        ModelError: the file is malformed (names the entry and the field).
    """
    text = (resources.files("cmrobot.paper") / "targets.yaml").read_text(encoding="utf-8")
    try:
        data = yaml.safe_load(text)  # our own file, no exponent floats (cmrobot.io.load_yaml is a sibling layer)
    except yaml.YAMLError as exc:
        raise ModelError(f"cmrobot/paper/targets.yaml is not valid YAML: {exc}") from exc
    return _parse(data)
