"""Pallet patterns: where the boxes are picked and where they go (read from YAML, checked).

A pattern file (SI units, yaw angles in degrees) holds::

    name: pallet 4x3x4                  # label (optional)
    pick_m: [x, y, z]                   # A13 when it grips a box at the pick station [m]
    pick_yaw_deg: 0                     # gripper yaw about world z at the pick [deg] (optional, 0)
    pallet_origin_m: [x, y, z]          # the pallet's corner on its top surface [m]
    box_m: [lx, ly, lz]                 # box sides along the gripper's x, y, z as it holds the box [m]
    box_mass_kg: 10                     # box mass [kg] (the payload of the loaded legs)
    rows: 4                             # boxes along world y
    columns: 3                          # boxes along world x
    layers: 4                           # layers along world z
    approach_height_m: 0.15             # lift above the pick / above the place [m]
    grip_dwell_s: 0.3                   # the gripper closing at the pick [s]
    release_dwell_s: 0.2                # the gripper opening at the place [s]
    yaw_deg: 0                          # gripper yaw at the place [deg]: one number, or one per
                                        # box in place order (optional, 0)

The gripper holds the box with its sides ``box_m`` along the gripper frame's axes (world x, y,
z at yaw 0: the payload of :mod:`cmrobot.rigid.payload`), so on the pallet a box placed at yaw
psi stands turned by psi: its footprint ``(fx, fy)`` is the extent of the turned box along
world x and y (``(ly, lx)`` at +-90 deg), and the grid's pitch is that footprint; every box of
a pattern must stand with the same footprint (yaws that differ by multiples of 180 deg, or a
square box), else the boxes of a regular grid would overlap or gape. Box (row r, column c,
layer l), 0-based, sits with its centre at
``pallet_origin_m + ((c + 1/2) fx, (r + 1/2) fy, (l + 1/2) lz)``; the boxes are placed layer
by layer, row by row, column by column. A13 at the place pose is straight above the box's
top face by the gripper plate's underside (``1.5 gripper_h_m``, where the payload's centre of
mass is by default: :mod:`cmrobot.rigid.payload`), so the box's centre is at its default
offset below A13. At the pick A13 is at ``pick_m`` itself.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cmrobot.errors import InputError, KinematicsError, WorkspaceError
from cmrobot.io import read_yaml_file
from cmrobot.rigid.payload import plate_underside_m

__all__ = ["MAX_PATTERN_BOXES", "SHIPPED_PATTERNS", "PalletPattern", "PlacePose", "ReachEnvelope", "load_pattern", "pattern_from_dict",
           "reach_envelope", "solve_pattern", "solve_pattern_once"]

#: The patterns shipped with cmrobot: name -> file (``load_pattern("pallet_4x3x4")``).
SHIPPED_PATTERNS = {path.stem: path for path in sorted((Path(__file__).parent / "patterns").glob("*.yaml"))}

#: Keys a pattern must hold, and the optional ones with their defaults.
REQUIRED_KEYS = ("pick_m", "pallet_origin_m", "box_m", "box_mass_kg", "rows", "columns", "layers", "approach_height_m",
                 "grip_dwell_s", "release_dwell_s")
OPTIONAL_KEYS = {"name": "pallet", "pick_yaw_deg": 0.0, "yaw_deg": 0.0}
#: Allowed ranges (inclusive unless the bound is 0, which is excluded for sizes).
POSITION_RANGE_M = (-10.0, 10.0)
BOX_RANGE_M = (0.0, 2.0)
COUNT_RANGE = (1, 100)
#: Most boxes of one pattern (rows x columns x layers; a 10 x 10 x 10 pallet): each box costs
#: two inverse kinematics and four planned legs per configuration (about 0.2 s at 500 Hz), so
#: 1000 boxes are already minutes of work; the service's limit is lower (MAX_CYCLE_BOXES).
MAX_PATTERN_BOXES = 1000
APPROACH_RANGE_M = (0.0, 2.0)
DWELL_RANGE_S = (0.0, 60.0)
YAW_RANGE_DEG = (-180.0, 180.0)
MASS_RANGE_KG = (0.0, 1000.0)


@dataclass(frozen=True)
class PalletPattern:
    """A checked pallet pattern (see the module docstring for the fields).

    Attributes:
        name: Label.
        pick_m: A13 at the pick [m], (3,).
        pick_yaw_rad: Gripper yaw at the pick [rad].
        pallet_origin_m: The pallet's corner on its top surface [m], (3,).
        box_m: Box sides along the gripper frame's x, y, z as it holds the box [m], (3,).
        box_mass_kg: Box mass [kg].
        rows, columns, layers: Boxes along world y, x, z.
        approach_height_m: Lift above the pick and the place [m].
        grip_dwell_s, release_dwell_s: Gripper closing / opening times [s].
        yaw_rad: Gripper yaw at each place [rad], (n_boxes,), in place order.
        source: The file it was read from ("" when built from a mapping).
    """

    name: str
    pick_m: np.ndarray
    pick_yaw_rad: float
    pallet_origin_m: np.ndarray
    box_m: np.ndarray
    box_mass_kg: float
    rows: int
    columns: int
    layers: int
    approach_height_m: float
    grip_dwell_s: float
    release_dwell_s: float
    yaw_rad: np.ndarray
    source: str = field(default="", compare=False)

    @property
    def n_boxes(self) -> int:
        """Number of boxes (rows x columns x layers)."""
        return self.rows * self.columns * self.layers

    def indices(self) -> list[tuple[int, int, int]]:
        """(row, column, layer) of each box, 0-based, in place order (layer, row, column)."""
        return [(r, c, l) for l in range(self.layers) for r in range(self.rows) for c in range(self.columns)]

    @property
    def footprint_m(self) -> np.ndarray:
        """The placed boxes' extents along world x, y, z [m], (3,): the box turned by the place
        yaw (the same for every box of a checked pattern), the grid's pitch."""
        return _footprint_m(self.box_m, float(self.yaw_rad[0]))

    def box_centres_m(self) -> np.ndarray:
        """Centre of every box on the pallet [m], (n_boxes, 3), in place order."""
        idx = np.array(self.indices(), dtype=float)
        steps = np.column_stack([idx[:, 1] + 0.5, idx[:, 0] + 0.5, idx[:, 2] + 0.5])
        return self.pallet_origin_m + steps * self.footprint_m

    def place_a13_m(self, params: Mapping[str, float] | None = None) -> np.ndarray:
        """A13 at every place pose [m], (n_boxes, 3): above each box's top face by the gripper
        plate's underside (``params`` give ``gripper_h_m``; default: the shipped set)."""
        lift = 0.5 * self.box_m[2] + plate_underside_m(params)
        return self.box_centres_m() + np.array([0.0, 0.0, lift])

    def to_dict(self) -> dict:
        """JSON-ready (SI units, yaw in deg as in the file)."""
        return {"name": self.name, "pick_m": self.pick_m.tolist(), "pick_yaw_deg": math.degrees(self.pick_yaw_rad),
                "pallet_origin_m": self.pallet_origin_m.tolist(), "box_m": self.box_m.tolist(), "box_mass_kg": self.box_mass_kg,
                "rows": self.rows, "columns": self.columns, "layers": self.layers, "approach_height_m": self.approach_height_m,
                "grip_dwell_s": self.grip_dwell_s, "release_dwell_s": self.release_dwell_s,
                "yaw_deg": np.degrees(self.yaw_rad).tolist(), "n_boxes": self.n_boxes, "source": self.source}


def _where(source: str) -> str:
    return f" in {source}" if source else ""


def _number(data: Mapping, key: str, low: float, high: float, source: str, *, open_low: bool, unit: str) -> float:
    value = data[key]
    bracket = "(" if open_low else "["
    allowed = f"a number in {bracket}{low:g}, {high:g}] {unit}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"pattern key {key!r} = {value!r}{_where(source)} must be {allowed}")
    x = float(value)
    if not (math.isfinite(x) and (x > low if open_low else x >= low) and x <= high):
        raise InputError(f"pattern key {key!r} = {value!r}{_where(source)} must be {allowed}")
    return x


def _vector(data: Mapping, key: str, low: float, high: float, source: str, *, positive: bool) -> np.ndarray:
    value = data[key]
    allowed = f"3 numbers [m] each in {'(' if positive else '['}{low:g}, {high:g}]"
    if not (isinstance(value, (list, tuple)) and len(value) == 3
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise InputError(f"pattern key {key!r} = {value!r}{_where(source)} must be {allowed}, e.g. [0.3, 0.2, 0.15]")
    v = np.array(value, dtype=float)
    ok = np.isfinite(v).all() and np.all(v <= high) and (np.all(v > low) if positive else np.all(v >= low))
    if not ok:
        raise InputError(f"pattern key {key!r} = {value!r}{_where(source)} must be {allowed}")
    return v


def _count(data: Mapping, key: str, source: str) -> int:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int) or not COUNT_RANGE[0] <= value <= COUNT_RANGE[1]:
        raise InputError(f"pattern key {key!r} = {value!r}{_where(source)} must be an integer in "
                         f"[{COUNT_RANGE[0]}, {COUNT_RANGE[1]}]")
    return int(value)


def pattern_from_dict(data, *, source: str = "") -> PalletPattern:
    """A :class:`PalletPattern` from a mapping (the YAML's content).

    Raises:
        InputError: a missing or unknown key, a value of the wrong type, a non-positive
            size, a NaN, or a value out of its range (the message names the key, the value,
            the allowed range and the file).
    """
    if not isinstance(data, Mapping):
        raise InputError(f"a pallet pattern{_where(source)} must be a mapping of keys ({', '.join(REQUIRED_KEYS)}), "
                         f"got {type(data).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise InputError(f"pallet pattern{_where(source)} lacks the key(s) {', '.join(map(repr, missing))}; it needs "
                         f"{', '.join(REQUIRED_KEYS)} (optional: {', '.join(OPTIONAL_KEYS)})")
    unknown = sorted(set(data) - set(REQUIRED_KEYS) - set(OPTIONAL_KEYS))
    if unknown:
        raise InputError(f"pallet pattern{_where(source)} has unknown key(s) {', '.join(map(repr, unknown))}; allowed: "
                         f"{', '.join(REQUIRED_KEYS)}, {', '.join(OPTIONAL_KEYS)}")
    full = {**OPTIONAL_KEYS, **data}
    rows, columns, layers = (_count(full, k, source) for k in ("rows", "columns", "layers"))
    n = rows * columns * layers
    if n > MAX_PATTERN_BOXES:  # before any robot is built or any box solved
        raise InputError(f"pattern rows x columns x layers = {rows} x {columns} x {layers} = {n} boxes{_where(source)} exceeds "
                         f"the limit of MAX_PATTERN_BOXES = {MAX_PATTERN_BOXES} boxes per pattern; use fewer rows, columns "
                         "or layers (split the pallet into several patterns)")
    yaw = full["yaw_deg"]
    yaw_text = f"one number or {n} numbers (one per box) in [{YAW_RANGE_DEG[0]:g}, {YAW_RANGE_DEG[1]:g}] deg"
    if isinstance(yaw, (list, tuple)):
        if len(yaw) != n or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in yaw):
            raise InputError(f"pattern key 'yaw_deg' = {yaw!r}{_where(source)} must be {yaw_text}")
        yaw_deg = np.array(yaw, dtype=float)
    elif isinstance(yaw, (int, float)) and not isinstance(yaw, bool):
        yaw_deg = np.full(n, float(yaw))
    else:
        raise InputError(f"pattern key 'yaw_deg' = {yaw!r}{_where(source)} must be {yaw_text}")
    if not (np.isfinite(yaw_deg).all() and np.all(np.abs(yaw_deg) <= YAW_RANGE_DEG[1])):
        raise InputError(f"pattern key 'yaw_deg' = {yaw!r}{_where(source)} must be {yaw_text}")
    box_m = _vector(full, "box_m", *BOX_RANGE_M, source, positive=True)
    _check_footprints(box_m, np.radians(yaw_deg), rows, columns, source)
    name = full["name"]
    if not isinstance(name, str):
        raise InputError(f"pattern key 'name' = {name!r}{_where(source)} must be a text")
    return PalletPattern(
        name=name,
        pick_m=_vector(full, "pick_m", *POSITION_RANGE_M, source, positive=False),
        pick_yaw_rad=math.radians(_number(full, "pick_yaw_deg", *YAW_RANGE_DEG, source, open_low=False, unit="deg")),
        pallet_origin_m=_vector(full, "pallet_origin_m", *POSITION_RANGE_M, source, positive=False),
        box_m=box_m,
        box_mass_kg=_number(full, "box_mass_kg", *MASS_RANGE_KG, source, open_low=True, unit="kg"),
        rows=rows, columns=columns, layers=layers,
        approach_height_m=_number(full, "approach_height_m", *APPROACH_RANGE_M, source, open_low=True, unit="m"),
        grip_dwell_s=_number(full, "grip_dwell_s", *DWELL_RANGE_S, source, open_low=False, unit="s"),
        release_dwell_s=_number(full, "release_dwell_s", *DWELL_RANGE_S, source, open_low=False, unit="s"),
        yaw_rad=np.radians(yaw_deg),
        source=source,
    )


#: Two placed boxes stand with the same footprint if their extents differ by at most this [m]
#: (round-off of the turned extents, ~1e-17 m for boxes of metres).
FOOTPRINT_TOLERANCE_M = 1e-9


def _footprint_m(box_m: np.ndarray, yaw_rad: float) -> np.ndarray:
    """Extents along world x, y, z [m] of a box of sides ``box_m`` (gripper axes) turned by ``yaw_rad`` about z."""
    c, s = abs(math.cos(yaw_rad)), abs(math.sin(yaw_rad))
    lx, ly, lz = (float(v) for v in box_m)
    return np.array([c * lx + s * ly, s * lx + c * ly, lz])


def _check_footprints(box_m: np.ndarray, yaw_rad: np.ndarray, rows: int, columns: int, source: str) -> None:
    """InputError unless every box stands on the pallet with the first one's footprint."""
    first = _footprint_m(box_m, float(yaw_rad[0]))
    for k, yaw in enumerate(yaw_rad):
        here = _footprint_m(box_m, float(yaw))
        if np.abs(here - first).max() > FOOTPRINT_TOLERANCE_M:
            layer, rest = divmod(k, rows * columns)
            row, column = divmod(rest, columns)
            raise InputError(
                f"pattern{_where(source)}: box (row {row}, column {column}, layer {layer}) placed at yaw "
                f"{math.degrees(float(yaw)):g} deg stands {here[0]:g} x {here[1]:g} m on the pallet (world x x y), the first "
                f"box at {math.degrees(float(yaw_rad[0])):g} deg {first[0]:g} x {first[1]:g} m: a regular grid needs one "
                f"footprint (box_m {box_m.tolist()} m is the box in the gripper's axes); give yaws that differ by multiples "
                "of 180 deg, or split the pallet into patterns of one yaw each")


def load_pattern(path) -> PalletPattern:
    """Read and check a pattern file (YAML; see the module docstring).

    Args:
        path: A pattern file, or the name of a shipped one (:data:`SHIPPED_PATTERNS`, e.g.
            ``"pallet_4x3x4"``) where no such file exists.

    Raises:
        InputError: the file cannot be read or parsed, or a key is missing or bad (the
            message names the key, its value, the allowed range and the file).
    """
    if not Path(path).exists() and str(path) in SHIPPED_PATTERNS:
        path = SHIPPED_PATTERNS[str(path)]
    source = str(Path(path))
    data = read_yaml_file(path, what="the pallet pattern", error=InputError)
    return pattern_from_dict(data, source=source)


@dataclass(frozen=True)
class PlacePose:
    """The poses of one box: host angles [rad] of A13 at the place and above it.

    Attributes:
        index: (row, column, layer), 0-based.
        place_m: A13 at the place [m]; above_m: A13 at the approach height above it [m].
        yaw_rad: Gripper yaw [rad].
        place_host_rad, above_host_rad: Host angles of the two poses [rad], (4,).
    """

    index: tuple[int, int, int]
    place_m: np.ndarray
    above_m: np.ndarray
    yaw_rad: float
    place_host_rad: np.ndarray
    above_host_rad: np.ndarray


@dataclass(frozen=True)
class ReachEnvelope:
    """Outer bounds of where A13 can be: its distance from the base yaw axis [m] and its
    height [m] over the workspace's host-angle box (theta1 turns the arm plane about the axis
    and theta4 the gripper about A13: neither moves A13 off these). Sampled on an
    ``n_nodes`` x ``n_nodes`` grid of (host theta2, host theta3) and widened by ``margin_m``:
    twice the largest change between neighbouring nodes (a point inside a cell is within half
    a cell of a node along each axis), so every reachable point is inside; a point outside
    is out of reach and is refused without the inverse-kinematics search (seconds).

    Attributes:
        radius_m: (min, max) distance from the base axis [m], widened.
        height_m: (min, max) height [m], widened.
        margin_m: The widening [m].
        n_nodes: Grid nodes per axis.
    """

    radius_m: tuple[float, float]
    height_m: tuple[float, float]
    margin_m: float
    n_nodes: int

    def outside(self, target_m: np.ndarray) -> str | None:
        """Why ``target_m`` [m] is out of reach (text), or None when it may be reachable."""
        radius, height = float(np.hypot(target_m[0], target_m[1])), float(target_m[2])
        if not self.radius_m[0] <= radius <= self.radius_m[1]:
            return (f"its distance from the base axis {radius:.4g} m is outside the arm's reach "
                    f"[{self.radius_m[0]:.4g}, {self.radius_m[1]:.4g}] m")
        if not self.height_m[0] <= height <= self.height_m[1]:
            return f"its height {height:.4g} m is outside the arm's reach [{self.height_m[0]:.4g}, {self.height_m[1]:.4g}] m"
        return None


def reach_envelope(robot, *, n_nodes: int = 11) -> ReachEnvelope:
    """The :class:`ReachEnvelope` of ``robot`` (n_nodes^2 forward kinematics: 0.08 s for D, 0.01 s for A-C; the widening about 0.14 m)."""
    from cmrobot.rigid.kinematics import forward_kinematics

    ws = robot.workspace
    lower, upper = ws.host_lower_rad, ws.host_upper_rad
    host = 0.5 * (lower + upper)
    radius, height = np.empty((n_nodes, n_nodes)), np.empty((n_nodes, n_nodes))
    for i, theta2 in enumerate(np.linspace(lower[1], upper[1], n_nodes)):
        for j, theta3 in enumerate(np.linspace(lower[2], upper[2], n_nodes)):
            host[1], host[2] = theta2, theta3
            end = forward_kinematics(robot, host, host=True).position_m
            radius[i, j], height[i, j] = np.hypot(end[0], end[1]), end[2]
    step = max(float(np.abs(np.diff(v, axis=a)).max()) for v in (radius, height) for a in (0, 1))
    margin = 2.0 * step  # a cell centre is within both axes' half-cell changes (<= step) of a node; twice that
    return ReachEnvelope(radius_m=(max(0.0, float(radius.min()) - margin), float(radius.max()) + margin),
                         height_m=(float(height.min()) - margin, float(height.max()) + margin), margin_m=margin, n_nodes=n_nodes)


def _reach(robot, target: np.ndarray, yaw: float, guess, what: str) -> np.ndarray:
    """Host angles [rad] of A13 at ``target`` [m] with ``yaw`` [rad] (within 1e-10 m), or
    WorkspaceError naming ``what`` and the joint limit the nearest pose of the workspace sits
    on. From ``guess`` (the neighbouring box) by continuation first: the same branch, and a
    few forward kinematics instead of a global least-squares search."""
    from scipy.optimize import least_squares

    from cmrobot.motion.cartesian import follow
    from cmrobot.rigid.kinematics import forward_kinematics, inverse_kinematics

    if guess is not None:  # continuation from the neighbouring box (its branch), the global search if it fails
        try:
            host, _ = follow(robot, guess, target, yaw, tol_m=1e-10)
        except KinematicsError:
            pass
        else:
            if robot.workspace.contains(host, host=True):
                return host
    try:
        return inverse_kinematics(robot, target, yaw, host_guess_rad=guess, tol_m=1e-10).host_theta_rad
    except KinematicsError as exc:
        ws = robot.workspace
        lower, upper = ws.host_lower_rad, ws.host_upper_rad

        def residual(host):
            end = forward_kinematics(robot, host, host=True)
            return np.append(end.position_m - target, 0.1 * np.angle(np.exp(1j * (end.yaw_rad - yaw))))

        starts = [] if guess is None else [np.clip(guess, lower, upper)]
        for f2, f3 in ((0.5, 0.5), (0.95, 0.05), (0.05, 0.95), (0.95, 0.95), (0.05, 0.05)):
            start = 0.5 * (lower + upper)
            start[1], start[2] = lower[1] + f2 * (upper[1] - lower[1]), lower[2] + f3 * (upper[2] - lower[2])
            start[0] = np.clip(np.arctan2(-target[0], target[1]), lower[0], upper[0])
            starts.append(start)
        fit = min((least_squares(residual, s, bounds=(lower, upper)) for s in starts), key=lambda f: f.cost)
        span = upper - lower
        near_low = np.abs(fit.x - lower) <= 1e-4 * span
        near_high = np.abs(fit.x - upper) <= 1e-4 * span
        at = [f"host theta{i + 1} at its {'lower' if near_low[i] else 'upper'} limit "
              f"{math.degrees(lower[i] if near_low[i] else upper[i]):.2f} deg (allowed [{math.degrees(lower[i]):.2f}, "
              f"{math.degrees(upper[i]):.2f}] deg)" for i in range(4) if near_low[i] or near_high[i] or fit.active_mask[i]]
        where = ("; ".join(at) if at else "no joint at a limit: the arm is at its reach there (host angles "
                 f"{np.round(np.degrees(fit.x), 2).tolist()} deg)")
        raise WorkspaceError(f"configuration {robot.config}: {what} at {np.round(target, 6).tolist()} m (yaw "
                             f"{math.degrees(yaw):.2f} deg) is outside the workspace: the nearest pose has {where}, "
                             f"{np.linalg.norm(fit.fun[:3]):.4g} m away. Move the pallet or the pick point inside the "
                             "common workspace of the configurations") from exc


def _check_envelope(robot, pattern: PalletPattern, up: np.ndarray) -> None:
    """WorkspaceError for the first pose outside the robot's :class:`ReachEnvelope` (fast:
    no inverse kinematics)."""
    envelope = reach_envelope(robot)
    poses = [("the pick point", pattern.pick_m), ("the point above the pick", pattern.pick_m + up)]
    for index, target in zip(pattern.indices(), pattern.place_a13_m(robot.params)):
        what = f"box (row {index[0]}, column {index[1]}, layer {index[2]})"
        poses += [(what, target), (f"the point above {what}", target + up)]
    for what, target in poses:
        why = envelope.outside(target)
        if why is not None:
            raise WorkspaceError(f"configuration {robot.config}: {what} at {np.round(target, 6).tolist()} m is outside the "
                                 f"workspace: {why}. Move the pallet or the pick point inside the common workspace of the "
                                 "configurations")


def solve_pattern(robot, pattern: PalletPattern) -> tuple[np.ndarray, np.ndarray, list[PlacePose]]:
    """Host angles of the pick, above the pick, and of every box's place and above-place pose.

    Every box is checked before any move is planned: the first box out of reach raises.

    Returns:
        ``(pick_host_rad, above_pick_host_rad, places)``.

    Raises:
        WorkspaceError: a pose out of the workspace, naming the box (row, column, layer) or
            the pick and the joint limit it violates.
    """
    up = np.array([0.0, 0.0, pattern.approach_height_m])
    _check_envelope(robot, pattern, up)
    pick = _reach(robot, pattern.pick_m, pattern.pick_yaw_rad, None, "the pick point")
    above_pick = _reach(robot, pattern.pick_m + up, pattern.pick_yaw_rad, pick, "the point above the pick")
    places = []
    guess = None
    for index, target, yaw in zip(pattern.indices(), pattern.place_a13_m(robot.params), pattern.yaw_rad):
        what = f"box (row {index[0]}, column {index[1]}, layer {index[2]})"
        place = _reach(robot, target, float(yaw), guess, what)
        above = _reach(robot, target + up, float(yaw), place, f"the point above {what}")
        guess = place
        places.append(PlacePose(index, target, target + up, float(yaw), place, above))
    return pick, above_pick, places


#: Pattern solves already done in this process, by (kinematic digest of the robot, the poses
#: asked for): robots that share a linkage -- designs that change sections, walls, masses or
#: reducers, the loaded and the empty arm -- reach the same poses with the same angles, so
#: the pattern is solved once per linkage (bounded: the oldest entry goes first).
_SOLVED: OrderedDict = OrderedDict()
#: Entries :data:`_SOLVED` holds at most.
SOLVED_CACHE_SIZE = 64
_SOLVED_LOCK = threading.Lock()


def solve_pattern_once(robot, pattern: PalletPattern) -> tuple[np.ndarray, np.ndarray, list[PlacePose]]:
    """:func:`solve_pattern`, from the process's cache when a robot of the same linkage
    (:func:`cmrobot.rigid.kinematics.kinematic_digest`: joints, frames, closures, workspace
    box) met the same poses before (pick, approach height, every box's place and yaw, exact
    bytes) -- the same numbers as solving afresh, since the solve depends on nothing else.
    A pattern out of reach raises every time (failures are not cached). The arrays returned
    are read-only (shared by every caller)."""
    from cmrobot.rigid.kinematics import kinematic_digest

    poses = np.concatenate([pattern.pick_m, [pattern.pick_yaw_rad, pattern.approach_height_m],
                            pattern.place_a13_m(robot.params).ravel(), pattern.yaw_rad]).astype(float)
    key = (kinematic_digest(robot), poses.tobytes(), tuple(pattern.indices()))
    with _SOLVED_LOCK:
        if key in _SOLVED:
            _SOLVED.move_to_end(key)
            pick, above_pick, places = _SOLVED[key]
            return pick, above_pick, list(places)
    pick, above_pick, places = solve_pattern(robot, pattern)
    solved = (_read_only(pick), _read_only(above_pick),
              tuple(PlacePose(p.index, _read_only(p.place_m), _read_only(p.above_m), p.yaw_rad, _read_only(p.place_host_rad),
                              _read_only(p.above_host_rad)) for p in places))
    with _SOLVED_LOCK:
        _SOLVED[key] = solved
        while len(_SOLVED) > SOLVED_CACHE_SIZE:
            _SOLVED.popitem(last=False)
    return solved[0], solved[1], list(solved[2])


def _read_only(array: np.ndarray) -> np.ndarray:
    """A read-only copy of ``array``."""
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out
