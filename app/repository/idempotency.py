"""Idempotency-Key handling: a repeated POST returns the resource the first one created."""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import IdempotencyKey
from app.schemas.run_config import InvalidField


def request_digest(body: Any) -> str:
    """SHA-256 of ``body`` as canonical JSON. Callers pass the *normalised* request (every
    default filled in), so equivalent bodies, one giving ``"seed": 0`` and one leaving it out,
    match."""
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()


def replayed(session: Session, scope: str, key: str, digest: str) -> str | None:
    """The resource id a previous request with this key created, or None if the key is new.

    Raises 422 if the key was used before with a different body."""
    row = session.scalar(
        select(IdempotencyKey).where(IdempotencyKey.scope == scope, IdempotencyKey.key == key)
    )
    if row is None:
        return None
    if row.request_sha256 != digest:
        raise InvalidField(
            "Idempotency-Key", f"key {key!r} was already used with a different request body"
        )
    return row.resource_id


def remember(session: Session, scope: str, key: str, digest: str, resource_id: str) -> None:
    session.add(
        IdempotencyKey(
            scope=scope,
            key=key,
            request_sha256=digest,
            resource_id=resource_id,
            created_at=time.time(),
        )
    )


def create_once(
    session: Session, scope: str, *, key: str | None, digest: str, create: Callable[[], str]
) -> tuple[str, bool]:
    """``(resource_id, replayed)``: the id a previous request with ``key`` created, or else the
    id ``create()`` returns, remembered under ``key`` when one was given.

    Call it inside the request's transaction, so that the look-up, the creation and the key
    commit together. Raises 422 (see :func:`replayed`) if ``key`` came with another body."""
    previous = replayed(session, scope, key, digest) if key else None
    if previous:
        return previous, True
    resource_id = create()
    if key:
        remember(session, scope, key, digest, resource_id)
    return resource_id, False
