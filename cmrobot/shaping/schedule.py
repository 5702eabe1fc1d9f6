"""Gain scheduling of shapers: the first in-plane and first lateral modes over pose x payload,
computed once from the dynamics maps, cached on disk, and looked up along the moves.

:func:`mode_map` runs :func:`cmrobot.dynamics.maps.dynamics_map` once per payload (host
angle grid, the same poses in every configuration) and stacks the two frequencies into a
:class:`ModeMap`. The map is stored in the user's cache folder
(:func:`cmrobot.fem.section_solver.cache_root` ``/mode_maps``: ``$CMROBOT_CACHE_DIR``, else the
platform's user cache folder; ``off`` disables it), one ``.npz`` per key: the SHA-256 of the
configuration, the digest of the whole resolved parameter set (stiffnesses too: the URDF
does not carry them), the URDF's digest, the grid, the fixed angles, the payloads and their
box, the modes, the damping, the library version and :data:`MODE_MAP_VERSION`; written
atomically (:func:`cmrobot.io.atomic_path`), so a run that dies leaves no half file, and a
damaged file is computed again.

Interpolation: ``1 / f^2`` is interpolated, not f -- bilinearly over the host angles and
linearly in the payload mass. For a mode whose modal mass grows with the payload and whose
stiffness does not (a mass on a spring), ``1 / omega^2 = m / k`` is exactly linear in the
mass, so two payloads bracket every payload between them.

Scheduling (:func:`scheduled_shaper`): switched per segment, not blended. The residual a
rest-to-rest leg leaves is set by the modes at the pose where it stops and with the payload
it carries: every impulse of the shaper acts on the same leg, and the frequencies vary by
about 2 % along a leg of the pallet cycle but by 30-40 % when the 20 kg box is gripped or
released, which happens between legs. So each leg gets the shaper designed from the map at
its end pose and its payload (``ModeMap.lookup`` over a leg's samples gives the spread a
blend would follow: within ZV's tolerance).
"""

from __future__ import annotations

import hashlib
import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cmrobot.errors import ShapingError
from cmrobot.shaping.design import design_shaper, modal_damping_ratio
from cmrobot.shaping.shaper import Shaper

__all__ = ["CACHE_ENV", "ModeMap", "cache_dir", "mode_map", "scheduled_shaper"]

#: Environment variable naming the cache folder.
CACHE_ENV = "CMROBOT_CACHE_DIR"
#: Version of what a cached mode map holds: raise it when the beam model, the dynamics map or
#: the damping model changes the frequencies (the package version alone does not move with them).
MODE_MAP_VERSION = 2
#: Modes the map holds, by name.
MODES = ("in_plane", "lateral")
#: Grid points per axis accepted.
GRID_RANGE = (2, 41)
#: Payloads accepted per map.
MAX_PAYLOADS = 8


@dataclass(frozen=True, eq=False)
class ModeMap:
    """First in-plane and lateral natural frequencies over host angles x payload.

    Attributes:
        config: Configuration name.
        payloads_kg: Payload masses [kg], increasing, (k,).
        axis2_rad, axis3_rad: Host-angle grid axes theta2, thetaA3 [rad], (n2,), (n3,).
        in_plane_hz, lateral_hz: Frequencies [Hz], (k, n2, n3) (no NaN: a mechanism pose is refused).
        damping: ``(alpha_per_s, beta_s)`` of the Rayleigh damping the maps used.
        key: The cache key (SHA-256 of :attr:`settings`).
        settings: What made the map (configuration, parameters digest, grid, payloads, box, version...).
    """

    config: str
    payloads_kg: np.ndarray
    axis2_rad: np.ndarray
    axis3_rad: np.ndarray
    in_plane_hz: np.ndarray
    lateral_hz: np.ndarray
    damping: tuple[float, float]
    key: str
    settings: dict = field(default_factory=dict)

    def frequencies_hz(self, mode: str) -> np.ndarray:
        """The (k, n2, n3) frequencies of ``mode`` (``"in_plane"`` or ``"lateral"``)."""
        if mode not in MODES:
            raise ShapingError(f"mode {mode!r} must be one of {', '.join(MODES)}")
        return self.in_plane_hz if mode == "in_plane" else self.lateral_hz

    def damping_ratio(self, frequency_hz) -> np.ndarray:
        """Modal damping ratio [-] at ``frequency_hz`` [Hz] (the maps' Rayleigh damping)."""
        from cmrobot import fem

        return modal_damping_ratio(fem.RayleighDamping(*self.damping), frequency_hz)

    def lookup(self, host_rad, payload_kg: float, mode: str) -> np.ndarray:
        """Interpolated frequency [Hz] of ``mode`` at host angles ``host_rad`` ((4,) or (n, 4),
        theta2 and thetaA3 used) and ``payload_kg`` (module docstring: 1/f^2 bilinear in the
        angles, linear in the mass).

        Raises:
            ShapingError: a pose outside the grid or a payload outside the map's payloads.
        """
        h = np.atleast_2d(np.asarray(host_rad, dtype=float))
        a2, a3 = h[:, 1], h[:, 2]
        slack = 1e-9
        for axis, values, name in ((self.axis2_rad, a2, "theta2"), (self.axis3_rad, a3, "thetaA3")):
            if np.any(values < axis[0] - slack) or np.any(values > axis[-1] + slack):
                bad = values[(values < axis[0] - slack) | (values > axis[-1] + slack)][0]
                raise ShapingError(f"mode map of {self.config}: host {name} = {math.degrees(bad):.6g} deg is outside the map's "
                                   f"[{math.degrees(axis[0]):.6g}, {math.degrees(axis[-1]):.6g}] deg")
        m = float(payload_kg)
        p = self.payloads_kg
        if not (math.isfinite(m) and p[0] - 1e-12 <= m <= p[-1] + 1e-12):
            raise ShapingError(f"mode map of {self.config}: payload {payload_kg!r} kg is outside the mapped payloads "
                               f"[{p[0]:g}, {p[-1]:g}] kg; map it (mode_map(..., payloads_kg=...))")
        inv = self.frequencies_hz(mode) ** -2.0
        if p.size == 1:
            layer = inv[0]
        else:
            j = int(np.clip(np.searchsorted(p, m, side="right") - 1, 0, p.size - 2))
            w = (m - p[j]) / (p[j + 1] - p[j])
            layer = (1.0 - w) * inv[j] + w * inv[j + 1]
        out = _bilinear(self.axis2_rad, self.axis3_rad, layer, np.clip(a2, self.axis2_rad[0], self.axis2_rad[-1]),
                        np.clip(a3, self.axis3_rad[0], self.axis3_rad[-1]))
        return out ** -0.5

    def to_npz(self, path) -> None:
        """Store the map (atomically) at ``path``."""
        from cmrobot.io import atomic_path

        with atomic_path(path, what="mode map cache") as tmp:
            with open(tmp, "wb") as handle:
                np.savez(handle, payloads_kg=self.payloads_kg, axis2_rad=self.axis2_rad, axis3_rad=self.axis3_rad,
                         in_plane_hz=self.in_plane_hz, lateral_hz=self.lateral_hz, damping=np.array(self.damping),
                         settings=np.array(json.dumps({"config": self.config, "key": self.key, **self.settings})))

    @classmethod
    def from_npz(cls, path) -> ModeMap:
        """A map stored by :meth:`to_npz`."""
        with np.load(path, allow_pickle=False) as data:
            settings = json.loads(str(data["settings"]))
            config, key = settings.pop("config"), settings.pop("key")
            return cls(config, data["payloads_kg"], data["axis2_rad"], data["axis3_rad"], data["in_plane_hz"],
                       data["lateral_hz"], tuple(float(v) for v in data["damping"]), key, settings)


def _bilinear(x: np.ndarray, y: np.ndarray, values: np.ndarray, xq: np.ndarray, yq: np.ndarray) -> np.ndarray:
    i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
    j = np.clip(np.searchsorted(y, yq, side="right") - 1, 0, y.size - 2)
    u = (xq - x[i]) / (x[i + 1] - x[i])
    v = (yq - y[j]) / (y[j + 1] - y[j])
    return ((1 - u) * (1 - v) * values[i, j] + u * (1 - v) * values[i + 1, j] + (1 - u) * v * values[i, j + 1]
            + u * v * values[i + 1, j + 1])


def cache_dir() -> Path | None:
    """The cache folder (module docstring), created if missing; None when the disk caches are
    off (``$CMROBOT_CACHE_DIR=off``, :func:`cmrobot.fem.section_solver.cache_root`)."""
    from cmrobot.fem.section_solver import cache_root

    root = cache_root()
    if root is None:
        return None
    path = root / "mode_maps"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ShapingError(f"cannot create the cache folder {str(path)!r}: {exc.strerror}; set {CACHE_ENV} to a "
                           "writable folder (or to off)") from exc
    return path


def _payloads(payloads_kg) -> np.ndarray:
    p = np.unique(np.atleast_1d(np.asarray(payloads_kg, dtype=float)))
    if p.size == 0 or p.size > MAX_PAYLOADS or not np.all(np.isfinite(p)) or np.any(p < 0):
        raise ShapingError(f"payloads_kg = {np.atleast_1d(payloads_kg).tolist()} must be 1-{MAX_PAYLOADS} finite "
                           "masses >= 0 [kg]")
    return p


def mode_map(config: str, *, params: dict | None = None, payloads_kg=(0.0,), box_m=(0.3, 0.3, 0.3), grid: int = 9,
             theta1_rad: float = 0.0, theta4_rad: float = 0.0, n_modes: int = 16, use_cache: bool = True,
             executor=None) -> ModeMap:
    """The :class:`ModeMap` of ``config`` for ``payloads_kg`` (from the cache when it holds it).

    Args:
        config: ``"A"``..``"D"``.
        params: Parameter overrides (as for :func:`cmrobot.load`).
        payloads_kg: Payload masses [kg] (a box of sides ``box_m`` [m] at the gripper); 0 = empty.
        grid: Points per axis of the host-angle grid (2-41).
        theta1_rad, theta4_rad: Fixed base yaw and gripper angle of the maps [rad].
        n_modes: Modes of the maps' modal analyses.
        use_cache: Read and write the disk cache.
        executor: Where the maps run (:func:`cmrobot.dynamics.maps.dynamics_map`).
    """
    import cmrobot
    from cmrobot.dynamics.maps import dynamics_map
    from cmrobot.dynamics.vibration import DEFAULT_DAMPING
    from cmrobot.fem.section_solver import current_section_mesh
    from cmrobot.rigid.cache import params_digest, robot_for, urdf_sha256
    from cmrobot.rigid.payload import Payload

    if not (isinstance(grid, (int, np.integer)) and GRID_RANGE[0] <= grid <= GRID_RANGE[1]):
        raise ShapingError(f"mode map grid = {grid!r} must be an integer in [{GRID_RANGE[0]}, {GRID_RANGE[1]}] points per axis")
    payloads = _payloads(payloads_kg)
    empty = robot_for(config, params or {})
    settings = {"config": empty.config, "params_digest": params_digest(empty.params), "urdf_sha256": urdf_sha256(empty),
                "grid": int(grid), "theta1_rad": float(theta1_rad), "theta4_rad": float(theta4_rad),
                "payloads_kg": payloads.tolist(), "box_m": [float(v) for v in box_m], "n_modes": int(n_modes),
                "damping": [DEFAULT_DAMPING.alpha_per_s, DEFAULT_DAMPING.beta_s], "version": cmrobot.__version__, "map_version": MODE_MAP_VERSION,
                "section_elements_per_area": current_section_mesh(),
                "kind": "first in-plane and lateral frequencies (cmrobot.dynamics.maps.dynamics_map per payload)"}
    key = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()
    folder = cache_dir() if use_cache else None
    path = folder / f"{empty.config}-{key[:24]}.npz" if folder is not None else None
    if path is not None and path.exists():
        try:
            cached = ModeMap.from_npz(path)
            if cached.key == key:
                return cached
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            pass  # a damaged cache file is recomputed and replaced
    in_plane, lateral = [], []
    grid_used = None
    for mass in payloads:
        box = Payload(float(mass), box_m=tuple(box_m), name="mapped payload") if mass > 0 else None
        robot = robot_for(config, params or {}, payload=box)
        dmap = dynamics_map(robot, int(grid), theta1_rad=theta1_rad, theta4_rad=theta4_rad, n_modes=n_modes,
                            progress=False, executor=executor)
        bad = ~np.isfinite(dmap.in_plane_hz) | ~np.isfinite(dmap.lateral_hz)
        if np.any(bad & dmap.grid.inside):
            raise ShapingError(f"mode map of {config}: {int(bad.sum())} grid poses have no frequency (mechanism poses); "
                               "choose another grid")
        in_plane.append(dmap.in_plane_hz)
        lateral.append(dmap.lateral_hz)
        grid_used = dmap.grid
    result = ModeMap(empty.config, payloads, np.asarray(grid_used.axis2_rad), np.asarray(grid_used.axis3_rad),
                     np.stack(in_plane), np.stack(lateral), (DEFAULT_DAMPING.alpha_per_s, DEFAULT_DAMPING.beta_s), key,
                     {k: v for k, v in settings.items() if k != "config"})
    if path is not None:
        result.to_npz(path)
    return result


def scheduled_shaper(mode_map_: ModeMap, end_host_rad, payload_kg: float, *, kind: str = "zv",
                     modes=("in_plane",), tolerable_vibration: float = 0.05) -> Shaper:
    """The shaper of one leg (switched per segment, module docstring): ``kind`` designed for
    each of ``modes`` at the leg's end pose (host angles [rad]) and payload [kg], with the
    maps' modal damping, convolved."""
    f = [float(mode_map_.lookup(end_host_rad, payload_kg, m)[0]) for m in modes]
    if not f:
        raise ShapingError(f"scheduled_shaper: modes must name at least one of {', '.join(MODES)}")
    return design_shaper(kind, f, [float(mode_map_.damping_ratio(x)) for x in f], tolerable_vibration=tolerable_vibration)
