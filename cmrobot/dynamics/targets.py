"""What a calibration matches: residual-vibration metrics with units and uncertainties,
and/or a reference time series.

Metric targets (:data:`METRICS`) are the residual-vibration metrics of
:func:`cmrobot.fem.residual_vibration` of A13's Y or Z displacement, as
:func:`cmrobot.dynamics.simulate_vibration` computes them (window from the end of the
load; attenuation to 5 % of the maximum by :func:`cmrobot.fem.settling_time`'s rule:
within 5 % for the rest of the window, which runs two dominant periods past it):

========================  =========================================  ==============
name                      metric                                     units
========================  =========================================  ==============
``max_y``, ``max_z``      max \\|Y\\|, max \\|Z\\| in the window       m, mm, um
``period_y``, ``period_z`` dominant period (FFT peak)                 s, ms
``attenuation_y/_z``      time until \\|x\\| stays within 5 % of max    s, ms
========================  =========================================  ==============

Text form (the CLI's ``--target``): ``NAME=VALUE UNIT [+- UNCERTAINTY (UNIT | %)]``, e.g.
``max_z=1.664mm+-0.05mm`` or ``period_z=60ms+-2%``; spaces are allowed, ``±`` too. A
target without a unit is an error (a bare number is ambiguous: mm or m?). The
uncertainty is one standard deviation; a residual counts as ``(model - value) /
uncertainty``, so the weight of a target is 1 / uncertainty. Default: 2 % of the value.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from cmrobot.dynamics.reference import Reference
from cmrobot.errors import InputError

__all__ = ["DEFAULT_RELATIVE_UNCERTAINTY", "METRICS", "UNITS", "MetricTarget", "SeriesTarget", "parse_metric_target",
           "parse_uncertainty_m"]

#: Uncertainty of a target given without one: this fraction of its value.
DEFAULT_RELATIVE_UNCERTAINTY = 0.02
#: Units of each quantity and their size in SI.
UNITS = {"length": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6}, "time": {"s": 1.0, "ms": 1e-3}}


@dataclass(frozen=True)
class _Metric:
    axis: str
    field: str
    quantity: str
    label: str


#: Metric target name -> (axis, fem.ResidualVibration field, quantity, label).
METRICS = {
    "max_y": _Metric("y", "max_amplitude_m", "length", "max |Y|"),
    "max_z": _Metric("z", "max_amplitude_m", "length", "max |Z|"),
    "period_y": _Metric("y", "dominant_period_s", "time", "Y dominant period"),
    "period_z": _Metric("z", "dominant_period_s", "time", "Z dominant period"),
    "attenuation_y": _Metric("y", "attenuation_time_s", "time", "Y attenuation time (5 %)"),
    "attenuation_z": _Metric("z", "attenuation_time_s", "time", "Z attenuation time (5 %)"),
}


def _unit_factor(name: str, unit: str) -> float:
    quantity = METRICS[name].quantity
    units = UNITS[quantity]
    if unit not in units:
        raise InputError(f"target {name}: unit {unit!r} is not a {quantity} unit; use one of {', '.join(units)}")
    return units[unit]


@dataclass(frozen=True)
class MetricTarget:
    """One residual-vibration metric to match.

    Attributes:
        name: One of :data:`METRICS` (``max_y``, ``max_z``, ``period_y`` ...).
        value: Target value, in ``unit``.
        unit: Its unit (``m``, ``mm``, ``um`` for lengths; ``s``, ``ms`` for times).
        uncertainty: One standard deviation, in ``unit`` (None: 2 % of the value).
    """

    name: str
    value: float
    unit: str
    uncertainty: float | None = None

    def __post_init__(self) -> None:
        if self.name not in METRICS:
            raise InputError(f"unknown target {self.name!r}; targets are {', '.join(METRICS)}")
        if not self.unit:
            raise InputError(f"target {self.name} = {self.value!r} has no unit; give one of "
                             f"{', '.join(UNITS[METRICS[self.name].quantity])}")
        _unit_factor(self.name, self.unit)
        if not (np.isfinite(self.value) and self.value > 0):
            raise InputError(f"target {self.name} = {self.value!r} {self.unit} must be finite and > 0")
        if self.uncertainty is None:
            object.__setattr__(self, "uncertainty", DEFAULT_RELATIVE_UNCERTAINTY * float(self.value))
        if not (np.isfinite(self.uncertainty) and self.uncertainty > 0):
            raise InputError(f"target {self.name}: uncertainty {self.uncertainty!r} {self.unit} must be finite and > 0")

    @property
    def axis(self) -> str:
        """``"y"`` or ``"z"``."""
        return METRICS[self.name].axis

    @property
    def field(self) -> str:
        """The :class:`cmrobot.fem.ResidualVibration` attribute it matches (SI)."""
        return METRICS[self.name].field

    @property
    def value_si(self) -> float:
        """Target value [m or s]."""
        return float(self.value) * _unit_factor(self.name, self.unit)

    @property
    def uncertainty_si(self) -> float:
        """One standard deviation [m or s]."""
        return float(self.uncertainty) * _unit_factor(self.name, self.unit)

    def to_dict(self) -> dict:
        """JSON-ready description (in the target's unit and SI)."""
        return {"name": self.name, "label": METRICS[self.name].label, "value": self.value, "unit": self.unit,
                "uncertainty": self.uncertainty, "value_si": self.value_si, "uncertainty_si": self.uncertainty_si}


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_TARGET = re.compile(rf"^\s*(?P<name>\w+)\s*=\s*(?P<value>{_NUMBER})\s*(?P<unit>[^\s\d+±%-][^\s+±%]*)?\s*"
                     rf"(?:(?:\+-|\+/-|±)\s*(?P<unc>{_NUMBER})\s*(?P<uunit>%|[^\s\d][^\s]*)?)?\s*$")


def parse_metric_target(text: str) -> MetricTarget:
    """``"max_z=1.664mm+-0.05mm"`` -> :class:`MetricTarget` (see the module docstring).

    Raises:
        InputError: malformed text, unknown name, missing or wrong unit.
    """
    match = _TARGET.match(str(text))
    if match is None:
        raise InputError(f"target {text!r} must read NAME=VALUE UNIT [+- UNCERTAINTY UNIT|%], e.g. max_z=1.664mm+-0.05mm; "
                         f"names: {', '.join(METRICS)}")
    name, unit, uunit = match["name"], match["unit"], match["uunit"]
    if name not in METRICS:
        raise InputError(f"target {text!r}: unknown name {name!r}; targets are {', '.join(METRICS)}")
    units = ", ".join(UNITS[METRICS[name].quantity])
    if unit is None:
        raise InputError(f"target {text!r} has no unit; write e.g. {name}={match['value']}{next(iter(UNITS[METRICS[name].quantity]))} "
                         f"(units of {name}: {units})")
    value = float(match["value"])
    uncertainty = None
    if match["unc"] is not None:
        if uunit is None:
            raise InputError(f"target {text!r}: the uncertainty {match['unc']} has no unit; give % or one of {units}")
        uncertainty = float(match["unc"])
        if uunit == "%":
            uncertainty = uncertainty / 100.0 * value
        else:
            uncertainty = uncertainty * _unit_factor(name, uunit) / _unit_factor(name, unit)
    return MetricTarget(name, value, unit, uncertainty)


def parse_uncertainty_m(text: str, reference: Reference) -> float:
    """A series uncertainty ``"0.01mm"`` or ``"2%"`` (of the reference's largest \\|y\\|, \\|z\\|) -> [m].

    Raises:
        InputError: malformed, without a unit, or not > 0.
    """
    match = re.fullmatch(rf"\s*(?P<value>{_NUMBER})\s*(?P<unit>%|[^\s\d]+)?\s*", str(text))
    if match is None or match["unit"] is None:
        raise InputError(f"series uncertainty {text!r} must be a length with its unit (e.g. 0.01mm) or a percentage "
                         f"of the reference's peak (e.g. 2%)")
    value, unit = float(match["value"]), match["unit"]
    if unit == "%":
        result = value / 100.0 * SeriesTarget.peak_m(reference)
    elif unit in UNITS["length"]:
        result = value * UNITS["length"][unit]
    else:
        raise InputError(f"series uncertainty {text!r}: unit {unit!r} is not %, {', '.join(UNITS['length'])}")
    if not (np.isfinite(result) and result > 0):
        raise InputError(f"series uncertainty {text!r} must be > 0")
    return float(result)


@dataclass(frozen=True)
class SeriesTarget:
    """A reference time series to match, sample by sample, in Y and Z.

    Attributes:
        reference: The reference response (its ``clock`` says where its t = 0 lies).
        uncertainty_m: One standard deviation of each sample [m] (None: 1 % of the
            reference's largest \\|y\\| or \\|z\\|).
    """

    reference: Reference
    uncertainty_m: float | None = None

    def __post_init__(self) -> None:
        if self.uncertainty_m is None:
            object.__setattr__(self, "uncertainty_m", 0.01 * self.peak_m(self.reference))
        if not (np.isfinite(self.uncertainty_m) and self.uncertainty_m > 0):
            raise InputError(f"series uncertainty {self.uncertainty_m!r} m must be finite and > 0 "
                             "(a reference that is zero everywhere has no scale: give one in m)")

    @staticmethod
    def peak_m(reference: Reference) -> float:
        """Largest \\|y\\| or \\|z\\| of ``reference`` [m]."""
        return float(max(np.max(np.abs(reference.y_m)), np.max(np.abs(reference.z_m))))

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {"source": self.reference.source, "clock": self.reference.clock, "samples": int(self.reference.t_s.size),
                "dt_s": self.reference.dt_s, "duration_s": self.reference.duration_s, "uncertainty_m": self.uncertainty_m}
