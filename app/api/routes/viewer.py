"""GET /viewer?run=ID: redirect to the 3D viewer (its own port) showing that run;
``?run=A&run=B`` opens A with B compared beside it."""

from __future__ import annotations

from typing import Annotated
from urllib.parse import urlencode, urlsplit, urlunsplit

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import RedirectResponse

from app.api.deps import ServicesDep
from app.schemas.common import ERROR_RESPONSES, ErrorBody

router = APIRouter(tags=["viewer"], responses=ERROR_RESPONSES)


@router.get(
    "/viewer",
    response_class=RedirectResponse,
    status_code=307,
    responses={503: {"model": ErrorBody, "description": "The viewer is not running"}},
)
def open_viewer(
    services: ServicesDep,
    request: Request,
    run: Annotated[list[str] | None, Query(max_length=64)] = None,
) -> RedirectResponse:
    """307 to the viewer's URL with ``?run=ID`` appended (every ``run`` given, in order)."""
    viewer = services.viewer
    if viewer is None:
        raise HTTPException(503, "the 3D viewer is not running (BEAMSENSE_VIEWER_ENABLED=false?)")
    url = viewer.url
    parts = urlsplit(url)
    if parts.hostname in ("0.0.0.0", "::") and request.url.hostname:
        # Bound to every interface: send the browser to the host it reached the API on.
        url = urlunsplit(parts._replace(netloc=f"{request.url.hostname}:{parts.port}"))
    if run:
        url += ("&" if "?" in url else "?") + urlencode([("run", r) for r in run[:8]])
    return RedirectResponse(url, status_code=307)
