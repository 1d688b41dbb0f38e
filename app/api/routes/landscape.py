"""GET /api/landscape: critical stiffness and a drawable summary of the PE landscape (eq 6)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query

from app.api.deps import ServicesDep
from app.schemas.common import ERROR_RESPONSES
from sim.config import BOUNDS

router = APIRouter(tags=["landscape"], responses=ERROR_RESPONSES)
K_LOW, K_HIGH = BOUNDS["beams.k1"]
K_DOC = f"beam stiffness, N m/rad, in [{K_LOW}, {K_HIGH}]"


@router.get("/landscape")
def landscape(
    services: ServicesDep,
    k1: Annotated[float, Query(ge=K_LOW, le=K_HIGH, allow_inf_nan=False, description=K_DOC)] = 0.2,
    k2: Annotated[float, Query(ge=K_LOW, le=K_HIGH, allow_inf_nan=False, description=K_DOC)] = 0.2,
    max_points: Annotated[int, Query(ge=1, le=20_000)] = 4000,
    slice_x: Annotated[float, Query(ge=-0.12, le=0.12, allow_inf_nan=False)] = 0.0,
) -> dict[str, Any]:
    """Low-energy states (X, alpha, beta) with their energy, an (alpha, beta) slice at ``slice_x``
    and the critical stiffness (closed form and, when available, the landscape crossing)."""
    service = services.landscape
    summary = service.summary(k1=k1, k2=k2, max_points=max_points, slice_x=slice_x)
    return {"k1": k1, "k2": k2, "critical_stiffness": service.critical_stiffness(), **summary}
