"""Who may talk to the API from a browser: the Host and Origin checks (docs/deployment.md#origins).

A service on 127.0.0.1 is still reachable from any web page the user opens: a page can POST a
``text/plain`` body cross-site without a CORS preflight, and DNS rebinding points a foreign name at
127.0.0.1 so that the page becomes same-origin. Two checks, before any route runs:

- **Host**: the request's ``Host`` must be one of the server's names (the loopback names, the
  bound host, ``BEAMSENSE_ALLOWED_HOSTS``), else 400. This is what defeats DNS rebinding: the
  rebound name arrives as the Host.
- **Origin**: a write (any method but GET, HEAD, OPTIONS) that carries an ``Origin`` must come from
  this server itself (its scheme and Host) or from ``BEAMSENSE_CORS_ORIGINS``, else 403. Clients
  that are not browsers send no Origin and are not affected.
"""

from __future__ import annotations

from collections.abc import Iterable

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from app.errors import send_error

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def host_name(host_header: str) -> str:
    """``"Example.org:8000"`` -> ``"example.org"``; ``"[::1]:8000"`` -> ``"::1"``."""
    host = host_header.strip().lower()
    if host.startswith("["):
        return host[1 : host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


class RequestGuard:
    """ASGI middleware for the two checks of the module doc; ``allowed_hosts`` may hold ``"*"``
    (any Host: only behind a proxy that checks it)."""

    def __init__(self, app: ASGIApp, *, allowed_hosts: Iterable[str], origins: Iterable[str]):
        self.app = app
        self.hosts = frozenset(h.lower() for h in allowed_hosts)
        self.origins = frozenset(o.rstrip("/").lower() for o in origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        host = headers.get("host", "")
        if "*" not in self.hosts and host_name(host) not in self.hosts:
            await send_error(send, 400, f"{host!r} is not a name of this server", "Host")
            return
        origin = headers.get("origin")
        if scope["type"] == "http" and scope["method"] not in SAFE_METHODS and origin is not None:
            own = f"{scope.get('scheme', 'http')}://{host}".lower()
            if origin.rstrip("/").lower() not in self.origins | {own}:
                await send_error(
                    send,
                    403,
                    f"writes from {origin!r} are refused: not this server's origin nor one of "
                    "BEAMSENSE_CORS_ORIGINS",
                    "Origin",
                )
                return
        await self.app(scope, receive, send)
