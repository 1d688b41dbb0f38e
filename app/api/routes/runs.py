"""/api/runs: submit, list, inspect, download, cancel."""

from __future__ import annotations

import gzip
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query, Request, Response
from sqlalchemy.orm import Session

from app.api.deps import (
    ExecutorDep,
    IdempotencyKeyDep,
    SessionDep,
    SettingsDep,
    WriterDep,
    WriteSessionDep,
)
from app.api.links import run_links
from app.api.present import run_public
from app.jobqueue import enqueue, request_cancel
from app.models import Job, JobStatus
from app.repository import idempotency
from app.repository import runs as runs_repo
from app.schemas.common import ERROR_RESPONSES
from app.schemas.run_config import to_run_config
from app.schemas.runs import PageLinks, RunAccepted, RunCreate, RunPublic, RunsPublic
from sim.config import STRATEGIES
from sim.result import OUTCOMES

router = APIRouter(prefix="/runs", tags=["runs"], responses=ERROR_RESPONSES)


@router.post("", status_code=202, dependencies=[WriterDep])
def submit_run(
    body: RunCreate,
    session: WriteSessionDep,
    settings: SettingsDep,
    executor: ExecutorDep,
    response: Response,
    idempotency_key: IdempotencyKeyDep = None,
) -> RunAccepted:
    """Queue one simulation. Every field is optional (the paper's defaults)."""
    config = to_run_config(body).to_dict()
    digest = idempotency.request_digest(body.model_dump(mode="json", exclude_unset=True))
    with session.begin():
        run_id, replayed = idempotency.create_once(
            session,
            "runs",
            key=idempotency_key,
            digest=digest,
            create=lambda: enqueue(session, [config], max_attempts=settings.max_attempts)[0],
        )
        job = runs_repo.get(session, run_id) if replayed else None
        status = job.status if job else JobStatus.queued
    if replayed:
        response.headers["Idempotent-Replayed"] = "true"
    executor.notify()
    response.headers["Location"] = f"/api/runs/{run_id}"
    return RunAccepted(id=run_id, status=status, links=run_links(run_id))


@router.get("", response_model_exclude={"data": {"__all__": {"config", "attempt_history"}}})
def list_runs(
    session: SessionDep,
    request: Request,
    status: JobStatus | None = None,
    # Literals over the tuples of sim: FastAPI validates and documents their values, which a
    # type checker cannot read from a variable.
    strategy: Literal[STRATEGIES] | None = None,  # type: ignore[valid-type]
    outcome: Literal[OUTCOMES] | None = None,  # type: ignore[valid-type]
    sweep_id: Annotated[str | None, Query(max_length=32)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
) -> RunsPublic:
    """Runs, newest first, filtered by status, strategy, outcome or sweep."""
    f = runs_repo.RunFilter(status=status, strategy=strategy, outcome=outcome, sweep_id=sweep_id)
    jobs, count = runs_repo.page(session, f, limit=limit, offset=offset)

    def at(new_offset: int) -> str:
        return str(request.url.include_query_params(offset=new_offset, limit=limit))

    return RunsPublic(
        data=[run_public(j) for j in jobs],
        count=count,
        limit=limit,
        offset=offset,
        links=PageLinks(
            next=at(offset + limit) if offset + limit < count else None,
            prev=at(max(0, offset - limit)) if offset > 0 else None,
        ),
    )


def _get_or_404(session: Session, run_id: str) -> Job:
    job = runs_repo.get(session, run_id)
    if job is None:
        raise HTTPException(404, f"no run with id {run_id!r}")
    return job


@router.get("/{run_id}")
def get_run(run_id: str, session: SessionDep) -> RunPublic:
    """Status, attempts (with their workers), progress (simulated time reached) and summary."""
    job = _get_or_404(session, run_id)
    return run_public(job, attempts=runs_repo.attempts(session, run_id))


@router.get(
    "/{run_id}/result",
    response_class=Response,
    responses={200: {"content": {"application/json": {}}, "description": "The result JSON"}},
)
def get_result(run_id: str, session: SessionDep, request: Request) -> Response:
    """The full result JSON as a download (served gzip-encoded to clients that accept it)."""
    job = _get_or_404(session, run_id)
    blob = runs_repo.result_gzip(session, run_id)
    if blob is None:
        why = {
            JobStatus.queued: "is queued",
            JobStatus.running: "is still running",
            JobStatus.cancelled: "was cancelled",
        }.get(job.status, f"ended {job.status.value} without a result ({job.error})")
        raise HTTPException(409, f"run {run_id} {why}; no result to download")
    headers = {
        "Content-Disposition": f'attachment; filename="beamsense-run-{run_id}.json"',
        "Vary": "Accept-Encoding",
    }
    if "gzip" in request.headers.get("accept-encoding", ""):
        headers["Content-Encoding"] = "gzip"
        return Response(blob, media_type="application/json", headers=headers)
    return Response(gzip.decompress(blob), media_type="application/json", headers=headers)


@router.post("/{run_id}/cancel", status_code=202, dependencies=[WriterDep])
def cancel_run(run_id: str, session: WriteSessionDep) -> RunPublic:
    """Cancel a queued run at once, or stop a running one (its worker polls the flag)."""
    with session.begin():
        status = request_cancel(session, run_id)
        if status is None:
            raise HTTPException(404, f"no run with id {run_id!r}")
        if status.terminal and status != JobStatus.cancelled:
            raise HTTPException(409, f"run {run_id} already {status.value}; nothing to cancel")
        job = _get_or_404(session, run_id)
        return run_public(job)
