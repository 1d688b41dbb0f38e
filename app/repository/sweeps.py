"""Sweep queries: create with its jobs, progress counts, the aggregate table."""

from __future__ import annotations

import json
import time
from typing import Any

from sqlalchemy import delete as delete_
from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from app.jobqueue import enqueue, new_id
from app.models import IdempotencyKey, Job, JobStatus, Sweep
from app.repository import runs as runs_repo
from app.sweep_spec import Expanded

ALWAYS = ("strategy", "beams.k1", "beams.k2")
RESULT_COLUMNS = (
    "outcome",
    "energy_mj",
    "sim_time_s",
    "wall_s",
    "mode",
    "k1_hat",
    "k2_hat",
    "peak_contact_force_n",
    "final_x_m",
    "error",
)


def create(
    session: Session,
    *,
    name: str | None,
    kind: str,
    spec: dict[str, Any],
    expanded: Expanded,
    max_attempts: int,
) -> tuple[Sweep, list[str]]:
    now = time.time()
    sweep = Sweep(
        id=new_id(),
        name=name,
        kind=kind,
        spec_json=json.dumps(spec),
        varied_json=json.dumps(expanded.varied),
        n_runs=len(expanded.configs),
        created_at=now,
    )
    session.add(sweep)
    session.flush()
    ids = enqueue(session, expanded.configs, max_attempts=max_attempts, sweep_id=sweep.id, now=now)
    return sweep, ids


def get(session: Session, sweep_id: str) -> Sweep | None:
    return session.get(Sweep, sweep_id)


def run_ids(session: Session, sweep_id: str) -> list[str]:
    """The sweep's run ids in sweep order."""
    query = select(Job.id).where(Job.sweep_id == sweep_id).order_by(Job.sweep_index)
    return list(session.scalars(query))


def counts_of(session: Session, sweep_ids: list[str]) -> dict[str, dict[JobStatus, int]]:
    """Runs by status for each of ``sweep_ids``, in one query."""
    rows = session.execute(
        select(Job.sweep_id, Job.status, func.count())
        .where(Job.sweep_id.in_(sweep_ids))
        .group_by(Job.sweep_id, Job.status)
    ).all()
    out = {sid: dict.fromkeys(JobStatus, 0) for sid in sweep_ids}
    for sid, status, n in rows:
        out[str(sid)][JobStatus(status)] = n
    return out


def first_starts(session: Session, sweep_ids: list[str]) -> dict[str, float | None]:
    """When each of ``sweep_ids`` had its first run started (epoch s), None if none has, in one
    query."""
    rows = session.execute(
        select(Job.sweep_id, func.min(Job.started_at))
        .where(Job.sweep_id.in_(sweep_ids))
        .group_by(Job.sweep_id)
    ).all()
    out: dict[str, float | None] = dict.fromkeys(sweep_ids)
    for sid, started in rows:
        out[str(sid)] = None if started is None else float(started)
    return out


def eta_s(*, done: int, total: int, first_start: float | None, now: float) -> float | None:
    """Seconds until all ``total`` runs have ended, if they go on ending at the rate ``done``
    have since ``first_start``: the sweep's own throughput, whatever runs it (local workers or a
    cluster) and whatever else shares it. None before a run has ended and once all have."""
    if first_start is None or done <= 0 or done >= total:
        return None
    return (total - done) * max(now - first_start, 0.0) / done


def page(session: Session, *, limit: int, offset: int) -> tuple[list[Sweep], int]:
    """Sweeps, newest first, and how many there are."""
    count = session.scalar(select(func.count()).select_from(Sweep)) or 0
    rows = session.scalars(
        select(Sweep).order_by(Sweep.created_at.desc(), Sweep.id).limit(limit).offset(offset)
    ).all()
    return list(rows), count


def columns(sweep: Sweep) -> list[str]:
    varied = json.loads(sweep.varied_json)
    fixed = [c for c in ALWAYS if c not in varied]
    return ["index", "run_id", "status", *varied, *fixed, *RESULT_COLUMNS]


def table(session: Session, sweep: Sweep) -> list[dict[str, Any]]:
    """One row per run in sweep order: its varied parameters, then its summary figures.

    Reads only the columns a row shows, and each parameter by its path in the run's config (as
    :func:`app.sweep_spec.flatten` would name it), so a page of thousands of runs, polled while
    the sweep runs, costs little beside the workers."""
    cols = columns(sweep)
    params = [(c, c.split(".")) for c in cols[3:] if c not in RESULT_COLUMNS]
    figures = [c for c in RESULT_COLUMNS if c != "error"]
    rows = []
    query = (
        select(Job.sweep_index, Job.id, Job.status, Job.config_json, Job.summary_json, Job.error)
        .where(Job.sweep_id == sweep.id)
        .order_by(Job.sweep_index)
    )
    for index, run_id, status, config_json, summary_json, error in session.execute(query):
        config = json.loads(config_json)
        summary = json.loads(summary_json) if summary_json else {}
        row: dict[str, Any] = {"index": index, "run_id": run_id, "status": status}
        for name, path in params:
            row[name] = _at(config, path)
        for name in figures:
            row[name] = summary.get(name)
        row["error"] = error if status == JobStatus.failed else None
        rows.append(row)
    return rows


def _at(config: dict[str, Any], path: list[str]) -> Any:
    """The leaf value at ``path`` in a nested config, None where there is none (what
    ``flatten(config).get(".".join(path))`` gives)."""
    value: Any = config
    for part in path:
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return None if isinstance(value, dict) else value


def cancel_queued(session: Session, sweep_id: str) -> int:
    """Cancel the sweep's queued runs at once and flag its running ones."""
    now = time.time()
    conn = session.connection()  # Core statements: no ORM objects to keep in step
    cancelled = conn.execute(
        update(Job)
        .where(Job.sweep_id == sweep_id, Job.status == JobStatus.queued)
        .values(
            status=JobStatus.cancelled, cancel_requested=True, finished_at=now, error="cancelled"
        )
    )
    conn.execute(
        update(Job)
        .where(Job.sweep_id == sweep_id, Job.status == JobStatus.running)
        .values(cancel_requested=True)
    )
    return cancelled.rowcount


def delete(session: Session, sweep_id: str) -> int:
    """Delete a sweep, its runs (:func:`app.repository.runs.delete`) and its idempotency keys;
    how many runs it had."""
    n = runs_repo.delete(session, run_ids(session, sweep_id))
    session.execute(
        delete_(IdempotencyKey).where(
            IdempotencyKey.scope == "sweeps", IdempotencyKey.resource_id == sweep_id
        )
    )
    session.execute(delete_(Sweep).where(Sweep.id == sweep_id))
    return n
