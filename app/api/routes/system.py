"""/api/health and /api/version."""

from __future__ import annotations

import functools
from typing import Any

from fastapi import APIRouter
from sqlalchemy import text

from app.api.deps import ServicesDep, SessionDep
from app.jobqueue import count_by_status
from app.schemas.common import ERROR_RESPONSES
from sim.result import SCHEMA_VERSION
from sim.versions import package_version, source_revision

router = APIRouter(tags=["system"], responses=ERROR_RESPONSES)


@functools.cache
def software_versions() -> dict[str, Any]:
    """Looked up once: installed versions do not change while the process runs."""
    return {
        "beamsense": package_version("beamsense"),
        "source": source_revision(),
        "api": "1",
        "result_schema_version": SCHEMA_VERSION,
        "mujoco": package_version("mujoco"),
        "fastapi": package_version("fastapi"),
        "sqlalchemy": package_version("sqlalchemy"),
    }


@router.get("/health")
def health(session: SessionDep, services: ServicesDep) -> dict[str, Any]:
    """Database reachable, queue depth by status, executor and worker processes (with pids),
    and whether the planner cache is warm (``app.warmup``)."""
    session.execute(text("SELECT 1"))
    viewer = services.viewer
    return {
        "status": "ok",
        "database": services.db.engine.url.render_as_string(hide_password=True),
        "queue": count_by_status(session),
        "executor": services.executor.describe(),
        "viewer": None if viewer is None else viewer.url,
        "warm": services.warmup.warm,
        "planner_cache": services.warmup.describe(),
    }


@router.get("/version")
def version() -> dict[str, Any]:
    """Software versions of this server and the result schema version it writes."""
    return software_versions()
