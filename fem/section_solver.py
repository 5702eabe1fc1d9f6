"""Section properties from a warping-function finite-element analysis (``sectionproperties``).

Thin-walled boxes are where the hand formulas of :mod:`fem.sections` fail: with the
paper's k = 6/5 a 0.10 × 0.16 m box of 2 mm wall gets a shear area of A/1.2 in both
directions, while the warping solution gives 0.56 A in the plane of its height and
0.28 A across it. This module meshes the section with ``sectionproperties`` (an optional
dependency of :mod:`fem`, a required one of cmrobot) and returns a :class:`Section` with
A, Iy, Iz, Ip, the Saint-Venant J and both shear areas from the warping function.
Results are cached per section in the process and on disk (the mesh analysis and the
import of ``sectionproperties`` take ~0.3 s per section and ~1 s once; a new process
reads the disk cache in ~1 ms): one JSON file per section in :func:`section_cache_dir`
(``$CMROBOT_CACHE_DIR/sections``, else the user cache directory, ``$XDG_CACHE_HOME`` or
``~/.cache``, ``/cmrobot/sections``), named by the SHA-256 of everything the solution
depends on -- the dimensions and ν (exact, as ``float.hex``), the mesh density, the
installed ``sectionproperties`` version and :data:`SOLVER_VERSION` (this module's
algorithm). The file repeats that key; an entry that cannot be read, does not repeat its
key or holds invalid properties is solved again and replaced. Files are written
atomically (a temporary file in the same directory, then renamed), so two processes
solving the same section at once leave one valid entry. ``CMROBOT_CACHE_DIR=off``
disables the disk cache; a cache directory that cannot be written only costs the speed.

Accuracy: areas and second moments are integrated exactly on the polygon; J and the
shear areas carry the discretisation error of the mesh, below 0.1 % with the default
``elements_per_area`` of 400 (halving the element size changes them by < 0.1 %; the
tests check the convergence and the exact solid-rectangle limits).

Mesh density of a computation: :func:`section_mesh` sets the ``elements_per_area`` that
:func:`warping_rectangle` uses when not given one, for the code inside its ``with`` block (a
context variable: other threads and tasks keep theirs), e.g. a search that trades the last
0.1 % of J for speed; :func:`current_section_mesh` is what a cache of things built from
sections must key on.

Axes: local y is the width (``width_y_m``), local z the height (``height_z_m``), as in
:func:`fem.sections.rectangle`; ``sectionproperties``' x is our y and its y our z.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import hashlib
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from importlib import metadata
from pathlib import Path

from ._validate import finite, integer, positive
from .errors import FEMError, FEMInputError
from .sections import Section

__all__ = ["CACHE_ENV", "DEFAULT_ELEMENTS_PER_AREA", "SOLVER_VERSION", "cache_root", "current_section_mesh", "section_cache_dir",
           "section_mesh", "solve_ahead", "warping_rectangle"]

#: Mesh density: the largest triangle is the section area divided by this.
DEFAULT_ELEMENTS_PER_AREA = 400
#: Version of this module's algorithm (meshing and the properties read): part of every
#: disk-cache key, raised whenever :func:`_compute` would give other numbers.
SOLVER_VERSION = 1
#: Environment variable naming the cache root (``off``: no disk cache).
CACHE_ENV = "CMROBOT_CACHE_DIR"
#: The :class:`Section` fields a cache entry stores (SI).
_MESH: contextvars.ContextVar[int] = contextvars.ContextVar("cmrobot_section_elements_per_area",
                                                            default=DEFAULT_ELEMENTS_PER_AREA)
_FIELDS = ("area_m2", "iy_m4", "iz_m4", "j_m4", "ip_m4", "shear_area_y_m2", "shear_area_z_m2")


def warping_rectangle(
    width_y_m: float,
    height_z_m: float,
    wall_m: float = 0.0,
    *,
    poissons_ratio: float = 0.0,
    elements_per_area: int | None = None,
) -> Section:
    """Solid rectangle (``wall_m = 0``) or box of uniform wall, from the warping analysis.

    Args:
        width_y_m: Outer extent along local y, m.
        height_z_m: Outer extent along local z, m.
        wall_m: Wall thickness, m (0: solid; else ``0 < wall < min(width, height)/2``).
        poissons_ratio: ν of the material, in [0, 0.5). The shear areas of a solid section
            depend on it (Pilkey's energy definition; ν = 0 gives k = 6/5 for a rectangle,
            ν = 0.33 gives 1.20 along the long side and 1.24 across it); a thin box's
            barely (1e-5).
        elements_per_area: Mesh density (largest triangle = area / this), 10..20000; None:
            :func:`current_section_mesh` (:data:`DEFAULT_ELEMENTS_PER_AREA` unless inside
            :func:`section_mesh`).

    Returns:
        A :class:`Section` whose ``name`` says it came from the warping analysis.

    Raises:
        FEMInputError: On a non-positive dimension, a wall too thick or a bad mesh density.
        FEMError: If ``sectionproperties`` is not installed.
    """
    return _solve(*_spec(width_y_m, height_z_m, wall_m, poissons_ratio, elements_per_area))


#: A checked section to solve: ``(width_y_m, height_z_m, wall_m, poissons_ratio, elements_per_area)``.
_Spec = tuple[float, float, float, float, int]


def _spec(width_y_m: float, height_z_m: float, wall_m: float, poissons_ratio: float, elements_per_area: int | None) -> _Spec:
    """``(b, h, t, nu, elements_per_area)`` checked, the mesh defaulted (see :func:`warping_rectangle`)."""
    b = positive(width_y_m, "warping_rectangle width_y_m", "m")
    h = positive(height_z_m, "warping_rectangle height_z_m", "m")
    t = finite(wall_m, "warping_rectangle wall_m", "m")
    if not (t == 0.0 or 0.0 < t < 0.5 * min(b, h)):
        raise FEMInputError(
            f"warping_rectangle wall_m = {wall_m!r} m must be 0 (solid) or in (0, {0.5 * min(b, h):g}) m "
            "(less than half the smaller outer dimension)."
        )
    nu = finite(poissons_ratio, "poissons_ratio", "dimensionless")
    if not 0.0 <= nu < 0.5:
        raise FEMInputError(f"poissons_ratio = {poissons_ratio!r} must be in [0, 0.5)")
    n_area = integer(current_section_mesh() if elements_per_area is None else elements_per_area, "elements_per_area",
                     minimum=10, maximum=20000)
    return b, h, t, nu, n_area


def solve_ahead(
    sections: Iterable[tuple[float, float, float, float]],
    *,
    map_function: Callable[[Callable[[_Spec], Section], list[_Spec]], Iterable[Section]] = map,
    elements_per_area: int | None = None,
) -> int:
    """Solve the warping analyses among ``sections`` that the disk cache lacks, through
    ``map_function``, and store them there: a later :func:`warping_rectangle` of any of them
    reads its solution from disk (~1 ms) instead of solving it in turn.

    The point is the parallelism: ``map_function`` may run the solutions in other processes
    (an executor session's ``map``); their results come back here and are written to this
    machine's cache by this process, so workers on other machines serve too. The solutions are
    the ones :func:`warping_rectangle` computes (the same function of the same inputs).

    Args:
        sections: ``(width_y_m, height_z_m, wall_m, poissons_ratio)`` of each section, as
            :func:`warping_rectangle` takes them (SI; repeats are solved once).
        map_function: ``map_function(function, items)`` returns ``function(item)`` for every
            item, in order; the builtin ``map`` by default (here, one after the other).
        elements_per_area: Mesh density; None: :func:`current_section_mesh`.

    Returns:
        How many sections were solved (0 when all were on disk; always 0 without the disk
        cache, ``CMROBOT_CACHE_DIR=off``, or without ``sectionproperties``: nothing to share,
        each is solved, or refused, where it is needed).

    Raises:
        FEMInputError: a section :func:`warping_rectangle` would refuse (before any solution).
    """
    specs = list(dict.fromkeys(_spec(*section, elements_per_area) for section in sections))
    if section_cache_dir() is None:
        return 0
    todo = []
    for spec in specs:
        key = _cache_key(*spec)
        if key is None:
            return 0  # no sectionproperties: warping_rectangle says so where a section is needed
        path = _cache_path(key)
        if path is not None and _read_entry(path, key) is None:
            todo.append((spec, key, path))
    if todo:
        for (_, key, path), section in zip(todo, map_function(_compute_spec, [spec for spec, _, _ in todo])):
            _write_entry(path, key, section)
    return len(todo)


def _compute_spec(spec: _Spec) -> Section:
    """:func:`_compute` of one checked ``(b, h, t, nu, elements_per_area)`` (for :func:`solve_ahead`'s ``map_function``)."""
    return _compute(*spec)


def current_section_mesh() -> int:
    """The ``elements_per_area`` :func:`warping_rectangle` uses by default here and now."""
    return _MESH.get()


@contextlib.contextmanager
def section_mesh(elements_per_area: int) -> Iterator[int]:
    """Inside the block, :func:`warping_rectangle` meshes with ``elements_per_area``
    (10..20000) unless given one; restored on leaving (also on an exception)."""
    n_area = integer(elements_per_area, "elements_per_area", minimum=10, maximum=20000)
    token = _MESH.set(n_area)
    try:
        yield n_area
    finally:
        _MESH.reset(token)


def cache_root() -> Path | None:
    """The user cache directory of cmrobot's disk caches, or None when ``$CMROBOT_CACHE_DIR``
    is ``off`` (or 0, none, false): ``$CMROBOT_CACHE_DIR`` if set, else the platform's user
    cache directory (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux, ``~/Library/Caches`` on
    macOS, ``%LOCALAPPDATA%`` on Windows) ``/cmrobot``."""
    root = os.environ.get(CACHE_ENV)
    if root is not None and root.strip().lower() in ("off", "0", "none", "false"):
        return None
    if root:
        return Path(root).expanduser()
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "cmrobot"


def section_cache_dir() -> Path | None:
    """The directory of the section disk cache, :func:`cache_root` ``/sections`` (None: off)."""
    root = cache_root()
    return None if root is None else root / "sections"


def _cache_key(b: float, h: float, t: float, nu: float, elements_per_area: int) -> dict[str, object] | None:
    """What a solution depends on (exact), or None without ``sectionproperties`` (nothing to cache)."""
    try:
        version = metadata.version("sectionproperties")
    except metadata.PackageNotFoundError:
        return None
    return {"solver": "warping_rectangle", "solver_version": SOLVER_VERSION, "sectionproperties": version,
            "width_y_m": float(b).hex(), "height_z_m": float(h).hex(), "wall_m": float(t).hex(),
            "poissons_ratio": float(nu).hex(), "elements_per_area": int(elements_per_area)}


def _cache_path(key: dict[str, object]) -> Path | None:
    folder = section_cache_dir()
    if folder is None:
        return None
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode("utf-8")).hexdigest()
    return folder / f"{digest}.json"


def _read_entry(path: Path, key: dict[str, object]) -> Section | None:
    """The cached section at ``path`` if it is whole, repeats ``key`` and holds valid properties."""
    try:
        entry = json.loads(path.read_text(encoding="utf-8"))
        if entry.get("key") != key:
            return None
        values = {name: float.fromhex(entry["section"][name]) for name in _FIELDS}
        if not all(math.isfinite(v) and v > 0.0 for v in values.values()):
            return None
        return Section(**values, name=str(entry["section"]["name"]))
    except (OSError, ValueError, TypeError, KeyError, AttributeError, FEMInputError):
        return None  # missing, truncated, corrupt or stale: solved again


def _write_entry(path: Path, key: dict[str, object], section: Section) -> None:
    """Store ``section`` under ``key`` atomically (a failure to write only loses the speed)."""
    entry = {"key": key, "section": {**{name: float(getattr(section, name)).hex() for name in _FIELDS}, "name": section.name}}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, temporary = tempfile.mkstemp(prefix=".tmp-", suffix=".json", dir=path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                json.dump(entry, handle, sort_keys=True)
            os.replace(temporary, path)
        except BaseException:
            Path(temporary).unlink(missing_ok=True)
            raise
    except OSError:
        pass


@functools.lru_cache(maxsize=256)
def _solve(b: float, h: float, t: float, nu: float, elements_per_area: int) -> Section:
    """The section from the disk cache, else solved (and stored there)."""
    key = _cache_key(b, h, t, nu, elements_per_area)
    path = None if key is None else _cache_path(key)
    if key is not None and path is not None:
        cached = _read_entry(path, key)
        if cached is not None:
            return cached
    section = _compute(b, h, t, nu, elements_per_area)
    if key is not None and path is not None:
        _write_entry(path, key, section)
    return section


def _compute(b: float, h: float, t: float, nu: float, elements_per_area: int) -> Section:
    """The warping-function analysis of one section (``sectionproperties``)."""
    try:
        # the defining modules: the packages' __init__ re-export these names implicitly
        from sectionproperties.analysis.section import Section as SPSection
        from sectionproperties.pre.library.primitive_sections import rectangular_section
        from sectionproperties.pre.library.steel_sections import rectangular_hollow_section
        from sectionproperties.pre.pre import Material
    except ImportError as exc:
        raise FEMError(
            f"sectionproperties is not available ({exc}); install it with `pip install sectionproperties` "
            "or use the hand formulas of fem.sections (k = 6/5)."
        ) from exc
    # unit modulus: the "modulus-weighted" results are the geometric ones, with nu applied
    unit = Material("unit", elastic_modulus=1.0, poissons_ratio=nu, yield_strength=1.0, density=1.0, color="grey")
    if t > 0.0:
        geometry = rectangular_hollow_section(d=h, b=b, t=t, r_out=0.0, n_r=1, material=unit)
    else:
        geometry = rectangular_section(d=h, b=b, material=unit)
    area = geometry.calculate_area()
    geometry.create_mesh(mesh_sizes=[area / elements_per_area])
    analysis = SPSection(geometry)
    analysis.calculate_geometric_properties()
    analysis.calculate_warping_properties()
    i_about_sp_x, i_about_sp_y, _ = analysis.get_eic()
    shear_sp_x, shear_sp_y = analysis.get_eas()
    kind = f"box {b:g} x {h:g} x {t:g} m" if t > 0.0 else f"rectangle {b:g} x {h:g} m"
    return Section(
        area_m2=float(analysis.get_ea()),
        iy_m4=float(i_about_sp_x),  # int z^2 dA: our z is sectionproperties' y
        iz_m4=float(i_about_sp_y),
        j_m4=float(analysis.get_ej()),
        shear_area_y_m2=float(shear_sp_x),
        shear_area_z_m2=float(shear_sp_y),
        name=f"{kind} (warping analysis)",
    )
