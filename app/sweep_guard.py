"""A sweep body is counted before it is parsed (docs/api.md#sweeps).

FastAPI parses a request's JSON on the event loop before any dependency runs, and parsing 100,000
``{}`` configs (400 kB) stalls every other request for tens of milliseconds; the C parser holds the
GIL, so a thread would not help. A run config has at most ``OBJECTS_PER_RUN`` JSON objects (itself
and its sections), so a body with more ``{`` bytes than a sweep of the cap could hold (with room
for braces inside strings) cannot be a valid sweep and is refused from a byte count.
"""

from __future__ import annotations

import dataclasses

from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.errors import send_error
from sim.config import RunConfig

# a run config and each of its sections (beams, oscillation, ...) is one JSON object
OBJECTS_PER_RUN = 1 + sum(
    1 for f in dataclasses.fields(RunConfig) if f.default_factory is not dataclasses.MISSING
)
SLACK = 512  # braces a sweep's strings (its name, grid keys) may hold
SWEEPS_PATH = "/api/sweeps"


def max_objects(max_runs: int) -> int:
    """The most ``{`` a valid sweep of ``max_runs`` runs can contain: every config, the base,
    the body and the grid, and the slack for strings."""
    return OBJECTS_PER_RUN * (max_runs + 1) + 2 + SLACK


class SweepBodyGuard:
    """ASGI middleware for ``POST /api/sweeps`` only: buffer the body, count its ``{``, refuse
    with 422 on ``configs`` above :func:`max_objects`, else hand the body on unchanged."""

    def __init__(self, app: ASGIApp, *, max_runs: int):
        self.app = app
        self.max_runs = max_runs
        self.limit = max_objects(max_runs)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if not (
            scope["type"] == "http" and scope["method"] == "POST" and scope["path"] == SWEEPS_PATH
        ):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        try:
            while True:
                message = await receive()
                if message["type"] != "http.request":
                    break
                chunks.append(message.get("body", b""))
                if not message.get("more_body", False):
                    break
        except StarletteHTTPException as err:  # the body-size limit, raised while streaming
            await send_error(send, err.status_code, str(err.detail))
            return
        body = b"".join(chunks)
        if body.count(b"{") > self.limit:
            why = (
                f"the sweep would have more than {self.max_runs} runs; the limit is {self.max_runs}"
            )
            await send_error(send, 422, why, "configs")
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)
