"""URLs of resources, in one place."""

from __future__ import annotations

from app.schemas.runs import Links
from app.schemas.sweeps import SweepLinks


def run_links(run_id: str) -> Links:
    base = f"/api/runs/{run_id}"
    return Links(
        self=base, result=f"{base}/result", cancel=f"{base}/cancel", viewer=f"/viewer?run={run_id}"
    )


def sweep_links(sweep_id: str) -> SweepLinks:
    base = f"/api/sweeps/{sweep_id}"
    return SweepLinks(
        self=base,
        csv=f"{base}?format=csv",
        plot=f"{base}/plot.png",
        runs=f"/api/runs?sweep_id={sweep_id}",
        cancel=f"{base}/cancel",
    )
