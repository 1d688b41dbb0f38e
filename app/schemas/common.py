"""Shapes shared by every resource: errors, links, timestamps."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, overload

from pydantic import BaseModel


class ErrorItem(BaseModel):
    field: str | None
    message: str


class ErrorBody(BaseModel):
    detail: list[ErrorItem]


class PageLinks(BaseModel):
    """A listing's neighbouring pages, as paths on this server (null at either end)."""

    next: str | None
    prev: str | None


@overload
def iso(ts: float) -> datetime: ...
@overload
def iso(ts: None) -> None: ...
@overload
def iso(ts: float | None) -> datetime | None: ...
def iso(ts: float | None) -> datetime | None:
    """A stored Unix time as a UTC datetime (None stays None)."""
    return None if ts is None else datetime.fromtimestamp(ts, UTC)


ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorBody, "description": "Host is not a name of this server"},
    401: {"model": ErrorBody, "description": "Missing or wrong bearer token"},
    403: {"model": ErrorBody, "description": "A write from a foreign Origin"},
    404: {"model": ErrorBody, "description": "No such resource"},
    409: {"model": ErrorBody, "description": "Not possible in the current state"},
    413: {"model": ErrorBody, "description": "Request body over the size limit"},
    422: {"model": ErrorBody, "description": "Invalid field (names the field and the bound)"},
}
