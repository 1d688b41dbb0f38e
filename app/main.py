"""The FastAPI app factory. Nothing is created at import time: the lifespan builds the services."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from anyio import to_thread
from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles
from starlette.routing import Match, Mount
from starlette.types import Scope

from app.api.router import api_router, site_router
from app.docs import describe_server, install_offline_docs
from app.errors import BodySizeLimit, install_error_handlers
from app.lifecycle import start_services, stop_services
from app.migrate import REPO_ROOT
from app.request_guard import RequestGuard
from app.settings import Settings
from app.sweep_guard import SweepBodyGuard
from sim.versions import package_version

FRONTEND_DIR = REPO_ROOT / "frontend_static"


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    # Start and stop in a thread: worker processes and the viser server are sync code.
    services = await to_thread.run_sync(start_services, app.state.settings)
    app.state.services = services
    try:
        yield
    finally:
        await to_thread.run_sync(stop_services, services)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    app = FastAPI(
        title="beamsense",
        version=package_version("beamsense"),
        summary="Simulated beam traversal with environmental force sensing",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
    )
    app.state.settings = settings
    install_error_handlers(app)
    # Inside the size limit: a sweep's body is counted once it is known to fit (app.sweep_guard).
    app.add_middleware(SweepBodyGuard, max_runs=settings.max_sweep_runs)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Idempotency-Key", "If-None-Match"],
            expose_headers=["ETag", "Location", "Idempotent-Replayed"],
        )
    # Outermost: a request from a foreign Host or Origin is refused before anything else runs.
    app.add_middleware(
        RequestGuard, allowed_hosts=settings.trusted_hosts, origins=settings.cors_origins
    )
    app.include_router(api_router)
    app.include_router(site_router)
    install_offline_docs(app)
    describe_server(
        app, token_required=settings.api_token is not None, max_sweep_runs=settings.max_sweep_runs
    )
    # The page at /, mounted last so that the API routes win.
    site = StaticFiles(directory=FRONTEND_DIR, html=True, check_dir=False)
    app.router.routes.append(SiteMount("/", app=site, name="site"))
    return app


class SiteMount(Mount):
    """The web page's files at ``/``, but never under ``/api/``: a method a route does not
    take (``OPTIONS /api/runs``) is the router's 405 with that route's ``Allow``, not the static
    files' ``Allow: GET, HEAD``."""

    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        if scope["type"] == "http" and scope["path"].startswith("/api/"):
            return Match.NONE, {}
        return super().matches(scope)
