"""FastAPI dependencies as Annotated aliases (SessionDep, WriteSessionDep, ...)."""

from __future__ import annotations

import hmac
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from app.executors.base import Executor
from app.services import Services
from app.settings import Settings


def get_services(request: Request) -> Services:
    return request.app.state.services


ServicesDep = Annotated[Services, Depends(get_services)]


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings)]


def get_session(services: ServicesDep) -> Iterator[Session]:
    with services.db.read() as session:
        yield session


def get_write_session(services: ServicesDep) -> Iterator[Session]:
    """The route opens the transaction (``with session.begin():``) and so owns it."""
    with services.db.write() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]
WriteSessionDep = Annotated[Session, Depends(get_write_session)]


def get_executor(services: ServicesDep) -> Executor:
    return services.executor


ExecutorDep = Annotated[Executor, Depends(get_executor)]

IdempotencyKeyDep = Annotated[
    str | None,
    Header(
        alias="Idempotency-Key",
        min_length=1,
        max_length=200,
        description="repeat a POST with the same key to get the same job back, not a new one",
    ),
]


# An HTTP bearer scheme in the OpenAPI document (the docs page's Authorize button); the check
# itself is require_writer's, so a server without a token takes writes without one.
bearer = HTTPBearer(
    auto_error=False,
    description="BEAMSENSE_API_TOKEN, when the server has one: writes need it",
)


def require_writer(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)] = None,
) -> None:
    """With BEAMSENSE_API_TOKEN set, writes need ``Authorization: Bearer <token>``."""
    if settings.api_token is None:
        return
    token = "" if credentials is None else credentials.credentials
    if not hmac.compare_digest(token.strip().encode(), settings.api_token.encode()):
        raise HTTPException(
            401,
            "this server needs 'Authorization: Bearer <token>' for writes",
            headers={"WWW-Authenticate": "Bearer"},
        )


WriterDep = Depends(require_writer)
