"""The result file's shape (``GET /api/runs/{id}/result``), for the OpenAPI document.

The route serves the stored JSON bytes as they are (:meth:`sim.result.RunResult.to_json`); these
models describe them, and the series' fields are generated from ``sim.result``'s tables so the
two cannot drift. A test validates a real result against :class:`ResultFile`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from app.schemas.run_config import RunConfigIn
from sim.result import OUTCOMES, SERIES_SCALARS, SERIES_VECTORS, series_unit

Scalars = list[float | None]
Vectors = list[list[float | None]]

Series = create_model(  # type: ignore[call-overload]
    "Series",
    # a field's later beams add theta3_rad, omega3_rad_s, contact3_point_m, ... (beam_series)
    __config__=ConfigDict(extra="allow"),
    **{
        name: (Scalars, Field(description=f"({series_unit(name)}) one value per sample"))
        for name in SERIES_SCALARS
    },
    **{
        name: (
            Vectors,
            Field(description=f"({series_unit(name)}) [x, y, z] per sample, world frame"),
        )
        for name in SERIES_VECTORS
    },
)
Series.__doc__ = "The time series, sampled at the config's record_hz; null where undefined."


class EnergyOut(BaseModel):
    """Eq 8: the work of each actuator, mJ, and the total split at the protocol's phases."""

    total_mj: float
    by_actuator_mj: dict[Literal["x", "roll", "pitch"], float]
    by_phase_mj: dict[str, float] | None
    by_row_mj: list[float] | None = Field(None, description="the total split by row of beams")


class ResultFile(BaseModel):
    """One run's result (docs/api.md#the-result-file)."""

    model_config = ConfigDict(extra="forbid")

    schema_version: int = Field(description="the result schema's version")
    run_id: str | None = Field(description="the run's id (null when run outside the service)")
    created_at: str | None = Field(description="when the service accepted the run (ISO 8601)")
    config: RunConfigIn
    versions: dict[str, str] = Field(description="source revision, packages, platform")
    outcome: Literal[OUTCOMES]  # type: ignore[valid-type]
    reason: str
    energy: EnergyOut
    estimate: dict[str, Any] | None = Field(description="the sensed stiffness (eqs 3-5)")
    classification: dict[str, str] | None
    mode: str | None = Field(description="the mode chosen: pitch or roll")
    plan: dict[str, Any] | None = Field(description="the planned path on the landscape (eq 6)")
    rows: list[dict[str, Any]] | None = Field(
        None,
        description="per row of beams: its beams, energy, mode, estimate, classification, plan",
    )
    summary: dict[str, Any] = Field(description="scalar figures, as in the run listing")
    extras: dict[str, Any] = Field(description="strategy-specific figures")
    series: Series  # type: ignore[valid-type]
    wall_s: float = Field(description="wall time of the run, s")
