"""Run schemas: RunCreate (the run config), RunAccepted, RunPublic, RunsPublic."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, Field

from app.models import AttemptOutcome, JobStatus
from app.schemas.common import PageLinks
from app.schemas.run_config import RunConfigIn
from sim.hooks import Phase

RunCreate = RunConfigIn  # POST /api/runs takes the run config itself


class Links(BaseModel):
    self: str
    result: str
    cancel: str
    viewer: str
    csv: str = Field(description="the time series as CSV")
    npz: str = Field(description="the time series as NumPy .npz")
    mjcf: str = Field(description="the MuJoCo model and trajectory, a zip")


class RunAccepted(BaseModel):
    id: str
    status: JobStatus
    links: Links


class Progress(BaseModel):
    sim_time_s: float = Field(description="simulated time reached")
    time_limit_s: float
    fraction: float = Field(
        ge=0,
        le=1,
        description="how far the body is from its start (0) to past the beams (1); 1 once ended",
    )
    phase: Phase | None = Field(
        description=(
            "while running, what the attempt does: simulating, or stalled on the planner cache "
            "(waiting for another process's build of it, or building it itself); null otherwise"
        ),
    )
    message: str | None = Field(
        description=(
            "why the run is not simulating, e.g. 'waiting for the planner cache (geometry grid, "
            "built by the start-up warm-up)'; null while it simulates"
        ),
    )


class AttemptPublic(BaseModel):
    number: int
    worker: str
    started_at: datetime
    heartbeat_at: datetime
    finished_at: datetime | None
    outcome: AttemptOutcome
    error: str | None


class RunPublic(BaseModel):
    id: str
    status: JobStatus
    strategy: str
    pace: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    attempts: int = Field(description="attempts counted against max_attempts")
    max_attempts: int
    cancel_requested: bool
    progress: Progress
    error: str | None
    summary: dict[str, Any] | None
    sweep_id: str | None
    links: Links
    config: dict[str, Any] | None = None  # only on GET /api/runs/{id}
    attempt_history: list[AttemptPublic] | None = None  # only on GET /api/runs/{id}


class RunsPublic(BaseModel):
    data: list[RunPublic]
    count: int = Field(description="runs matching the filters, over all pages")
    limit: int
    offset: int
    links: PageLinks
