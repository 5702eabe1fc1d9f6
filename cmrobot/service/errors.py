"""Errors as JSON: every failure answers ``{"error": {"status", "type", "message", ...}}``.

* a body that fails validation: 422, with one entry per problem naming the ``field``, the
  ``value`` found and what is ``allowed``; a body that is not JSON: 422, with the line,
  column and a short excerpt of the text around the parse error;
* the project's own errors (:class:`cmrobot.errors.CMRobotError`: a pose outside the
  workspace with its limits, loops that cannot close with the solver's text, bad
  parameters or input): 422 with their message;
* a body larger than the limit: 413; a full job queue: 429; a computation over the
  per-request time limit: 503; unknown paths and job ids: 404;
* anything else: 500 with a generic message. No response ever carries a traceback (it
  goes to the server log).
"""

from __future__ import annotations

import json
import logging
import math

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response

from cmrobot.errors import CMRobotError
from cmrobot.service.jobs import JobQueueFull
from cmrobot.service.jsonout import encode_json, plain

__all__ = ["BodySizeLimit", "TimeLimitExceeded", "error_response", "install_error_handlers"]

_LOG = logging.getLogger("cmrobot.service")
#: Longest JSON text of a value quoted back in a validation error [characters].
_MAX_QUOTE = 200
#: Longest excerpt of a malformed JSON body quoted back around its parse error [characters].
MAX_EXCERPT = 80


class TimeLimitExceeded(Exception):
    """A computation ran over the per-request time limit."""


def error_response(status: int, kind: str, message: str, *, errors: list | None = None, headers: dict | None = None) -> Response:
    """The JSON error document with HTTP status ``status``."""
    body = {"status": status, "type": kind, "message": message}
    if errors is not None:
        body["errors"] = errors
    return Response(encode_json({"error": body}), status_code=status, media_type="application/json", headers=headers)


def _quote(value):
    """The offending value, JSON-ready and short (NaN and infinities as text)."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (bytes, bytearray)):
        value = value.decode("utf-8", "replace")
    try:
        text = json.dumps(plain(value), allow_nan=False)
    except (TypeError, ValueError):
        text = json.dumps(repr(value))
    if len(text) <= _MAX_QUOTE:
        return json.loads(text)
    if isinstance(value, (dict, list, tuple)):
        return f"{type(value).__name__} of {len(value)} items"
    return text[: _MAX_QUOTE - 3] + "..."


def json_excerpt(text: str, position: int, width: int = MAX_EXCERPT) -> str:
    """At most ``width`` characters of ``text`` around index ``position`` (line breaks and
    tabs shown as spaces; "..." where the text was cut)."""
    text = text.translate({ord("\n"): " ", ord("\r"): " ", ord("\t"): " "})
    if len(text) <= width:
        return text
    inner = width - 6  # room for "..." at both ends
    start = min(max(0, position - inner // 2), len(text) - inner)
    end = start + inner
    return ("..." if start > 0 else "") + text[start:end] + ("..." if end < len(text) else "")


def _malformed_json_entry(error: dict, body) -> dict:
    """The entry of a body that is not JSON: where the parser stopped and the text there."""
    reason = error.get("ctx", {}).get("error", "malformed JSON")
    loc = error.get("loc", ())
    position = loc[1] if len(loc) > 1 and isinstance(loc[1], int) else None
    if not isinstance(body, str) or position is None:  # (FastAPI hands the text and the index; be safe)
        return {"field": "body", "value": None, "allowed": f"a JSON object ({reason})"}
    line = body.count("\n", 0, position) + 1
    column = position - (body.rfind("\n", 0, position) + 1) + 1
    return {"field": "body", "value": json_excerpt(body, position), "allowed": f"a JSON object ({reason})",
            "line": line, "column": column}


def _validation_entry(error: dict) -> dict:
    loc = [str(part) for part in error.get("loc", ())]
    if loc and loc[0] == "body":
        loc = loc[1:]
    field = ".".join(loc) or "body"
    allowed = error.get("msg", "invalid")
    if error.get("type") == "missing":
        allowed = "this field is required"
    return {"field": field, "value": _quote(error.get("input")), "allowed": allowed}


async def _validation_error(request: Request, exc: RequestValidationError) -> Response:
    errors = exc.errors()
    if len(errors) == 1 and errors[0].get("type") == "json_invalid":
        entry = _malformed_json_entry(errors[0], exc.body)
        where = f" at line {entry['line']}, column {entry['column']}, near: {entry['value']}" if "line" in entry else ""
        message = f"the body is not valid JSON: {entry['allowed'][len('a JSON object ('):-1]}{where}"
        return error_response(422, "validation", message, errors=[entry])
    entries = [_validation_entry(e) for e in errors]
    message = "; ".join(f"{e['field']}: {e['allowed']} (got {json.dumps(e['value'])})" for e in entries[:5])
    if len(entries) > 5:
        message += f"; and {len(entries) - 5} more"
    return error_response(422, "validation", message, errors=entries)


async def _project_error(request: Request, exc: CMRobotError) -> Response:
    if isinstance(exc, JobQueueFull):
        return error_response(429, "JobQueueFull", str(exc), headers={"Retry-After": "5"})
    return error_response(422, type(exc).__name__, str(exc))


async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
    detail = exc.detail if isinstance(exc.detail, str) else "error"
    if exc.status_code == 400 and detail == "There was an error parsing the body":  # FastAPI's words for it
        detail = "the body could not be read: send a JSON object as UTF-8 text (content-type: application/json)"
    return error_response(exc.status_code, "http", detail, headers=getattr(exc, "headers", None))


async def _time_limit(request: Request, exc: TimeLimitExceeded) -> Response:
    return error_response(503, "TimeLimitExceeded", str(exc), headers={"Retry-After": "5"})


async def _unexpected(request: Request, exc: Exception) -> Response:
    _LOG.error("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return error_response(500, "internal", "internal error while answering the request (details are in the server log)")


def install_error_handlers(app: FastAPI) -> None:
    """Answer every error of ``app`` with the JSON error document."""
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(CMRobotError, _project_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(TimeLimitExceeded, _time_limit)
    app.add_exception_handler(Exception, _unexpected)


class _BodyTooLarge(StarletteHTTPException):
    """Raised while the body streams in; an HTTP exception, so that FastAPI's body reader
    passes it on to :func:`_http_error` (413) instead of calling it a parse error."""

    def __init__(self, max_bytes: int) -> None:
        super().__init__(413, detail=_too_large_message(max_bytes))


def _too_large_message(max_bytes: int) -> str:
    return f"request body larger than {max_bytes} bytes, the limit of this server"


class BodySizeLimit:
    """ASGI middleware: request bodies over ``max_bytes`` get 413 (by their Content-Length
    before anything is read, or while a body without one streams in)."""

    def __init__(self, app, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            # (a malformed Content-Length never gets here: the HTTP server refuses it)
            if name == b"content-length" and value.strip().isdigit() and int(value) > self.max_bytes:
                await self._too_large(scope, receive, send)
                return
        received = 0

        async def limited_receive():
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise _BodyTooLarge(self.max_bytes)
            return message

        await self.app(scope, limited_receive, send)

    async def _too_large(self, scope, receive, send) -> None:
        await error_response(413, "http", _too_large_message(self.max_bytes))(scope, receive, send)
