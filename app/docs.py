"""Swagger UI and ReDoc served from local assets (the fastapi-offline package), no CDN."""

from __future__ import annotations

from importlib.resources import files
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

ASSETS_URL = "/docs-assets"


def install_offline_docs(app: FastAPI) -> None:
    assets = files("fastapi_offline") / "static"
    app.mount(ASSETS_URL, StaticFiles(directory=str(assets)), name="docs-assets")
    openapi_url = str(app.openapi_url)
    redirect_url = "/docs/oauth2-redirect"

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=f"{app.title} - API",
            oauth2_redirect_url=redirect_url,
            swagger_js_url=f"{ASSETS_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{ASSETS_URL}/swagger-ui.css",
            swagger_favicon_url=f"{ASSETS_URL}/favicon.png",
        )

    @app.get(redirect_url, include_in_schema=False)
    def swagger_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url=openapi_url,
            title=f"{app.title} - ReDoc",
            redoc_js_url=f"{ASSETS_URL}/redoc.standalone.js",
            redoc_favicon_url=f"{ASSETS_URL}/favicon.png",
            with_google_fonts=False,
        )


def describe_server(app: FastAPI, *, token_required: bool, max_sweep_runs: int) -> None:
    """The OpenAPI document says what this server does, not what the code allows at most:

    - with a token configured, writes declare the bearer scheme (the Authorize button); without
      one they take no credentials, so the document declares none, rather than a requirement
      the server does not enforce;
    - a sweep's ``configs`` and each grid list carry this server's cap
      (``BEAMSENSE_MAX_SWEEP_RUNS``) as ``maxItems``, the cap it enforces before validation.
    """
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = generate()
            if not token_required:
                for operations in schema.get("paths", {}).values():
                    for operation in operations.values():
                        operation.pop("security", None)
                schema.get("components", {}).pop("securitySchemes", None)
            sweep = schema["components"]["schemas"]["SweepCreate"]["properties"]
            sweep["configs"]["anyOf"][0]["maxItems"] = max_sweep_runs
            sweep["grid"]["anyOf"][0]["additionalProperties"]["maxItems"] = max_sweep_runs
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
