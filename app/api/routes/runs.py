"""/api/runs: submit, list, inspect, download, cancel."""

from __future__ import annotations

import gzip
import hashlib
import json
from collections.abc import Callable
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query, Request, Response
from sqlalchemy.orm import Session

from app.api.deps import (
    ExecutorDep,
    IdempotencyKeyDep,
    ServicesDep,
    SessionDep,
    SettingsDep,
    WriterDep,
    WriteSessionDep,
)
from app.api.links import page_links, run_links
from app.api.present import run_public
from app.jobqueue import enqueue, request_cancel
from app.models import Job, JobStatus
from app.repository import idempotency
from app.repository import runs as runs_repo
from app.schemas.common import ERROR_RESPONSES
from app.schemas.results import ResultFile
from app.schemas.run_config import to_run_config
from app.schemas.runs import RunAccepted, RunCreate, RunPublic, RunsPublic
from sim import export
from sim.config import STRATEGIES
from sim.result import OUTCOMES, RunResult

IMMUTABLE = "public, max-age=31536000, immutable"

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
    digest = idempotency.request_digest(config)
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
    return RunsPublic(
        data=[run_public(j) for j in jobs],
        count=count,
        limit=limit,
        offset=offset,
        links=page_links(request, count=count, limit=limit, offset=offset),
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


def _stored_result(session: Session, run_id: str) -> bytes:
    """The run's gzip-compressed result JSON, or 404 / 409 saying why there is none."""
    job = _get_or_404(session, run_id)
    blob = runs_repo.result_gzip(session, run_id)
    if blob is None:
        why = {
            JobStatus.queued: "is queued",
            JobStatus.running: "is still running",
            JobStatus.cancelled: "was cancelled",
        }.get(job.status, f"ended {job.status.value} without a result ({job.error})")
        raise HTTPException(409, f"run {run_id} {why}; no result to download")
    return blob


def _immutable(
    request: Request, blob: bytes, variant: str, respond: Callable[[dict[str, str]], Response]
) -> Response:
    """A result and its exports never change: a validator from the stored bytes (weak, as the
    gzip and identity encodings are the same JSON) and a long max-age, so a repeated GET with
    ``If-None-Match`` is a 304 that builds nothing. ``respond(headers)`` builds the body."""
    etag = f'W/"{hashlib.sha256(blob).hexdigest()[:32]}-{variant}"'
    headers = {"ETag": etag, "Cache-Control": IMMUTABLE, "Vary": "Accept-Encoding"}
    if etag in {t.strip() for t in request.headers.get("if-none-match", "").split(",")}:
        return Response(status_code=304, headers=headers)
    return respond(headers)


def _attachment(run_id: str, suffix: str) -> str:
    return f'attachment; filename="beamsense-run-{run_id}{suffix}"'


RESULT_DOC: dict[int | str, dict[str, Any]] = {
    200: {"model": ResultFile, "description": "The result JSON"},
    304: {"description": "Not modified (If-None-Match matched the ETag)"},
}


@router.get("/{run_id}/result", response_class=Response, responses=RESULT_DOC)
def get_result(run_id: str, session: SessionDep, request: Request) -> Response:
    """The full result JSON as a download (served gzip-encoded to clients that accept it)."""
    blob = _stored_result(session, run_id)

    def respond(headers: dict[str, str]) -> Response:
        headers["Content-Disposition"] = _attachment(run_id, ".json")
        if "gzip" in request.headers.get("accept-encoding", ""):
            headers["Content-Encoding"] = "gzip"
            return Response(blob, media_type="application/json", headers=headers)
        return Response(gzip.decompress(blob), media_type="application/json", headers=headers)

    return _immutable(request, blob, "json", respond)


# format -> (file suffix, media type, builder); docs/api.md#exports
EXPORTS: dict[str, tuple[str, str, Callable[[RunResult], str | bytes]]] = {
    "series.csv": (".csv", "text/csv", export.series_csv),
    "series.npz": (".npz", "application/octet-stream", export.series_npz),
    "mjcf.zip": ("-mjcf.zip", "application/zip", export.mjcf_bundle),
}


def _export_route(name: str, description: str) -> None:
    suffix, media_type, build = EXPORTS[name]

    def get_export(run_id: str, session: SessionDep, request: Request) -> Response:
        blob = _stored_result(session, run_id)

        def respond(headers: dict[str, str]) -> Response:
            result = RunResult.from_json(json.loads(gzip.decompress(blob)))
            headers["Content-Disposition"] = _attachment(run_id, suffix)
            return Response(build(result), media_type=media_type, headers=headers)

        return _immutable(request, blob, name, respond)

    get_export.__doc__ = description
    router.add_api_route(
        f"/{{run_id}}/{name}",
        get_export,
        methods=["GET"],
        name=f"get_{name.replace('.', '_')}",
        response_class=Response,
        responses={
            200: {"content": {media_type: {}}, "description": description},
            304: {"description": "Not modified"},
        },
    )


_export_route(
    "series.csv",
    "The time series as CSV: one row per sample, one column per series (vectors as _x/_y/_z "
    "columns before the unit), units in the names, empty where undefined.",
)
_export_route(
    "series.npz",
    "The time series as a NumPy .npz: the result's series names (vectors (N, 3)) and `meta`, a "
    "JSON string with the run id, each series' unit and the config.",
)
_export_route(
    "mjcf.zip",
    "The run's MuJoCo model (model.xml, the trajectory as keyframes), trajectory.npz (t_s, qpos "
    "in the joints' order) and replay.py, for MuJoCo's viewer.",
)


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


@router.delete("/{run_id}", status_code=204, dependencies=[WriterDep])
def delete_run(run_id: str, session: WriteSessionDep, services: ServicesDep) -> Response:
    """Delete a run, its attempts and its result; a running run stops (its worker is fenced
    out). The freed space goes back to the file system."""
    with session.begin():
        if runs_repo.delete(session, [run_id]) == 0:
            raise HTTPException(404, f"no run with id {run_id!r}")
    services.db.reclaim()
    return Response(status_code=204)
