"""A run's rows of beams as the viewer draws them, and which row the body is at.

A field (docs/model.md#beam-fields) is a sequence of rows, each a pair of beams hinged at its own
world X; while the body is at a row (from ``sim.protocol.START_X`` before its hinges on, as
``sim.field.row_at`` says) that row is the one being sensed and crossed, and its estimate, mode and
plan are the row's own, the plan's X measured from the row's hinges. The paper's run is the field
of one row at X = 0, whose figures are the result's top-level ones.

Pure functions over the result JSON and numpy arrays (no viser).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.viewer.landscape_source import plan_path, run_stiffness
from planner.params import BeamParams
from sim.config import RunConfig
from sim.field import field_rows, row_at
from sim.protocol import START_X


@dataclass(frozen=True, eq=False)
class FieldRow:
    """One row as the viewer shows it: where its beams stand (world frame), their stiffness, and
    what the run made of the row (the estimate, the mode, the plan in the row's frame, the
    energy spent there); None where the run did not give it."""

    index: int
    hinge_x: float
    offset_y: float
    gap: float
    k1: float
    k2: float
    estimate: tuple[float, float] | None = None
    mode: str | None = None
    plan: np.ndarray | None = None  # (M, 3) rows of (X from the row's hinges m, alpha, beta rad)
    energy_mj: float | None = None

    def beams(self, template: BeamParams | None = None) -> BeamParams:
        """The row's beams in the world frame (hinges at ``hinge_x``), the rest as ``template``
        (None: the paper's)."""
        return dataclasses.replace(
            template or BeamParams(),
            k1=self.k1,
            k2=self.k2,
            gap=self.gap,
            offset_y=self.offset_y,
            hinge_x=self.hinge_x,
        )

    def landscape_beams(self) -> BeamParams | None:
        """The row's beams in its own frame (hinges at X = 0) for the planner's grid, or None
        when their geometry is the paper's (the grid every one-row run is drawn on)."""
        default = BeamParams()
        if self.gap == default.gap and self.offset_y == default.offset_y:
            return None
        return dataclasses.replace(default, gap=self.gap, offset_y=self.offset_y)

    def stiffness(self) -> tuple[float, float, str]:
        """(k1, k2, label): the row's estimate when the strategy made one, else the truth."""
        if self.estimate is not None:
            return (*self.estimate, "estimated")
        return (self.k1, self.k2, "true")


def _float(value: Any) -> float | None:
    return None if value is None else float(value)


def _row(data: dict[str, Any]) -> FieldRow:
    estimate = data.get("estimate") or {}
    k1_hat, k2_hat = estimate.get("k1"), estimate.get("k2")
    return FieldRow(
        index=int(data["index"]),
        hinge_x=float(data["hinge_x_m"]),
        offset_y=float(data.get("offset_y_m") or 0.0),
        gap=float(data["gap_m"]),
        k1=float(data["k1"]),
        k2=float(data["k2"]),
        estimate=None if k1_hat is None or k2_hat is None else (float(k1_hat), float(k2_hat)),
        mode=data.get("mode"),
        plan=plan_path(data),
        energy_mj=_float(data.get("energy_mj")),
    )


def config_rows(config: dict[str, Any] | None) -> tuple[FieldRow, ...]:
    """The rows a run's config lays out (``sim.field.field_rows``), before the run says
    anything about them (a live run)."""
    rows = field_rows(RunConfig.from_dict(config or {}))
    return tuple(
        FieldRow(
            index=i,
            hinge_x=r.hinge_x,
            offset_y=r.offset_y,
            gap=r.gap,
            k1=r.k1,
            k2=r.k2,
        )
        for i, r in enumerate(rows)
    )


def result_rows(result: dict[str, Any]) -> tuple[FieldRow, ...]:
    """The rows of a stored result (``result["rows"]``, schema 2), or without them (a live run)
    the rows its config's ``field`` lays out. One row (the paper's run, or a result without
    ``rows``) is described by the result's top level: its configured beams, its estimate, mode
    and plan, as the viewer has always read them."""
    rows = result.get("rows") or []
    if len(rows) > 1:
        return tuple(_row(r) for r in rows)
    config = result.get("config") or {}
    if not rows and config.get("field"):
        laid_out = config_rows({"field": config["field"]})
        if len(laid_out) > 1:
            return laid_out
    beams = config.get("beams") or {}
    default = BeamParams()
    stiffness = run_stiffness(result)
    estimated = stiffness is not None and stiffness[2] == "estimated"
    energy = (result.get("energy") or {}).get("total_mj")
    return (
        FieldRow(
            index=0,
            hinge_x=0.0,
            offset_y=float(beams.get("offset_y") or 0.0),
            gap=float(beams.get("gap") or default.gap),
            k1=float(beams.get("k1", default.k1)),
            k2=float(beams.get("k2", default.k2)),
            estimate=(stiffness[0], stiffness[1]) if estimated and stiffness else None,
            mode=result.get("mode"),
            plan=plan_path(result),
            energy_mj=_float(energy),
        ),
    )


def row_of(rows: Sequence[FieldRow], x: float) -> int:
    """The row the body at world ``x`` is at: the last whose start (``START_X`` before its
    hinges) it has reached; the first row before that, and for a non-finite ``x``."""
    if not np.isfinite(x):
        return 0
    return row_at([r.hinge_x for r in rows], x)


def rows_of(rows: Sequence[FieldRow], x: np.ndarray) -> np.ndarray:
    """:func:`row_of` for each of the (N,) positions ``x``, as (N,) ints."""
    starts = np.array([r.hinge_x for r in rows[1:]]) + START_X
    x = np.nan_to_num(np.asarray(x, dtype=float), nan=-np.inf)
    return np.searchsorted(starts, x, side="right").astype(int)


def row_entries(rows: Sequence[FieldRow], t: np.ndarray, x: np.ndarray) -> tuple[float, ...]:
    """When the body first reaches each row after the first: (len(rows) - 1) times at most, s,
    from the (N,) sample times ``t`` and positions ``x``; a row never reached has none."""
    at = rows_of(rows, x)
    times = []
    for r in range(1, len(rows)):
        reached = np.flatnonzero(at >= r)
        if len(reached):
            times.append(float(np.asarray(t)[reached[0]]))
    return tuple(times)


def row_label(row: FieldRow, n_rows: int) -> str:
    """One line naming the row being crossed: its index, true k, estimate and mode."""
    parts = [f"row {row.index + 1} of {n_rows}", f"k = {row.k1:.3g}, {row.k2:.3g} N m/rad"]
    if row.estimate is not None:
        parts.append(f"estimate {row.estimate[0]:.3g}, {row.estimate[1]:.3g}")
    parts.append(f"mode {row.mode or '-'}")
    return " · ".join(parts)
