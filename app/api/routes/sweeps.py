"""/api/sweeps: a grid, a list of configs, or a named study; progress and the aggregate table."""

from __future__ import annotations

import csv
import io
import json
import time
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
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
from app.api.links import page_links, sweep_links
from app.models import TERMINAL, JobStatus, Sweep
from app.repository import idempotency
from app.repository import sweeps as sweeps_repo
from app.schemas.common import ERROR_RESPONSES, iso
from app.schemas.run_config import InvalidField
from app.schemas.sweeps import (
    SweepAccepted,
    SweepCreate,
    SweepProgress,
    SweepPublic,
    SweepsPublic,
    SweepSummary,
)
from app.sweep_plot import NUMERIC_Y, default_x, render_png
from app.sweep_spec import check_size, expand

router = APIRouter(prefix="/sweeps", tags=["sweeps"], responses=ERROR_RESPONSES)


async def sweep_within_cap(request: Request, settings: SettingsDep) -> None:
    """Count the runs on the parsed JSON (Starlette caches it for the body's validation) before
    the schema validates every config: FastAPI solves dependencies first, on the event loop,
    so the cap is cheap here and an oversized sweep costs nothing more."""
    try:
        body = await request.json()
    except ValueError:  # unparseable: the body's own validation says so
        return
    check_size(body, max_runs=settings.max_sweep_runs)


@router.post("", status_code=202, dependencies=[WriterDep, Depends(sweep_within_cap)])
def submit_sweep(
    body: SweepCreate,
    session: WriteSessionDep,
    settings: SettingsDep,
    executor: ExecutorDep,
    response: Response,
    idempotency_key: IdempotencyKeyDep = None,
) -> SweepAccepted:
    """Queue every run of a sweep (at most BEAMSENSE_MAX_SWEEP_RUNS)."""
    spec = body.model_dump(mode="json", exclude_unset=True)
    expanded = expand(body, max_runs=settings.max_sweep_runs)  # validate before taking the lock
    # The normalised sweep: its name and every run's full config, in order.
    digest = idempotency.request_digest({"name": body.name, "configs": expanded.configs})

    created: list[str] = []

    def create() -> str:
        sweep, ids = sweeps_repo.create(
            session,
            name=body.name,
            kind=body.kind,
            spec=spec,
            expanded=expanded,
            max_attempts=settings.max_attempts,
        )
        created.extend(ids)
        return sweep.id

    with session.begin():
        sweep_id, replayed = idempotency.create_once(
            session, "sweeps", key=idempotency_key, digest=digest, create=create
        )
        # a replay knows only the id
        run_ids = sweeps_repo.run_ids(session, sweep_id) if replayed else created
    if replayed:
        response.headers["Idempotent-Replayed"] = "true"
    executor.notify()
    response.headers["Location"] = f"/api/sweeps/{sweep_id}"
    return SweepAccepted(
        id=sweep_id, n_runs=len(run_ids), run_ids=run_ids, links=sweep_links(sweep_id)
    )


@router.get("")
def list_sweeps(
    session: SessionDep,
    request: Request,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=10_000_000)] = 0,
) -> SweepsPublic:
    """Sweeps, newest first, each with its progress (its table is at ``links.self``)."""
    sweeps, count = sweeps_repo.page(session, limit=limit, offset=offset)
    return SweepsPublic(
        data=_summaries(session, sweeps),
        count=count,
        limit=limit,
        offset=offset,
        links=page_links(request, count=count, limit=limit, offset=offset),
    )


def _sweep_or_404(session: Session, sweep_id: str) -> Sweep:
    sweep = sweeps_repo.get(session, sweep_id)
    if sweep is None:
        raise HTTPException(404, f"no sweep with id {sweep_id!r}")
    return sweep


def _summaries(session: Session, sweeps: list[Sweep]) -> list[SweepSummary]:
    """Each sweep with its progress, in two queries for all of them."""
    ids = [s.id for s in sweeps]
    counts, starts = sweeps_repo.counts_of(session, ids), sweeps_repo.first_starts(session, ids)
    now = time.time()
    return [_summary(s, counts[s.id], first_start=starts[s.id], now=now) for s in sweeps]


def _summary(
    sweep: Sweep, counts: dict[JobStatus, int], *, first_start: float | None, now: float
) -> SweepSummary:
    done = sum(n for s, n in counts.items() if s in TERMINAL)
    total = sweep.n_runs
    eta = sweeps_repo.eta_s(done=done, total=total, first_start=first_start, now=now)
    return SweepSummary(
        id=sweep.id,
        name=sweep.name,
        kind=sweep.kind,
        created_at=iso(sweep.created_at),
        n_runs=total,
        varied=json.loads(sweep.varied_json),
        progress=SweepProgress(
            done=done,
            total=total,
            fraction=done / total if total else 1.0,
            counts=counts,
            eta_s=eta,
        ),
        links=sweep_links(sweep.id),
    )


@router.get(
    "/{sweep_id}",
    response_model=SweepPublic,
    responses={200: {"content": {"text/csv": {}}, "description": "JSON, or CSV with ?format=csv"}},
)
def get_sweep(
    sweep_id: str, session: SessionDep, format: Literal["json", "csv"] = "json"
) -> SweepPublic | Response:
    """Progress and the aggregate table (one row per run); ``?format=csv`` for the table alone."""
    sweep = _sweep_or_404(session, sweep_id)
    # the progress first: the table is at least as new
    summary = None if format == "csv" else _summaries(session, [sweep])[0]
    columns = sweeps_repo.columns(sweep)
    table = sweeps_repo.table(session, sweep)
    if summary is None:
        return Response(
            _csv(columns, table),
            media_type="text/csv",
            headers={
                "Content-Disposition": f'attachment; filename="beamsense-sweep-{sweep_id}.csv"'
            },
        )
    return SweepPublic(
        **dict(summary),
        columns=columns,
        table=table,
    )


@router.get("/{sweep_id}/progress")
def sweep_progress(sweep_id: str, session: SessionDep) -> SweepSummary:
    """How far the sweep has got, without its table: what to poll while it runs (the table of a
    sweep of thousands of runs costs the service far more to build)."""
    sweep = _sweep_or_404(session, sweep_id)
    return _summaries(session, [sweep])[0]


@router.get(
    "/{sweep_id}/plot.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}, "description": "A PNG plot of the table"}},
)
def plot_sweep(
    sweep_id: str,
    session: SessionDep,
    # A Literal over sweep_plot's tuple: FastAPI validates and documents its values, which a
    # type checker cannot read from a variable.
    y: Literal[NUMERIC_Y] = "energy_mj",  # type: ignore[valid-type]
    x: Annotated[str | None, Query(max_length=100)] = None,
    group: Annotated[str, Query(max_length=100)] = "strategy",
) -> Response:
    """``y`` (default energy_mj) against ``x`` (default: the first numeric varied parameter),
    one line per value of ``group`` (default strategy)."""
    sweep = _sweep_or_404(session, sweep_id)
    columns = sweeps_repo.columns(sweep)
    table = sweeps_repo.table(session, sweep)
    x = x or default_x(json.loads(sweep.varied_json), table)
    for field, value in (("x", x), ("group", group)):
        if value not in columns:
            raise InvalidField(field, f"must be a column of the table {columns}, got {value!r}")
    title = f"sweep {sweep.name or sweep.id} ({sweep.n_runs} runs)"
    png = render_png(table, x=x, y=y, group=group, title=title)
    return Response(png, media_type="image/png")


@router.post("/{sweep_id}/cancel", status_code=202, dependencies=[WriterDep])
def cancel_sweep(sweep_id: str, session: WriteSessionDep) -> dict[str, int | str]:
    """Cancel the sweep's queued runs and stop its running ones."""
    with session.begin():
        _sweep_or_404(session, sweep_id)
        cancelled = sweeps_repo.cancel_queued(session, sweep_id)
    return {"id": sweep_id, "cancelled_queued": cancelled}


def _csv(columns: list[str], rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return out.getvalue()


@router.delete("/{sweep_id}", status_code=204, dependencies=[WriterDep])
def delete_sweep(sweep_id: str, session: WriteSessionDep, services: ServicesDep) -> Response:
    """Delete a sweep and all its runs (running ones stop); the space goes back as for a run."""
    with session.begin():
        _sweep_or_404(session, sweep_id)
        sweeps_repo.delete(session, sweep_id)
    services.db.reclaim()
    return Response(status_code=204)
