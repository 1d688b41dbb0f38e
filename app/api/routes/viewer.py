"""GET /viewer?run=ID: redirect to the 3D viewer (its own port) showing that run."""

from __future__ import annotations

from typing import Annotated
from urllib.parse import urlencode

from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import RedirectResponse

from app.api.deps import ServicesDep

router = APIRouter(tags=["viewer"])


@router.get("/viewer", response_class=RedirectResponse, status_code=307)
def open_viewer(
    services: ServicesDep, run: Annotated[str | None, Query(max_length=64)] = None
) -> RedirectResponse:
    viewer = services.viewer
    if viewer is None:
        raise HTTPException(503, "the 3D viewer is not running (BEAMSENSE_VIEWER_ENABLED=false?)")
    url = str(viewer.url)
    if run:
        url += ("&" if "?" in url else "?") + urlencode({"run": run})
    return RedirectResponse(url, status_code=307)
