"""Model parameters: the registry of names, units and allowed ranges, and validation.

The values live in one YAML file (``urdf/params/default.yaml``, SI units, angles in
degrees); this module knows what each key means and checks a parameter set before it is
compiled. Entries that are ``null`` in the file are *derived*: each parallelogram side
defaults to the side the paper's eq. (1)-(4) make it equal to.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources

from cmrobot.errors import ParameterError
from cmrobot.io import read_yaml_file

__all__ = ["DRIVE_SOURCE", "PARAMETERS", "ParameterSpec", "default_params", "format_params_yaml", "load_params_file", "resolve_params"]


#: Unit of a parameter, by the suffix of its name.
_UNITS = (("_nm_per_rad", "N m/rad"), ("_kgm3", "kg/m^3"), ("_kgm2", "kg m^2"), ("_pa", "Pa"), ("_kg", "kg"), ("_deg", "deg"),
          ("_nm", "N m"), ("_rad_s", "rad/s"), ("_rad_s2", "rad/s^2"), ("_rad_s3", "rad/s^3"), ("_m", "m"))

#: Plausible magnitudes [in the parameter's unit]: beyond these a value is a typo (or an
#: overflow waiting to happen: 1e300 m would become inf in the inertia), not a design.
_MAGNITUDE = {"m": 10.0, "kg": 1.0e3, "deg": 360.0, "Pa": 1.0e13, "kg/m^3": 3.0e4, "N m/rad": 1.0e12, "1": 100.0,
              "kg m^2": 1.0e2, "N m": 1.0e5, "rad/s": 1.0e4, "rad/s^2": 1.0e6, "rad/s^3": 1.0e8}


@dataclass(frozen=True)
class ParameterSpec:
    """What one parameter is.

    Attributes:
        name: Key in the parameter file; its suffix gives the unit (``_m``, ``_deg``,
            ``_kg``, ``_pa``, ``_kgm3``, ``_nm_per_rad``, ``_kgm2``, ``_nm``, ``_rad_s``,
            ``_rad_s2``, ``_rad_s3``; none for ratios).
        kind: ``"positive"`` (> 0), ``"nonnegative"`` (>= 0) or ``"real"`` (any finite).
        doc: One-line meaning.
    """

    name: str
    kind: str
    doc: str

    @property
    def unit(self) -> str:
        """Unit of the value (``"m"``, ``"kg"``, ``"deg"``, ``"Pa"``, ``"kg/m^3"``,
        ``"N m/rad"``; ``"1"`` for a ratio)."""
        return next((unit for suffix, unit in _UNITS if self.name.endswith(suffix)), "1")

    @property
    def bounds(self) -> tuple[float, float]:
        """Allowed closed range ``(lower, upper)`` in :attr:`unit` (a positive parameter
        must also be != 0)."""
        top = _MAGNITUDE[self.unit]
        return (-top if self.kind == "real" else 0.0, top)

    def to_dict(self, value: float | None = None) -> dict:
        """JSON-ready description (name, value, unit, bounds, kind, description)."""
        lower, upper = self.bounds
        return {"name": self.name, "value": value, "unit": self.unit, "lower": lower, "upper": upper,
                "kind": self.kind, "description": self.doc}


def _specs() -> dict[str, ParameterSpec]:
    table = [
        ("pedestal_height_m", "positive", "floor to the yaw pair A1"),
        ("column_height_m", "positive", "A1 to the shoulder A2 (vertical column)"),
        ("shoulder_forward_m", "nonnegative", "horizontal offset of A2 from the yaw axis"),
        ("big_arm_length_m", "positive", "L_A6A9 = L_A2A4 (big arm)"),
        ("forearm_length_m", "positive", "L_A9A12 (forearm)"),
        ("end_member_length_m", "positive", "L_A12A13 (end member, kept horizontal)"),
        ("leveling_crank_m", "positive", "L_A2A3 = L_A4A7 = L_A12A11 (vertical members)"),
        ("big_arm_zero_deg", "real", "angle of A6A9 to the horizontal at theta2 = 0"),
        ("elbow_zero_deg", "real", "angle of A9A12 relative to A6A9 at host thetaA3 = 0"),
        ("lev_rod1_length_m", "positive", "L_A8A10 (= L_A6A9 for an ideal parallelogram)"),
        ("lev_rod2_length_m", "positive", "L_A10A11 (= L_A9A12 for an ideal parallelogram)"),
        ("b_crank_length_m", "positive", "L_B1B2 = L_A9B3"),
        ("b_lever_angle_deg", "real", "direction of A9B3 relative to A9->A12"),
        ("b_pivot_offset_m", "real", "L_A6B2: B2 behind the shoulder along the big arm's zero direction"),
        ("b_rod_length_m", "positive", "L_B1B3 = L_A6A9 + L_A6B2"),
        ("c_crank_length_m", "positive", "L_C1C2 = L_A6A5 (crank and big-arm tail)"),
        ("c_pivot_drop_m", "positive", "C1 below A2 on the column (length of the bracket A2C1)"),
        ("c_rod_length_m", "positive", "L_C2A5 = L_C1A6 (the coupler, vertical)"),
        ("d_crank_length_m", "positive", "L_D1D2 = L_ID3 = L_JD4"),
        ("d_crank_zero_deg", "real", "angle of D1D2 to the horizontal at theta4 = 0"),
        ("d_idler_angle_deg", "real", "angle between the idler arms ID3 and IH"),
        ("d_bevel_ratio", "positive", "gripper angle per rad of crank J relative to the end member"),
        ("d_rod1_length_m", "positive", "L_D2D3 (= L_A6A9)"),
        ("d_rod2_length_m", "positive", "L_HD4 (= L_A9A12)"),
        ("link_density_kgm3", "positive", "density of the links (6061-T6: 2700)"),
        ("link_young_pa", "positive", "Young's modulus of the links"),
        ("link_shear_pa", "positive", "shear modulus of the links"),
        ("joint_density_kgm3", "positive", "density of the pins (bearing steel)"),
        ("motor1_mass_kg", "positive", "motor + reducer 1 (base yaw)"),
        ("motor2_mass_kg", "positive", "motor + reducer 2 (big arm)"),
        ("motor3_mass_kg", "positive", "motor + reducer 3 (forearm)"),
        ("motor4_mass_kg", "positive", "motor + reducer 4 (end member / gripper)"),
        ("motor_radius_m", "positive", "radius of a motor + reducer cylinder"),
        ("reducer_stiffness_nm_per_rad", "positive", "torsional stiffness of a motor + reducer holding its joint (FEM)"),
        ("motor_length_m", "positive", "length of a motor + reducer cylinder"),
        ("gripper_length_m", "positive", "gripper plate length"),
        ("rated_payload_kg", "positive",
         "rated payload at A13 (a box on the gripper plate); 20 kg: a 4-axis palletizer of ~1.1 m reach "
         "(ABB IRB 260: 30 kg at 1.53 m, scaled by reach) handling the 20-25 kg cases of manual-handling "
         "limits (ISO 11228-1: 25 kg reference mass)"),
    ]
    table += _drive_specs()
    for member in ("pedestal", "column", "big_arm", "forearm", "end_member", "rod", "crank", "gripper"):
        table.append((f"{member}_b_m", "positive", f"{member} section width along the pin axis"))
        table.append((f"{member}_h_m", "positive", f"{member} section height in the arm plane"))
        if member != "gripper":
            table.append((f"{member}_wall_m", "nonnegative", f"{member} tube wall (0 = solid)"))
    return {name: ParameterSpec(name, kind, doc) for name, kind, doc in table}


#: Where the drive numbers of the shipped set come from (the paper gives none).
DRIVE_SOURCE = (
    "assumed catalogue class, not a measured drive: AC servos at 3000 rpm (314.16 rad/s) with the common 300 % "
    "peak overload (rated torque = power / speed: 2 kW 6.37 N m for motors 1-3, 400 W 1.27 N m for motor 4), "
    "low-inertia rotors of that class, RV reducers 81:1 (axes 1-3) and a 50:1 harmonic reducer (axis 4); "
    "joint acceleration and jerk limits of a palletizer of this size"
)


def _drive_specs() -> list[tuple[str, str, str]]:
    """Motor, reducer and planner limits of motors 1-4 (motor side unless 'joint')."""
    rows = []
    for i in range(1, 5):
        rows += [
            (f"motor{i}_max_speed_rad_s", "positive", f"motor {i}: largest shaft speed (motor side)"),
            (f"motor{i}_rated_torque_nm", "positive", f"motor {i}: continuous (rated) shaft torque (motor side)"),
            (f"motor{i}_peak_torque_nm", "positive", f"motor {i}: peak shaft torque (motor side)"),
            (f"motor{i}_rotor_inertia_kgm2", "positive", f"motor {i}: rotor (+ reducer input) inertia (motor side)"),
            (f"motor{i}_reducer_ratio", "positive", f"motor {i}: reducer ratio, motor turns per joint turn"),
            (f"joint{i}_max_accel_rad_s2", "positive", f"joint {i}: largest acceleration the planner uses (link side)"),
            (f"joint{i}_max_jerk_rad_s3", "positive", f"joint {i}: largest jerk the planner uses (link side)"),
        ]
    return rows


#: Every valid parameter, by name.
PARAMETERS: dict[str, ParameterSpec] = _specs()

_DERIVED = {
    "lev_rod1_length_m": lambda p: p["big_arm_length_m"],
    "lev_rod2_length_m": lambda p: p["forearm_length_m"],
    "b_rod_length_m": lambda p: p["big_arm_length_m"] + p["b_pivot_offset_m"],
    "c_rod_length_m": lambda p: p["c_pivot_drop_m"],
    "d_rod1_length_m": lambda p: p["big_arm_length_m"],
    "d_rod2_length_m": lambda p: p["forearm_length_m"],
}


def load_params_file(path) -> dict[str, float | None]:
    """Read a YAML parameter file (SI units, angles in deg) without resolving it.

    Raises:
        ParameterError: if the file cannot be read or is not a mapping of known names.
    """
    data = read_yaml_file(path, what="parameter file", error=ParameterError,
                          hint="write one name: value per line, e.g. motor4_mass_kg: 3.5")
    if data is None:
        raise ParameterError(f"parameter file {str(path)!r} is empty; write one name: value per line, "
                             "e.g. motor4_mass_kg: 3.5 (names: cmrobot params)")
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file {str(path)!r} must hold a mapping of name: value lines, "
                             f"got a {type(data).__name__}; e.g. motor4_mass_kg: 3.5")
    _check_names(data, f"parameter file {str(path)!r}")
    return data


def default_params() -> dict[str, float | None]:
    """The shipped default parameter set (unresolved: derived entries are ``None``)."""
    return dict(_shipped_defaults())


@functools.lru_cache(maxsize=1)
def _shipped_defaults() -> dict[str, float | None]:
    """The shipped file, read once per process (package data does not change)."""
    with resources.as_file(resources.files("cmrobot.urdf") / "params" / "default.yaml") as path:
        return load_params_file(path)


def _check_names(values: Mapping, where: str) -> None:
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise ParameterError(
            f"unknown parameter(s) {unknown} in {where}; valid names are: {', '.join(sorted(PARAMETERS))}"
        )


def resolve_params(overrides: Mapping[str, float] | None = None, base: Mapping | None = None) -> dict[str, float]:
    """Merge overrides into a base set, derive the ``null`` entries and validate.

    Args:
        overrides: Parameter values to change (SI units, angles in deg).
        base: Starting set; the shipped defaults when omitted.

    Returns:
        A complete parameter dict of floats.

    Raises:
        ParameterError: unknown name (lists the valid ones), non-numeric, NaN/inf,
            non-positive length or mass, or a tube wall too thick for its section.
    """
    params = dict(default_params() if base is None else base)
    overrides = dict(overrides or {})
    _check_names(overrides, "the parameter overrides")
    params.update(overrides)
    missing = sorted(set(PARAMETERS) - set(params))
    if missing:
        raise ParameterError(f"parameter set lacks {missing}; start from cmrobot.rigid.params.default_params()")
    for name, value in list(params.items()):
        if value is None:
            if name not in _DERIVED:
                raise ParameterError(f"parameter {name!r} is null but has no derived default; give a number")
            continue
        params[name] = _check_value(name, value)
    for name, rule in _DERIVED.items():
        if params[name] is None:
            params[name] = _check_value(name, rule(params))
    for member in ("pedestal", "column", "big_arm", "forearm", "end_member", "rod", "crank"):
        wall, b, h = params[f"{member}_wall_m"], params[f"{member}_b_m"], params[f"{member}_h_m"]
        if wall > 0 and 2 * wall >= min(b, h):
            raise ParameterError(
                f"{member}_wall_m = {wall} m is too thick for a {b} x {h} m section: "
                f"it must be < {min(b, h) / 2} m (or 0 for a solid section)"
            )
    return params


def _check_value(name: str, value) -> float:
    spec = PARAMETERS[name]
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"parameter {name!r} must be a number ({spec.doc}), got {value!r}") from exc
    if not math.isfinite(number):
        raise ParameterError(f"parameter {name!r} must be finite ({spec.doc}), got {number}")
    if spec.kind == "positive" and number <= 0:
        raise ParameterError(f"parameter {name!r} must be > 0 ({spec.doc}), got {number}; give a positive value")
    if spec.kind == "nonnegative" and number < 0:
        raise ParameterError(f"parameter {name!r} must be >= 0 ({spec.doc}), got {number}")
    lower, upper = spec.bounds
    if not lower <= number <= upper:
        raise ParameterError(f"parameter {name!r} = {number} {spec.unit} is outside its plausible range "
                             f"[{lower:g}, {upper:g}] {spec.unit} ({spec.doc})")
    return number


def format_params_yaml(params: Mapping[str, float | None], header: str = "") -> str:
    """A parameter file (YAML) with every key documented by a comment; ``None`` -> ``null``."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += ["# cmrobot parameter file: SI units (m, kg, Pa, kg/m^3), angles in deg; null = derived."]
    for name in PARAMETERS:
        if name not in params:
            continue
        value = params[name]
        text = "null" if value is None else repr(float(value))
        lines.append(f"{name}: {text}  # {PARAMETERS[name].doc}")
    return "\n".join(lines) + "\n"
