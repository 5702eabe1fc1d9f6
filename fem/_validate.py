"""Small input-validation helpers shared by the :mod:`fem` modules (private).

Every number given to the FEM layer must be a real number (``int``, ``float`` or a
NumPy real scalar; not ``bool``, not a string) that is finite and at most
:data:`MAX_MAGNITUDE` in absolute value (SI units); a quantity that must be > 0 must
also be at least :data:`MIN_POSITIVE`.  No physical quantity of a structure comes near
these limits (the Planck length is 1.6e-35 m), while values beyond them make the
products and quotients of a few inputs that the element formulas form
(``E I / L³``, ``12 E I / (G A_s L²)``, their squares) leave float64's range
(2.2e-308 … 1.8e308) and turn into inf/NaN.  The limits therefore turn a
would-be NaN result into an error that names the value.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from ._types import FloatArray
from .errors import FEMInputError

#: Largest magnitude accepted for a number given to the FEM layer (SI units).
MAX_MAGNITUDE = 1e100
#: Smallest value accepted for a quantity that must be > 0 (SI units).
MIN_POSITIVE = 1e-100


def describe(value: Any) -> str:
    """``repr`` of a value with its type when the type is the problem."""
    shown = repr(value)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    return f"{shown} ({type(value).__name__})"


def _real(value: Any, name: str, allowed: str) -> float:
    """``value`` as float if it is a real number (not bool/str) that is finite."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    if not ok and isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        ok = True
    if not ok:
        raise FEMInputError(f"{name} must be {allowed}, got {describe(value)}.")
    v = float(value)
    if not math.isfinite(v):
        raise FEMInputError(f"{name} must be {allowed}, got {value!r}.")
    return v


def positive(value: Any, name: str, unit: str, hint: str = "") -> float:
    """Return ``value`` as float if it is a number in [MIN_POSITIVE, MAX_MAGNITUDE].

    Args:
        value: The value to check.
        name: Parameter name used in the message.
        unit: Unit of the value used in the message (e.g. ``"Pa"``).
        hint: Optional extra advice appended to the message.

    Raises:
        FEMInputError: If ``value`` is not a real number in that range.
    """
    allowed = f"a finite number > 0 {unit} (within [{MIN_POSITIVE:g}, {MAX_MAGNITUDE:g}])"
    v = _real(value, name, allowed)
    if not MIN_POSITIVE <= v <= MAX_MAGNITUDE:
        raise FEMInputError(f"{name} must be {allowed}, got {value!r}. {hint}".rstrip())
    return v


def non_negative(value: Any, name: str, unit: str, hint: str = "") -> float:
    """Return ``value`` as float if it is a number in [0, MAX_MAGNITUDE].

    Raises:
        FEMInputError: If ``value`` is not a real number in that range.
    """
    allowed = f"a finite number >= 0 {unit} (at most {MAX_MAGNITUDE:g})"
    v = _real(value, name, allowed)
    if not 0.0 <= v <= MAX_MAGNITUDE:
        raise FEMInputError(f"{name} must be {allowed}, got {value!r}. {hint}".rstrip())
    return v


def finite(value: Any, name: str, unit: str) -> float:
    """Return ``value`` as float if it is a number with ``|value| <= MAX_MAGNITUDE``.

    Raises:
        FEMInputError: If ``value`` is not a real number in that range.
    """
    allowed = f"a finite number ({unit}) with magnitude at most {MAX_MAGNITUDE:g}"
    v = _real(value, name, allowed)
    if abs(v) > MAX_MAGNITUDE:
        raise FEMInputError(f"{name} must be {allowed}, got {value!r}.")
    return v


def finite_array(value: Any, name: str, unit: str, shape: tuple[int, ...] | None = None) -> FloatArray:
    """Return ``value`` as a new float array after checking type, shape and values.

    Args:
        value: Array-like of real numbers (not bools, strings or ``None``).
        name: Parameter name used in the message.
        unit: Unit used in the message.
        shape: Required shape (``None``: any).

    Raises:
        FEMInputError: On non-numeric entries, a ragged or wrong shape, or any entry
            that is NaN/inf or larger than :data:`MAX_MAGNITUDE` in magnitude (the
            first bad entry and its index are named).
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise FEMInputError(f"{name} must be an array of numbers ({unit}), got {describe(value)}.") from None
    if raw.dtype.kind not in "iuf":
        raise FEMInputError(
            f"{name} must be an array of real numbers ({unit}); got {describe(value)} "
            f"(array kind {raw.dtype.kind!r}: no bools, strings or missing entries)."
        )
    arr = np.array(raw, dtype=np.float64)
    if shape is not None and arr.shape != shape:
        raise FEMInputError(f"{name} must have shape {shape} ({unit}), got shape {arr.shape}: {describe(value)}.")
    bad = ~(np.abs(arr) <= MAX_MAGNITUDE)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise FEMInputError(
            f"{name} must contain only finite numbers ({unit}) of magnitude at most {MAX_MAGNITUDE:g}; "
            f"entry {idx} is {float(arr[idx])!r}. Remove NaN/inf or out-of-range values."
        )
    return arr


def unit_vector(value: Any, name: str) -> FloatArray:
    """Return ``value`` normalised to unit length (3-vector, world axes).

    Raises:
        FEMInputError: If not a finite 3-vector or its length is ~0.
    """
    v = finite_array(value, name, "dimensionless direction, world axes", (3,))
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise FEMInputError(f"{name} must be a non-zero 3-vector, got {value!r} (length {n:g}).")
    if abs(n - 1.0) <= 4 * np.finfo(float).eps:
        return v  # already unit: keep the bits (exact model round trips)
    return v / n


def relative_tolerance(value: Any, name: str) -> float:
    """Return ``value`` if it is a number in (0, 1) (a relative threshold).

    Raises:
        FEMInputError: Otherwise (e.g. NaN, which would silently disable a check).
    """
    allowed = "a finite number in (0, 1)"
    v = _real(value, name, allowed)
    if not 0.0 < v < 1.0:
        raise FEMInputError(f"{name} must be {allowed}, got {value!r}.")
    return v


def integer(value: Any, name: str, *, minimum: int = 0, maximum: int | None = None) -> int:
    """Return ``value`` as int if it is an integer (not bool) in [minimum, maximum].

    Raises:
        FEMInputError: If ``value`` is not an integer in that range.
    """
    allowed = f"an integer >= {minimum}" if maximum is None else f"an integer in {minimum}..{maximum}"
    if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
        raise FEMInputError(f"{name} must be {allowed}, got {describe(value)}.")
    v = int(value)
    if v < minimum or (maximum is not None and v > maximum):
        raise FEMInputError(f"{name} must be {allowed}, got {v!r}.")
    return v


def boolean(value: Any, name: str) -> bool:
    """Return ``value`` if it is a bool (``True``/``False``; NumPy bools accepted).

    Raises:
        FEMInputError: For anything else (e.g. ``"yes"``, ``1``, ``None``).
    """
    if not isinstance(value, (bool, np.bool_)):
        raise FEMInputError(f"{name} must be True or False, got {describe(value)}.")
    return bool(value)


def text(value: Any, name: str) -> str:
    """Return ``value`` if it is a string (labels, names).

    Raises:
        FEMInputError: For anything else.
    """
    if not isinstance(value, str):
        raise FEMInputError(f"{name} must be a string, got {describe(value)}.")
    return value


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of the strings ``options``.

    Raises:
        FEMInputError: Naming the value and listing the options.
    """
    if not isinstance(value, str) or value not in options:
        raise FEMInputError(f"{name} must be one of {options}, got {value!r}.")
    return value
