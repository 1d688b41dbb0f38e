"""What the lifespan builds and the routes use: settings, database, executor, viewer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.db import Database
from app.executors.base import Executor
from app.landscape_service import LandscapeService
from app.settings import Settings


@dataclass(frozen=True)
class Services:
    settings: Settings
    db: Database
    executor: Executor
    viewer: Any | None  # app.viewer.Viewer when the viewer is enabled and available
    landscape: LandscapeService | None = None
