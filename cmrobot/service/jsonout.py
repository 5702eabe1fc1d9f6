"""JSON of the service: answers encoded with numpy values made plain and non-finite numbers as
``null``; request bodies decoded by pydantic-core (:class:`JSONRoute`)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pydantic_core
from fastapi.routing import APIRoute
from starlette.requests import Request

__all__ = ["JSONRoute", "decode_json", "encode_json", "plain"]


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
    """Compact UTF-8 JSON of ``content`` (pydantic-core's serialiser: about six times faster than
    the standard library's on the batch answers' 60 000 floats), NaN and infinite floats as
    ``null``, numpy arrays and scalars as lists and numbers (:func:`plain`). Every float is written
    in the shortest form that reads back to the same bits, as the standard library writes it."""
    return pydantic_core.to_json(content, inf_nan_mode="null", fallback=_numpy_plain)


def _numpy_plain(value):
    """The plain value of a numpy array or scalar (the serialiser's fallback for types it does not know)."""
    if isinstance(value, (np.ndarray, np.generic)):
        return plain(value)
    raise TypeError(f"{type(value).__name__} {value!r} is not JSON serialisable")


def decode_json(body: bytes):
    """The value of a JSON request body: pydantic-core's parser (the 870 kB body of a 10 000-pose
    batch in 3 ms of CPU instead of the standard library's 17 ms; every number read to the same
    bits), the standard library's where pydantic-core refuses the text (its error, or what it
    reads that pydantic-core does not: another encoding than UTF-8, lone surrogates).

    Raises:
        json.JSONDecodeError: the body is not JSON (the standard library's message).
    """
    try:
        return pydantic_core.from_json(body)
    except ValueError:
        return json.loads(body)


class _Request(Request):
    """A request whose JSON body is read by :func:`decode_json`."""

    async def json(self):
        if not hasattr(self, "_json"):
            self._json = decode_json(await self.body())
        return self._json


class JSONRoute(APIRoute):
    """An API route whose request bodies are decoded by :func:`decode_json` (FastAPI's custom
    route class: the handler is given a :class:`_Request` over the same ASGI scope and stream)."""

    def get_route_handler(self):
        handler = super().get_route_handler()

        async def route_handler(request: Request):
            return await handler(_Request(request.scope, request.receive))

        return route_handler
