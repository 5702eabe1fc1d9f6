"""Small input-validation helpers shared by the :mod:`fem` modules (private)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import FEMInputError


def positive(value: Any, name: str, unit: str, hint: str = "") -> float:
    """Return ``value`` as float if it is finite and > 0, else raise.

    Args:
        value: The value to check.
        name: Parameter name used in the message.
        unit: Unit of the value used in the message (e.g. ``"Pa"``).
        hint: Optional extra advice appended to the message.

    Raises:
        FEMInputError: If ``value`` is not a finite number > 0.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FEMInputError(
            f"{name} must be a finite number > 0 {unit}, got {value!r}. {hint}".rstrip()
        ) from None
    if not math.isfinite(v) or v <= 0.0:
        raise FEMInputError(
            f"{name} must be a finite number > 0 {unit}, got {value!r}. {hint}".rstrip()
        )
    return v


def non_negative(value: Any, name: str, unit: str, hint: str = "") -> float:
    """Return ``value`` as float if it is finite and >= 0, else raise.

    Raises:
        FEMInputError: If ``value`` is not a finite number >= 0.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FEMInputError(
            f"{name} must be a finite number >= 0 {unit}, got {value!r}. {hint}".rstrip()
        ) from None
    if not math.isfinite(v) or v < 0.0:
        raise FEMInputError(
            f"{name} must be a finite number >= 0 {unit}, got {value!r}. {hint}".rstrip()
        )
    return v


def finite(value: Any, name: str, unit: str) -> float:
    """Return ``value`` as float if it is finite, else raise FEMInputError."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FEMInputError(f"{name} must be a finite number ({unit}), got {value!r}.") from None
    if not math.isfinite(v):
        raise FEMInputError(f"{name} must be a finite number ({unit}), got {value!r}.")
    return v


def finite_array(value: Any, name: str, unit: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float array after checking shape and finiteness.

    Args:
        value: Array-like input.
        name: Parameter name used in the message.
        unit: Unit used in the message.
        shape: Required shape (``None``: any).

    Raises:
        FEMInputError: On wrong shape or any NaN/inf entry (the first bad
            entry and its index are named).
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise FEMInputError(f"{name} must be numeric ({unit}), got {value!r}.") from None
    if shape is not None and arr.shape != shape:
        raise FEMInputError(f"{name} must have shape {shape} ({unit}), got shape {arr.shape}: {value!r}.")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise FEMInputError(
            f"{name} must contain only finite numbers ({unit}); entry {idx} is {arr[idx]!r}. "
            "Remove NaN/inf values."
        )
    return arr


def unit_vector(value: Any, name: str) -> np.ndarray:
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
