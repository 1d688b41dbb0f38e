"""The job queue in the database: enqueue, claim, heartbeat, complete, release, requeue_expired.

Each function runs inside the caller's transaction and does not commit (the caller owns it; on
SQLite use ``Database.write`` so the transaction holds the write lock from its first statement).
The whole queue, with its executors, is in docs/queue.md.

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

import functools
import json
import time
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from sqlalchemy import (
    Float,
    Insert,
    String,
    Text,
    Update,
    bindparam,
    case,
    func,
    insert,
    select,
    update,
)
from sqlalchemy.orm import Session
from sqlalchemy.sql.dml import ReturningUpdate

from app.models import Attempt, AttemptOutcome, Job, JobStatus, Result
from sim.config import run_time_limit


def new_id() -> str:
    return uuid.uuid4().hex


@dataclass(frozen=True)
class Claim:
    job_id: str
    token: str  # the attempt id; the fence for every later write
    config: dict[str, Any]
    attempt: int
    created_at: float  # when the job was accepted (Unix time)


@dataclass(frozen=True)
class Completion:
    """What a finished attempt records. ``result_gzip`` is the compressed result JSON, if any."""

    status: JobStatus
    outcome: AttemptOutcome
    error: str | None = None
    summary: dict[str, Any] | None = None
    result_gzip: bytes | None = None
    result_size: int = 0


JOBS = Job.metadata.tables[Job.__tablename__]
ATTEMPTS = Attempt.metadata.tables[Attempt.__tablename__]
RESULTS = Result.metadata.tables[Result.__tablename__]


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
                "time_limit_s": run_time_limit(config),  # the run's: per row of a field
                "sweep_id": sweep_id,
                "sweep_index": index if sweep_id else None,
                "seq": index,
                "created_at": now,
                "attempts": 0,
                "max_attempts": max_attempts,
                "cancel_requested": False,
                "progress_s": 0.0,
                "progress_fraction": 0.0,
            }
        )
    if rows:
        session.connection().execute(insert(JOBS), rows)
    return [r["id"] for r in rows]


# The hot path (claim, heartbeat, complete) runs Core statements on the session's connection,
# built once with bind parameters: the ORM unit of work and statement construction would
# otherwise cost more than SQLite itself. The statements are immutable, so caching them is safe.
@functools.cache
def _claim_statement() -> ReturningUpdate[Any]:
    oldest = (
        select(JOBS.c.id)
        .where(JOBS.c.status == JobStatus.queued)
        .order_by(JOBS.c.created_at, JOBS.c.seq)
        .limit(1)
        # PostgreSQL: concurrent claims skip a row another claim holds instead of queueing
        # behind it and then finding it taken; SQLite (one writer at a time) renders nothing.
        .with_for_update(skip_locked=True)
        .scalar_subquery()
    )
    return (
        update(JOBS)
        .where(JOBS.c.id == oldest, JOBS.c.status == JobStatus.queued)
        .values(
            status=JobStatus.running,
            lease_token=bindparam("token"),
            lease_expires_at=bindparam("expires"),
            attempts=JOBS.c.attempts + 1,
            started_at=func.coalesce(JOBS.c.started_at, bindparam("now")),
        )
        .returning(JOBS.c.id, JOBS.c.config_json, JOBS.c.attempts, JOBS.c.created_at)
    )


@functools.cache
def _new_attempt_statement() -> Insert:
    number = (
        select(func.count() + 1)
        .select_from(ATTEMPTS)
        .where(ATTEMPTS.c.job_id == bindparam("job_id"))
        .scalar_subquery()
    )
    return insert(ATTEMPTS).values(
        id=bindparam("token"),
        job_id=bindparam("job_id"),
        number=number,
        worker=bindparam("worker"),
        started_at=bindparam("now"),
        heartbeat_at=bindparam("now"),
        outcome=AttemptOutcome.running,
    )


def _fenced(job_id: str | None = None, token: str | None = None) -> Update:
    """UPDATE jobs ... WHERE the given attempt still holds the lease (bind params by default)."""
    return update(JOBS).where(
        JOBS.c.id == (bindparam("job_id") if job_id is None else job_id),
        JOBS.c.lease_token == (bindparam("token") if token is None else token),
        JOBS.c.status == JobStatus.running,
    )


@functools.cache
def _heartbeat_statements() -> tuple[Update, Update]:
    job = _fenced().values(
        lease_expires_at=bindparam("expires"),
        progress_s=func.coalesce(bindparam("progress", type_=Float), JOBS.c.progress_s),
        progress_fraction=func.coalesce(
            bindparam("fraction", type_=Float), JOBS.c.progress_fraction
        ),
        progress_phase=func.coalesce(bindparam("phase", type_=String), JOBS.c.progress_phase),
        progress_message=case(
            (bindparam("phase", type_=String).is_(None), JOBS.c.progress_message),
            else_=bindparam("message", type_=Text),
        ),
    )
    attempt = update(ATTEMPTS).where(ATTEMPTS.c.id == bindparam("token"))
    return job, attempt.values(heartbeat_at=bindparam("now"))


@functools.cache
def _complete_statement() -> Update:
    columns = ("outcome", "energy_mj", "sim_time_s", "wall_s", "mode", "summary_json", "error")
    return _fenced().values(
        status=bindparam("status"),
        finished_at=bindparam("now"),
        lease_expires_at=None,
        progress_s=func.coalesce(bindparam("progress", type_=Float), JOBS.c.progress_s),
        progress_phase=None,
        progress_message=None,
        **{c: bindparam(f"v_{c}") for c in columns},
    )


@functools.cache
def _end_attempt_statement() -> Update:
    return (
        update(ATTEMPTS)
        .where(ATTEMPTS.c.id == bindparam("token"), ATTEMPTS.c.outcome == AttemptOutcome.running)
        .values(
            outcome=bindparam("outcome"),
            finished_at=bindparam("now"),
            heartbeat_at=bindparam("now"),
            error=bindparam("error"),
        )
    )


def claim(
    session: Session, *, worker: str, lease_s: float, now: float | None = None
) -> Claim | None:
    """Atomically take the oldest queued job under a lease, or return None if there is none."""
    now = time.time() if now is None else now
    token = new_id()
    conn = session.connection()
    row = conn.execute(
        _claim_statement(), {"token": token, "expires": now + lease_s, "now": now}
    ).one_or_none()
    if row is None:
        return None
    conn.execute(
        _new_attempt_statement(), {"token": token, "job_id": row.id, "worker": worker, "now": now}
    )
    return Claim(
        job_id=row.id,
        token=token,
        config=json.loads(row.config_json),
        attempt=row.attempts,
        created_at=row.created_at,
    )


def _end_attempt(
    session: Session, token: str, outcome: AttemptOutcome, now: float, error: str | None = None
) -> None:
    """Close a still-running attempt (an attempt ends once)."""
    session.connection().execute(
        _end_attempt_statement(), {"token": token, "outcome": outcome, "now": now, "error": error}
    )


def heartbeat(
    session: Session,
    claim: Claim,
    *,
    lease_s: float,
    progress_s: float | None = None,
    progress_fraction: float | None = None,
    phase: str | None = None,
    message: str | None = None,
    now: float | None = None,
) -> bool:
    """Extend the lease and record progress (simulated time, fraction along the traversal, and
    with ``phase`` what the attempt does and ``message`` why it is not simulating: waiting for
    the planner cache, say); None keeps what was recorded. False if the lease was lost (stop
    working on it)."""
    now = time.time() if now is None else now
    job, attempt = _heartbeat_statements()
    conn = session.connection()
    params = {"job_id": claim.job_id, "token": claim.token, "now": now}
    if (
        conn.execute(
            job,
            params
            | {
                "expires": now + lease_s,
                "progress": progress_s,
                "fraction": progress_fraction,
                "phase": phase,
                "message": message,
            },
        ).rowcount
        != 1
    ):
        return False
    conn.execute(attempt, params)
    return True


def should_stop(session: Session, claim: Claim) -> bool:
    """True if the job's cancellation was requested or this attempt no longer holds the lease."""
    row = (
        session.connection()
        .execute(
            select(JOBS.c.cancel_requested, JOBS.c.lease_token, JOBS.c.status).where(
                JOBS.c.id == claim.job_id
            )
        )
        .one_or_none()
    )
    if row is None:
        return True
    return bool(row.cancel_requested) or row.lease_token != claim.token or row.status != "running"


def cancel_requested(session: Session, job_id: str) -> bool:
    """Whether cancellation of the job was asked for (by the API)."""
    stmt = select(JOBS.c.cancel_requested).where(JOBS.c.id == job_id)
    return bool(session.connection().execute(stmt).scalar())


def complete(
    session: Session, claim: Claim, completion: Completion, *, now: float | None = None
) -> bool:
    """Record the attempt's end and, if it still holds the lease, the job's. False if stale."""
    now = time.time() if now is None else now
    summary = completion.summary or {}
    params = {
        "job_id": claim.job_id,
        "token": claim.token,
        "status": completion.status,
        "now": now,
        "progress": summary.get("sim_time_s"),
        "v_outcome": summary.get("outcome"),
        "v_energy_mj": summary.get("energy_mj"),
        "v_sim_time_s": summary.get("sim_time_s"),
        "v_wall_s": summary.get("wall_s"),
        "v_mode": summary.get("mode"),
        "v_summary_json": json.dumps(summary) if completion.summary is not None else None,
        "v_error": completion.error,
    }
    conn = session.connection()
    if conn.execute(_complete_statement(), params).rowcount != 1:
        _end_attempt(session, claim.token, AttemptOutcome.stale, now, completion.error)
        return False
    if completion.result_gzip is not None:
        conn.execute(
            insert(RESULTS),
            {
                "job_id": claim.job_id,
                "attempt_id": claim.token,
                "json_gzip": completion.result_gzip,
                "size_bytes": completion.result_size,
                "created_at": now,
            },
        )
    _end_attempt(session, claim.token, completion.outcome, now, completion.error)
    return True


def release(session: Session, claim: Claim, *, now: float | None = None) -> bool:
    """Hand a job back to the queue (graceful shutdown); the attempt does not count."""
    now = time.time() if now is None else now
    res = session.connection().execute(
        _fenced(claim.job_id, claim.token).values(
            status=JobStatus.queued,
            lease_token=None,
            lease_expires_at=None,
            attempts=JOBS.c.attempts - 1,
            progress_s=0.0,
            progress_fraction=0.0,
            progress_phase=None,
            progress_message=None,
        )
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
    conn = session.connection()
    rows = conn.execute(
        select(
            JOBS.c.id,
            JOBS.c.lease_token,
            JOBS.c.attempts,
            JOBS.c.max_attempts,
            JOBS.c.cancel_requested,
        ).where(JOBS.c.status == JobStatus.running, JOBS.c.lease_expires_at < now)
    ).all()
    changed: list[Expired] = []
    for row in rows:
        values: dict[str, Any] = {
            "lease_token": None,
            "lease_expires_at": None,
            "progress_phase": None,
            "progress_message": None,
        }
        if row.cancel_requested:
            values.update(status=JobStatus.cancelled, finished_at=now, error="cancelled")
        elif row.attempts >= row.max_attempts:
            values.update(
                status=JobStatus.failed,
                finished_at=now,
                error=f"gave up after {row.attempts} attempts: each lost its worker (lease expired)",
            )
        else:
            values.update(status=JobStatus.queued, progress_s=0.0, progress_fraction=0.0)
        res = conn.execute(
            _fenced(row.id, row.lease_token).where(JOBS.c.lease_expires_at < now).values(**values)
        )
        if res.rowcount == 1:
            _end_attempt(session, row.lease_token, AttemptOutcome.expired, now, "lease expired")
            changed.append(Expired(row.id, values["status"]))
    return changed


def request_cancel(session: Session, job_id: str, *, now: float | None = None) -> JobStatus | None:
    """Cancel a queued job at once; flag a running one (its worker stops at the next poll).

    Returns the job's status afterwards, or None if there is no such job."""
    now = time.time() if now is None else now
    conn = session.connection()
    status = conn.execute(select(JOBS.c.status).where(JOBS.c.id == job_id)).scalar()
    if status is None:
        return None
    if status == JobStatus.queued:
        conn.execute(
            update(JOBS)
            .where(JOBS.c.id == job_id, JOBS.c.status == JobStatus.queued)
            .values(
                status=JobStatus.cancelled,
                cancel_requested=True,
                finished_at=now,
                error="cancelled",
            )
        )
        return JobStatus.cancelled
    if status == JobStatus.running:
        conn.execute(update(JOBS).where(JOBS.c.id == job_id).values(cancel_requested=True))
    return JobStatus(status)


def count_by_status(session: Session) -> dict[str, int]:
    rows = session.execute(select(Job.status, func.count()).group_by(Job.status)).all()
    counts = {s.value: 0 for s in JobStatus}
    counts.update({JobStatus(s).value: n for s, n in rows})
    return counts
