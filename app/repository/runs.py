"""Run (job) queries for the routes and the viewer's results source."""

from __future__ import annotations

import gzip
import json
from dataclasses import dataclass
from typing import Any, TypeVar

from sqlalchemy import Select, func, select
from sqlalchemy import delete as delete_
from sqlalchemy.orm import Session

from app.models import Attempt, IdempotencyKey, Job, JobStatus, Result

S = TypeVar("S", bound=Select[Any])


@dataclass(frozen=True)
class RunFilter:
    status: JobStatus | None = None
    strategy: str | None = None
    outcome: str | None = None
    sweep_id: str | None = None


def _filtered(stmt: S, f: RunFilter) -> S:
    if f.status is not None:
        stmt = stmt.where(Job.status == f.status)
    if f.strategy is not None:
        stmt = stmt.where(Job.strategy == f.strategy)
    if f.outcome is not None:
        stmt = stmt.where(Job.outcome == f.outcome)
    if f.sweep_id is not None:
        stmt = stmt.where(Job.sweep_id == f.sweep_id)
    return stmt


def get(session: Session, run_id: str) -> Job | None:
    return session.get(Job, run_id)


def page(session: Session, f: RunFilter, *, limit: int, offset: int) -> tuple[list[Job], int]:
    """Newest first."""
    count = session.scalar(_filtered(select(func.count()).select_from(Job), f)) or 0
    rows = session.scalars(
        _filtered(select(Job), f)
        .order_by(Job.created_at.desc(), Job.seq.desc())
        .limit(limit)
        .offset(offset)
    ).all()
    return list(rows), count


def attempts(session: Session, run_id: str) -> list[Attempt]:
    return list(
        session.scalars(select(Attempt).where(Attempt.job_id == run_id).order_by(Attempt.number))
    )


def result_gzip(session: Session, run_id: str) -> bytes | None:
    return session.scalar(select(Result.json_gzip).where(Result.job_id == run_id))


def result_json(session: Session, run_id: str) -> dict[str, Any] | None:
    blob = result_gzip(session, run_id)
    return None if blob is None else json.loads(gzip.decompress(blob))


def summary(job: Job) -> dict[str, Any] | None:
    return None if job.summary_json is None else json.loads(job.summary_json)


def config(job: Job) -> dict[str, Any]:
    return json.loads(job.config_json)


def delete(session: Session, run_ids: list[str]) -> int:
    """Delete runs with their attempts and results (the foreign keys cascade) and the
    idempotency keys that name them; how many runs there were. A running run's worker is
    fenced out: its next heartbeat finds no lease and it stops (docs/queue.md)."""
    if not run_ids:
        return 0
    conn = session.connection()  # Core statements: no ORM objects to keep in step
    conn.execute(
        delete_(IdempotencyKey).where(
            IdempotencyKey.scope == "runs", IdempotencyKey.resource_id.in_(run_ids)
        )
    )
    return conn.execute(delete_(Job).where(Job.id.in_(run_ids))).rowcount
