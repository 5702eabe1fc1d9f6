"""A reference response of the end point A13: the time series a calibration matches.

The CSV format has three columns, ``t_s, y_m, z_m``: uniformly sampled time [s] and the
displacement of A13 along world y and z [m]. ``cmrobot vibration`` writes it
(``response_<config>.csv``) and so does ``cmrobot measure`` (``reference.csv``).

Where the reference's clock starts matters when it is compared with the model:

* ``clock="load"``: the first sample is the instant the load starts (t = 0 of the model),
  as in the responses ``cmrobot vibration`` writes;
* ``clock="residual"``: the first sample is the start of the residual vibration as
  :func:`cmrobot.dynamics.signals.residual_start_s` defines it (the first major peak), as
  ``cmrobot measure`` writes it: a measurement does not see when the load started.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field, replace

import numpy as np

from cmrobot.dynamics.signals import lowpass
from cmrobot.errors import InputError
from cmrobot.io import write_csv

__all__ = ["REFERENCE_CLOCKS", "REFERENCE_COLUMNS", "Reference", "load_reference_csv", "write_reference_csv"]

#: Where a reference's t = 0 lies (see the module docstring).
REFERENCE_CLOCKS = ("load", "residual")
#: Columns of the reference CSV.
REFERENCE_COLUMNS = ("t_s", "y_m", "z_m")
#: Fewest samples a reference may have.
MIN_SAMPLES = 8


@dataclass(frozen=True)
class Reference:
    """A reference end-point response.

    Attributes:
        t_s: Uniformly sampled times [s], starting at 0.
        y_m, z_m: Displacement of A13 along world y and z [m].
        clock: ``"load"`` or ``"residual"`` (see the module docstring).
        source: Where it came from (a file name), for reports.
    """

    t_s: np.ndarray = field(repr=False)
    y_m: np.ndarray = field(repr=False)
    z_m: np.ndarray = field(repr=False)
    clock: str = "load"
    source: str = ""

    def __post_init__(self) -> None:
        if self.clock not in REFERENCE_CLOCKS:
            raise InputError(f"reference clock {self.clock!r} must be one of {', '.join(REFERENCE_CLOCKS)}")
        t, y, z = (np.asarray(v, float) for v in (self.t_s, self.y_m, self.z_m))
        if t.ndim != 1 or y.shape != t.shape or z.shape != t.shape:
            raise InputError(f"reference t_s, y_m, z_m must be 1-D of equal length; got shapes {t.shape}, {y.shape}, {z.shape}")
        if t.size < MIN_SAMPLES:
            raise InputError(f"reference {self.source!r} has {t.size} samples; need at least {MIN_SAMPLES}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise InputError(f"reference {self.source!r} holds NaN or infinite values")
        steps = np.diff(t)
        if np.any(steps <= 0):
            bad = int(np.argmax(steps <= 0))
            raise InputError(f"reference {self.source!r}: time is not strictly increasing at sample {bad + 1} "
                             f"(t = {t[bad + 1]!r} s after {t[bad]!r} s)")
        if np.abs(steps - steps.mean()).max() > 1e-6 * steps.mean():
            raise InputError(f"reference {self.source!r}: time must be uniformly sampled (steps from {steps.min():g} "
                             f"to {steps.max():g} s); resample it")
        if abs(t[0]) > 1e-9 * steps.mean():
            raise InputError(f"reference {self.source!r}: time must start at 0 s (starts at {t[0]!r} s)")
        for name, value in (("t_s", t), ("y_m", y), ("z_m", z)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def dt_s(self) -> float:
        """Sampling interval [s]."""
        return float((self.t_s[-1] - self.t_s[0]) / (self.t_s.size - 1))

    @property
    def duration_s(self) -> float:
        """Time spanned [s]."""
        return float(self.t_s[-1])

    def lowpassed(self, cutoff_hz: float, *, order: int = 4) -> Reference:
        """The reference after a zero-phase Butterworth low-pass (:func:`signals.lowpass`)."""
        return replace(self, y_m=lowpass(self.y_m, dt_s=self.dt_s, cutoff_hz=cutoff_hz, order=order),
                       z_m=lowpass(self.z_m, dt_s=self.dt_s, cutoff_hz=cutoff_hz, order=order))


def load_reference_csv(path, *, clock: str = "load") -> Reference:
    """Read a reference CSV with columns ``t_s, y_m, z_m`` (time shifted to start at 0).

    Raises:
        InputError: missing file or column, missing/non-numeric values (names the row),
            time not strictly increasing or not uniformly sampled, an unknown ``clock``.
    """
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            rows = list(reader)
            found = list(reader.fieldnames or [])
    except OSError as exc:
        raise InputError(f"cannot read reference {str(path)!r}: {exc.strerror}") from exc
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"reference {str(path)!r} is not a CSV text file ({exc})") from exc
    if not found:
        raise InputError(f"reference {str(path)!r} is empty; it needs a header line {','.join(REFERENCE_COLUMNS)} "
                         "and at least 2 samples")
    if any(c not in found for c in REFERENCE_COLUMNS):
        raise InputError(f"reference {str(path)!r} needs columns {', '.join(REFERENCE_COLUMNS)}; found {found}")
    if len(rows) < 2:
        raise InputError(f"reference {str(path)!r} has {len(rows)} samples below its header; it needs at least 2")
    values = np.full((len(rows), 3), np.nan)
    for i, row in enumerate(rows):
        for j, c in enumerate(REFERENCE_COLUMNS):
            try:
                values[i, j] = float(row[c])
            except (TypeError, ValueError):
                raise InputError(f"reference {str(path)!r} row {i + 2}: {c} = {row[c]!r} is missing or not a number") from None
    if not np.all(np.isfinite(values)):
        bad = int(np.argwhere(~np.isfinite(values))[0, 0])
        raise InputError(f"reference {str(path)!r} row {bad + 2} holds NaN/inf")
    steps = np.diff(values[:, 0])
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        raise InputError(f"reference {str(path)!r}: time is not strictly increasing at row {bad + 3} "
                         f"(t = {values[bad + 1, 0]!r} s after {values[bad, 0]!r} s)")
    return Reference(values[:, 0] - values[0, 0], values[:, 1], values[:, 2], clock=clock, source=str(path))


def write_reference_csv(path, reference: Reference):
    """Write ``reference`` as a CSV ``t_s, y_m, z_m`` (floats read back bit for bit)."""
    return write_csv(path, REFERENCE_COLUMNS, zip(map(float, reference.t_s), map(float, reference.y_m), map(float, reference.z_m)))
