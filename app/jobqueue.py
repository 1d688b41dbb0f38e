"""The job queue in the database: enqueue, claim, heartbeat, complete, release, requeue_expired.

Each function runs inside the caller's transaction and does not commit (the caller owns it; on
SQLite use ``Database.write`` so the transaction holds the write lock from its first statement).

Guarantees:
- claim is one ``UPDATE ... WHERE id = (SELECT ... LIMIT 1) AND status = 'queued' RETURNING``, so two
  workers can never claim the same job (on SQLite the statement runs under the write lock; elsewhere
  the re-checked status makes a losing claimer update nothing).
- A claim sets ``lease_token`` to a fresh attempt id. Every later write by that attempt (heartbeat,
  complete, release) is fenced by ``WHERE id = ? AND lease_token = ? AND status = 'running'``: once
  the lease expired and the job was re-queued (or re-claimed), the old attempt writes nothing.
- requeue_expired returns jobs whose lease ran out to the queue, or fails them once they used up
  ``max_attempts``, so a killed worker's job is re-run and nothing is lost.
"""

from __future__ import annotations

import json
import time
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from sqlalchemy import func, insert, select, update
from sqlalchemy.orm import Session

from app.models import Attempt, AttemptOutcome, Job, JobStatus, Result

_NO_SYNC = {"synchronize_session": False}


def new_id() -> str:
    return uuid.uuid4().hex


@dataclass(frozen=True)
class Claim:
    job_id: str
    token: str  # the attempt id; the fence for every later write
    config: dict[str, Any]
    attempt: int


@dataclass(frozen=True)
class Completion:
    """What a finished attempt records. ``result_gzip`` is the compressed result JSON, if any."""

    status: JobStatus
    outcome: AttemptOutcome
    error: str | None = None
    summary: dict[str, Any] | None = None
    result_gzip: bytes | None = None
    result_size: int = 0


def enqueue(
    session: Session,
    configs: Iterable[dict[str, Any]],
    *,
    max_attempts: int,
    sweep_id: str | None = None,
    now: float | None = None,
) -> list[str]:
    """Insert one queued job per (validated) config dict; returns their ids in order."""
    now = time.time() if now is None else now
    rows = []
    for index, config in enumerate(configs):
        rows.append(
            {
                "id": new_id(),
                "status": JobStatus.queued,
                "config_json": json.dumps(config, sort_keys=True),
                "strategy": config["strategy"],
                "pace": config["pace"],
                "time_limit_s": config["time_limit_s"],
                "sweep_id": sweep_id,
                "sweep_index": index if sweep_id else None,
                "seq": index,
                "created_at": now,
                "attempts": 0,
                "max_attempts": max_attempts,
                "cancel_requested": False,
                "progress_s": 0.0,
            }
        )
    if rows:
        session.execute(insert(Job), rows)
    return [r["id"] for r in rows]


def claim(
    session: Session, *, worker: str, lease_s: float, now: float | None = None
) -> Claim | None:
    """Atomically take the oldest queued job under a lease, or return None if there is none."""
    now = time.time() if now is None else now
    token = new_id()
    oldest = (
        select(Job.id)
        .where(Job.status == JobStatus.queued)
        .order_by(Job.created_at, Job.seq)
        .limit(1)
        .scalar_subquery()
    )
    stmt = (
        update(Job)
        .where(Job.id == oldest, Job.status == JobStatus.queued)
        .values(
            status=JobStatus.running,
            lease_token=token,
            lease_expires_at=now + lease_s,
            attempts=Job.attempts + 1,
            started_at=func.coalesce(Job.started_at, now),
        )
        .returning(Job.id, Job.config_json, Job.attempts)
        .execution_options(**_NO_SYNC)
    )
    row = session.execute(stmt).one_or_none()
    if row is None:
        return None
    number = session.scalar(select(func.count()).where(Attempt.job_id == row.id)) or 0
    session.add(
        Attempt(
            id=token,
            job_id=row.id,
            number=number + 1,
            worker=worker,
            started_at=now,
            heartbeat_at=now,
            outcome=AttemptOutcome.running,
        )
    )
    session.flush()
    return Claim(
        job_id=row.id, token=token, config=json.loads(row.config_json), attempt=row.attempts
    )


def _fenced(job_id: str, token: str):  # type: ignore[no-untyped-def]
    return update(Job).where(
        Job.id == job_id, Job.lease_token == token, Job.status == JobStatus.running
    )


def _end_attempt(
    session: Session, token: str, outcome: AttemptOutcome, now: float, error: str | None = None
) -> None:
    session.execute(
        update(Attempt)
        .where(Attempt.id == token, Attempt.outcome == AttemptOutcome.running)  # ends once
        .values(outcome=outcome, finished_at=now, heartbeat_at=now, error=error)
        .execution_options(**_NO_SYNC)
    )


def heartbeat(
    session: Session,
    claim: Claim,
    *,
    lease_s: float,
    progress_s: float | None = None,
    now: float | None = None,
) -> bool:
    """Extend the lease and record progress; False if the lease was lost (stop working on it)."""
    now = time.time() if now is None else now
    values: dict[str, Any] = {"lease_expires_at": now + lease_s}
    if progress_s is not None:
        values["progress_s"] = progress_s
    res = session.execute(
        _fenced(claim.job_id, claim.token).values(**values).execution_options(**_NO_SYNC)
    )
    if res.rowcount != 1:
        return False
    session.execute(
        update(Attempt)
        .where(Attempt.id == claim.token)
        .values(heartbeat_at=now)
        .execution_options(**_NO_SYNC)
    )
    return True


def should_stop(session: Session, claim: Claim) -> bool:
    """True if the job's cancellation was requested or this attempt no longer holds the lease."""
    row = session.execute(
        select(Job.cancel_requested, Job.lease_token, Job.status).where(Job.id == claim.job_id)
    ).one_or_none()
    if row is None:
        return True
    return bool(row.cancel_requested) or row.lease_token != claim.token or row.status != "running"


def complete(
    session: Session, claim: Claim, completion: Completion, *, now: float | None = None
) -> bool:
    """Record the attempt's end and, if it still holds the lease, the job's. False if stale."""
    now = time.time() if now is None else now
    summary = completion.summary or {}
    values: dict[str, Any] = {
        "status": completion.status,
        "finished_at": now,
        "lease_expires_at": None,
        "error": completion.error,
    }
    if completion.summary is not None:
        values.update(
            outcome=summary.get("outcome"),
            energy_mj=summary.get("energy_mj"),
            sim_time_s=summary.get("sim_time_s"),
            wall_s=summary.get("wall_s"),
            mode=summary.get("mode"),
            summary_json=json.dumps(summary),
        )
        if summary.get("sim_time_s") is not None:
            values["progress_s"] = summary["sim_time_s"]
    res = session.execute(
        _fenced(claim.job_id, claim.token).values(**values).execution_options(**_NO_SYNC)
    )
    if res.rowcount != 1:
        _end_attempt(session, claim.token, AttemptOutcome.stale, now, completion.error)
        return False
    if completion.result_gzip is not None:
        session.add(
            Result(
                job_id=claim.job_id,
                attempt_id=claim.token,
                json_gzip=completion.result_gzip,
                size_bytes=completion.result_size,
                created_at=now,
            )
        )
    _end_attempt(session, claim.token, completion.outcome, now, completion.error)
    session.flush()
    return True


def release(session: Session, claim: Claim, *, now: float | None = None) -> bool:
    """Hand a job back to the queue (graceful shutdown); the attempt does not count."""
    now = time.time() if now is None else now
    res = session.execute(
        _fenced(claim.job_id, claim.token)
        .values(
            status=JobStatus.queued,
            lease_token=None,
            lease_expires_at=None,
            attempts=Job.attempts - 1,
        )
        .execution_options(**_NO_SYNC)
    )
    released = res.rowcount == 1
    outcome = AttemptOutcome.released if released else AttemptOutcome.stale
    _end_attempt(session, claim.token, outcome, now)
    return released


@dataclass(frozen=True)
class Expired:
    job_id: str
    new_status: JobStatus


def requeue_expired(session: Session, *, now: float | None = None) -> list[Expired]:
    """Re-queue running jobs whose lease ran out; fail (or cancel) those out of attempts."""
    now = time.time() if now is None else now
    rows = session.execute(
        select(Job.id, Job.lease_token, Job.attempts, Job.max_attempts, Job.cancel_requested).where(
            Job.status == JobStatus.running, Job.lease_expires_at < now
        )
    ).all()
    changed: list[Expired] = []
    for row in rows:
        values: dict[str, Any] = {"lease_token": None, "lease_expires_at": None}
        if row.cancel_requested:
            values.update(status=JobStatus.cancelled, finished_at=now, error="cancelled")
        elif row.attempts >= row.max_attempts:
            values.update(
                status=JobStatus.failed,
                finished_at=now,
                error=f"gave up after {row.attempts} attempts: each lost its worker (lease expired)",
            )
        else:
            values.update(status=JobStatus.queued, progress_s=0.0)
        res = session.execute(
            _fenced(row.id, row.lease_token)
            .where(Job.lease_expires_at < now)
            .values(**values)
            .execution_options(**_NO_SYNC)
        )
        if res.rowcount == 1:
            _end_attempt(session, row.lease_token, AttemptOutcome.expired, now, "lease expired")
            changed.append(Expired(row.id, values["status"]))
    return changed


def request_cancel(session: Session, job_id: str, *, now: float | None = None) -> JobStatus | None:
    """Cancel a queued job at once; flag a running one (its worker stops at the next poll).

    Returns the job's status afterwards, or None if there is no such job."""
    now = time.time() if now is None else now
    status = session.scalar(select(Job.status).where(Job.id == job_id))
    if status is None:
        return None
    if status == JobStatus.queued:
        session.execute(
            update(Job)
            .where(Job.id == job_id, Job.status == JobStatus.queued)
            .values(
                status=JobStatus.cancelled,
                cancel_requested=True,
                finished_at=now,
                error="cancelled",
            )
            .execution_options(**_NO_SYNC)
        )
        return JobStatus.cancelled
    if status == JobStatus.running:
        session.execute(
            update(Job)
            .where(Job.id == job_id)
            .values(cancel_requested=True)
            .execution_options(**_NO_SYNC)
        )
    return status


def count_by_status(session: Session) -> dict[str, int]:
    rows = session.execute(select(Job.status, func.count()).group_by(Job.status)).all()
    counts = {s.value: 0 for s in JobStatus}
    counts.update({JobStatus(s).value: n for s, n in rows})
    return counts
