"""URLs of resources, in one place."""

from __future__ import annotations

from fastapi import Request

from app.schemas.common import PageLinks
from app.schemas.runs import Links
from app.schemas.sweeps import SweepLinks


def run_links(run_id: str) -> Links:
    base = f"/api/runs/{run_id}"
    return Links(
        self=base,
        result=f"{base}/result",
        cancel=f"{base}/cancel",
        viewer=f"/viewer?run={run_id}",
        csv=f"{base}/series.csv",
        npz=f"{base}/series.npz",
        mjcf=f"{base}/mjcf.zip",
    )


def page_links(request: Request, *, count: int, limit: int, offset: int) -> PageLinks:
    """The next and previous pages of a listing, as paths relative to the server (built from the
    request's path and query, never its Host header)."""

    def at(new_offset: int) -> str:
        url = request.url.include_query_params(offset=new_offset, limit=limit)
        return f"{url.path}?{url.query}"

    return PageLinks(
        next=at(offset + limit) if offset + limit < count else None,
        prev=at(max(0, offset - limit)) if offset > 0 else None,
    )


def sweep_links(sweep_id: str) -> SweepLinks:
    base = f"/api/sweeps/{sweep_id}"
    return SweepLinks(
        self=base,
        progress=f"{base}/progress",
        csv=f"{base}?format=csv",
        plot=f"{base}/plot.png",
        runs=f"/api/runs?sweep_id={sweep_id}",
        cancel=f"{base}/cancel",
    )
