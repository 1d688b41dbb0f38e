"""Idempotency-Key handling: a repeated POST returns the resource the first one created."""

from __future__ import annotations

import hashlib
import json
import time
from typing import Any

from fastapi import HTTPException
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import IdempotencyKey


def request_digest(body: Any) -> str:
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
        raise HTTPException(
            422,
            {
                "detail": [
                    {
                        "field": "Idempotency-Key",
                        "message": f"key {key!r} was already used with a different request body",
                    }
                ]
            },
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
