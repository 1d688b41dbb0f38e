"""What the lifespan builds and the routes use: settings, database, executor, viewer, landscape."""

from __future__ import annotations

from dataclasses import dataclass

from app.db import Database
from app.executors.base import Executor
from app.landscape_service import LandscapeService
from app.retention import Retention
from app.settings import Settings
from app.viewer.server import Viewer
from app.warmup import PlannerWarmup


@dataclass(frozen=True)
class Services:
    settings: Settings
    db: Database
    executor: Executor
    viewer: Viewer | None  # None when disabled or when its port could not be bound
    landscape: LandscapeService
    warmup: PlannerWarmup
    retention: Retention | None = None  # with BEAMSENSE_RETENTION_DAYS
