"""ORM rows -> public schemas."""

from __future__ import annotations

from app.api.links import run_links
from app.models import Attempt, Job, JobStatus
from app.repository import runs as runs_repo
from app.schemas.common import iso
from app.schemas.runs import AttemptPublic, Progress, RunPublic
from sim.hooks import PHASES, SIMULATING, Phase


def run_public(job: Job, *, attempts: list[Attempt] | None = None) -> RunPublic:
    limit = job.time_limit_s or 1.0
    phase = _phase(job)
    return RunPublic(
        id=job.id,
        status=job.status,
        strategy=job.strategy,
        pace=job.pace,
        created_at=iso(job.created_at),
        started_at=iso(job.started_at),
        finished_at=iso(job.finished_at),
        attempts=job.attempts,
        max_attempts=job.max_attempts,
        cancel_requested=job.cancel_requested,
        progress=Progress(
            sim_time_s=job.progress_s,
            time_limit_s=limit,
            fraction=1.0 if job.status.terminal else max(0.0, min(1.0, job.progress_fraction)),
            phase=phase,
            message=job.progress_message if phase not in (None, SIMULATING) else None,
        ),
        error=job.error,
        summary=runs_repo.summary(job),
        sweep_id=job.sweep_id,
        links=run_links(job.id),
        config=None if attempts is None else runs_repo.config(job),
        attempt_history=None if attempts is None else [attempt_public(a) for a in attempts],
    )


def attempt_public(a: Attempt) -> AttemptPublic:
    return AttemptPublic(
        number=a.number,
        worker=a.worker,
        started_at=iso(a.started_at),
        heartbeat_at=iso(a.heartbeat_at),
        finished_at=iso(a.finished_at),
        outcome=a.outcome,
        error=a.error,
    )


def _phase(job: Job) -> Phase | None:
    """What a running job's attempt does (simulating until its worker says otherwise)."""
    if job.status != JobStatus.running:
        return None
    phase = job.progress_phase
    return phase if phase in PHASES else SIMULATING
