"""Every router, collected in one place (the API: docs/api.md)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.routes import landscape, runs, sweeps, system, viewer

api_router = APIRouter(prefix="/api")
api_router.include_router(runs.router)
api_router.include_router(sweeps.router)
api_router.include_router(landscape.router)
api_router.include_router(system.router)

site_router = APIRouter()
site_router.include_router(viewer.router)
