"""Sweep schemas: a grid over a base config, an explicit list of configs, or a named study."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    model_validator,
)

from app.models import JobStatus
from app.schemas.common import PageLinks
from app.schemas.run_config import RunConfigIn

HARD_MAX_RUNS = 100_000  # schema-level ceiling; Settings.max_sweep_runs is the working cap
GridValue = StrictBool | StrictInt | StrictFloat | StrictStr


class SweepCreate(BaseModel):
    """Exactly one of: ``grid`` (with an optional ``base``), ``configs``, or ``study``."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"base": {"strategy": "push"}, "grid": {"beams.k1": [0.05, 0.2], "seed": [0, 1]}},
                {"configs": [{"strategy": "push"}, {"strategy": "push_limited"}]},
                {"study": "table1"},
            ]
        },
    )

    name: Annotated[str, Field(max_length=200)] | None = None
    base: RunConfigIn | None = None
    grid: (
        dict[
            Annotated[str, Field(max_length=100)],
            Annotated[list[GridValue], Field(min_length=1, max_length=HARD_MAX_RUNS)],
        ]
        | None
    ) = Field(None, description="dotted config path -> values; the runs are the product")
    configs: Annotated[list[RunConfigIn], Field(min_length=1, max_length=HARD_MAX_RUNS)] | None = (
        None
    )
    study: Annotated[str, Field(max_length=100)] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> SweepCreate:
        given = [k for k in ("grid", "configs", "study") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                f"give exactly one of grid, configs or study; got {given or 'none of them'}"
            )
        if self.base is not None and self.grid is None:
            raise ValueError("base is only used with grid")
        if self.grid is not None and len(self.grid) == 0:
            raise ValueError("grid needs at least one parameter")
        return self

    @property
    def kind(self) -> Literal["grid", "list", "study"]:
        return "grid" if self.grid is not None else "list" if self.configs is not None else "study"


class SweepLinks(BaseModel):
    self: str
    progress: str
    csv: str
    plot: str
    runs: str
    cancel: str


class SweepAccepted(BaseModel):
    id: str
    n_runs: int
    run_ids: list[str]
    links: SweepLinks


class SweepProgress(BaseModel):
    done: int
    total: int
    fraction: float
    counts: dict[JobStatus, int]
    eta_s: float | None = Field(
        default=None,
        description="seconds until every run has ended, at the rate runs have ended since the "
        "sweep's first run started; null before a run has ended and once all have",
    )


class SweepSummary(BaseModel):
    """A sweep in the listing: what it is and how far it has got, without its table."""

    id: str
    name: str | None
    kind: str
    created_at: datetime
    n_runs: int
    varied: list[str] = Field(description="config paths that vary across the runs")
    progress: SweepProgress
    links: SweepLinks


class SweepPublic(SweepSummary):
    """A sweep with its aggregate table (``GET /api/sweeps/{id}``)."""

    columns: list[str]
    table: list[dict[str, Any]] = Field(description="one row per run, in sweep order")


class SweepsPublic(BaseModel):
    data: list[SweepSummary]
    count: int = Field(description="sweeps over all pages")
    limit: int
    offset: int
    links: PageLinks
