"""What the lifespan starts and stops: database, viewer, executor (in that order)."""

from __future__ import annotations

import logging

from sqlalchemy import inspect

from app.db import Database
from app.executors.base import Executor, FrameSink, NoExecutor
from app.landscape_service import LandscapeService
from app.results_source import DatabaseResultsSource
from app.retention import Retention
from app.services import Services
from app.settings import Settings
from app.viewer.server import Viewer
from app.warmup import PlannerWarmup

log = logging.getLogger("beamsense")


class NotMigrated(RuntimeError):
    pass


def open_database(settings: Settings) -> Database:
    db = Database.connect(settings.database_url)
    if not inspect(db.engine).has_table("jobs"):
        db.dispose()
        raise NotMigrated(
            f"{settings.database_url} has no beamsense tables: run `python -m app.serve` "
            "(which migrates first) or `alembic upgrade head`"
        )
    return db


def api_base_url(settings: Settings) -> str | None:
    """The API's URL as a browser on this machine reaches it; None when bound to every
    interface (the host a browser would use is not known here)."""
    if settings.host in ("0.0.0.0", "::", ""):
        return None
    host = f"[{settings.host}]" if ":" in settings.host else settings.host
    return f"http://{host}:{settings.port}"


def start_viewer(settings: Settings, db: Database) -> Viewer | None:
    """The viser viewer on its own port, or None if disabled or its port cannot be bound."""
    if not settings.viewer_enabled:
        return None
    viewer = Viewer(
        host=settings.host,
        port=settings.viewer_port,
        source=DatabaseResultsSource(db),
        api_url=api_base_url(settings),
    )
    try:
        viewer.start()
    except OSError as err:  # e.g. the port is taken: the API and the queue still work
        log.error(
            "viewer could not start on port %s (%s); continuing without it",
            settings.viewer_port,
            err,
        )
        return None
    return viewer


def make_executor(settings: Settings, db: Database, frame_sink: FrameSink | None) -> Executor:
    if settings.executor == "dask":
        from app.executors.dask_executor import DaskExecutor

        return DaskExecutor(db, settings, frame_sink=frame_sink)
    if settings.workers == 0:
        return NoExecutor()
    from app.executors.local import LocalExecutor

    return LocalExecutor(
        db,
        settings.database_url,
        workers=settings.workers,
        lease_s=settings.lease_s,
        heartbeat_s=settings.heartbeat_s,
        poll_s=settings.poll_s,
        frame_sink=frame_sink,
        nice=settings.worker_nice,
    )


def start_services(settings: Settings) -> Services:
    db = open_database(settings)
    viewer = None
    warmup = PlannerWarmup()
    try:
        if settings.warm_planner_cache:  # first: it promises its files before workers start
            warmup.start(nice=settings.worker_nice)
        viewer = start_viewer(settings, db)
        sink = viewer.publish_frame if viewer is not None else None
        executor = make_executor(settings, db, sink)
        executor.start()
        retention = None
        if settings.retention_days is not None:
            retention = Retention(db, days=settings.retention_days)
            retention.start()
    except BaseException:
        warmup.stop()
        if viewer is not None:
            viewer.stop()
        db.dispose()
        raise
    return Services(
        settings=settings,
        db=db,
        executor=executor,
        viewer=viewer,
        landscape=LandscapeService(),
        warmup=warmup,
        retention=retention,
    )


def stop_services(services: Services) -> None:
    services.warmup.stop()
    if services.retention is not None:
        services.retention.stop()
    try:
        services.executor.stop()
    finally:
        try:
            if services.viewer is not None:
                services.viewer.stop()
        finally:
            services.db.dispose()
