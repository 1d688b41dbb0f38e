"""Every error is a JSON body ``{"detail": [{"field": ..., "message": ...}]}`` with a 4xx status.

Pydantic's messages are rewritten for people: the field is a dotted path (``beams.k1``,
``configs[3].beams.k1``) and the message names the bound and its unit (from sim.config.UNITS).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Awaitable, Callable, Sequence
from typing import Any, TypeVar

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.schemas.run_config import InvalidField, unit_for

log = logging.getLogger(__name__)
E = TypeVar("E", bound=Exception)


def field_path(loc: Sequence[Any]) -> str | None:
    parts = list(loc)
    if parts and parts[0] in ("body", "query", "path", "header"):
        kind = parts.pop(0)
        if not parts:
            return None if kind == "body" else kind
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif "[" in str(part) or "function-" in str(part):  # pydantic union tags
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or None


def _show(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return repr(value)
    text = json.dumps(value, default=repr) if not isinstance(value, float) else repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _message(err: dict[str, Any], field: str | None) -> str:
    kind = err.get("type", "")
    ctx = err.get("ctx") or {}
    got = _show(err.get("input"))
    unit = unit_for(field or "")
    unit = f" {unit}" if unit else ""
    if kind in ("less_than_equal", "less_than", "greater_than_equal", "greater_than"):
        op, key = {
            "less_than_equal": ("<=", "le"),
            "less_than": ("<", "lt"),
            "greater_than_equal": (">=", "ge"),
            "greater_than": (">", "gt"),
        }[kind]
        return f"must be {op} {ctx[key]}{unit}, got {got}"
    if kind == "finite_number":
        return f"must be a finite number, got {got} (NaN and Infinity are rejected)"
    if kind == "extra_forbidden":
        return "unknown field (not part of this schema; see /docs)"
    if kind == "missing":
        return "required field is missing"
    if kind in ("model_attributes_type", "model_type"):
        return f"expected a JSON object, got {got}"
    if kind in ("literal_error", "enum"):
        return f"must be one of {ctx.get('expected')}, got {got}"
    if kind in ("float_type", "int_type", "bool_type", "string_type", "dict_type", "list_type"):
        expected = kind.split("_")[0]
        names = {"float": "a number", "int": "an integer", "bool": "true or false"}
        names |= {"string": "a string", "dict": "an object", "list": "an array"}
        return f"expected {names[expected]}, got {got}"
    if kind in ("too_long", "too_short"):
        return f"{err.get('msg', 'wrong length')}, got {ctx.get('actual_length')}"
    if kind == "value_error":
        return str(ctx.get("error", err.get("msg")))
    return f"{err.get('msg', 'invalid value')}, got {got}"


def humane_errors(errors: Sequence[Any]) -> list[dict[str, Any]]:
    out = []
    for err in errors:
        if err.get("type") == "json_invalid":  # loc is ("body", character offset)
            loc = err.get("loc", ())
            where = f" at character {loc[-1]}" if loc and isinstance(loc[-1], int) else ""
            error = (err.get("ctx") or {}).get("error", err.get("msg"))
            out.append(
                {"field": None, "message": f"request body is not valid JSON{where}: {error}"}
            )
            continue
        field = field_path(err.get("loc", ()))
        out.append({"field": field, "message": _message(err, field)})
    return out


def error_body(message: str, field: str | None = None) -> dict[str, Any]:
    return {"detail": [{"field": field, "message": message}]}


async def _on_validation(_request: Request, exc: RequestValidationError) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": humane_errors(exc.errors())})


async def _on_invalid_field(_request: Request, exc: InvalidField) -> JSONResponse:
    return JSONResponse(status_code=422, content=error_body(exc.message, exc.field))


async def _on_http(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
    return JSONResponse(
        status_code=exc.status_code, content=error_body(str(exc.detail)), headers=exc.headers
    )


async def _on_integrity(_request: Request, _exc: IntegrityError) -> JSONResponse:
    # Only reachable on databases without BEGIN IMMEDIATE serialisation: two requests raced
    # (e.g. one Idempotency-Key); the loser is told to retry and will then see the winner's job.
    return JSONResponse(
        status_code=409, content=error_body("a concurrent request conflicted with this one; retry")
    )


async def _on_unexpected(_request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error", exc_info=exc)
    return JSONResponse(status_code=500, content=error_body("internal error; see the server log"))


def _handle(
    app: FastAPI, exc_class: type[E], handler: Callable[[Request, E], Awaitable[JSONResponse]]
) -> None:
    """Register ``handler`` for ``exc_class`` (their pairing is checked here)."""
    # Starlette types every handler as taking any Exception, not the class it is registered for.
    app.add_exception_handler(exc_class, handler)  # type: ignore[arg-type]


def install_error_handlers(app: FastAPI) -> None:
    _handle(app, RequestValidationError, _on_validation)
    _handle(app, InvalidField, _on_invalid_field)
    _handle(app, StarletteHTTPException, _on_http)
    _handle(app, IntegrityError, _on_integrity)
    _handle(app, Exception, _on_unexpected)


class BodySizeLimit:
    """Reject request bodies over ``max_bytes`` with 413, by Content-Length or while streaming."""

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._reject(send)
            return
        seen = 0

        async def limited_receive() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    # Raised inside the route's body read; FastAPI passes HTTPException through.
                    raise StarletteHTTPException(413, self._too_large())
            return message

        await self.app(scope, limited_receive, send)

    def _too_large(self) -> str:
        return f"request body too large: the limit is {self.max_bytes} bytes"

    async def _reject(self, send: Send) -> None:
        await send_error(send, 413, self._too_large(), close=True)


async def send_error(
    send: Send, status: int, message: str, field: str | None = None, *, close: bool = False
) -> None:
    """The API's error shape sent straight from ASGI middleware, before any route runs."""
    body = json.dumps(error_body(message, field)).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if close:
        headers.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
