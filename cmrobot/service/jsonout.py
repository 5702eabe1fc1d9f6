"""JSON output of the service: numpy values made plain, non-finite numbers as ``null``."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

__all__ = ["encode_json", "plain"]


def plain(value):
    """``value`` with numpy arrays / scalars as lists / numbers, dataclasses as dicts and
    NaN or infinite floats as None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(key): plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(item) for item in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return value


def encode_json(content) -> bytes:
    """Compact UTF-8 JSON of ``content``; the plain fast path first, :func:`plain` when the
    document holds numpy values or non-finite numbers."""
    try:
        return json.dumps(content, allow_nan=False, separators=(",", ":")).encode("utf-8")
    except (TypeError, ValueError):
        return json.dumps(plain(content), allow_nan=False, separators=(",", ":")).encode("utf-8")
