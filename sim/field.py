"""Beam fields (docs/model.md#beam-fields): the rows of beams a run crosses, in order.

A row is a pair of beams like the paper's (a :class:`planner.params.BeamParams`), hinged at
``hinge_x`` with its gap centred at ``offset_y``. Rows come from the config's ``field`` section: explicit rows, or ``count`` rows
whose beams' stiffnesses are drawn log-uniform in [k_min, k_max] (stem to stem, independently);
with neither, the ``beams`` section is the one row, at X = 0, and a run is the paper's.

Rows are at least ``ROW_SPACING_MIN`` apart, so a run is a sequence of one-row runs: while the
body is at row r (from ``START_X`` before its hinges on), everything a strategy sees is row r's,
in that row's frame (X from its hinges), and :func:`row_config` is the one-row config a
strategy for that row is made from.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.params import BeamParams
from sim.config import FieldConfig, RowConfig, RunConfig
from sim.protocol import START_X


def drawn_rows(field: FieldConfig, gap: float) -> tuple[RowConfig, ...]:
    """``field.count`` rows, each beam's k log-uniform in [k_min, k_max] from ``field.seed``."""
    rng = np.random.default_rng(field.seed)
    logk = rng.uniform(np.log(field.k_min), np.log(field.k_max), size=(field.count, 2))
    return tuple(
        RowConfig(k1=float(k1), k2=float(k2), gap=gap, spacing=field.spacing)
        for k1, k2 in np.exp(logk)
    )


def field_rows(config: RunConfig) -> tuple[BeamParams, ...]:
    """Every row's beams ``config`` crosses, in world frame: the first hinged at X = 0, each
    with the ``beams`` section's damping."""
    b = config.beams
    f = config.field
    rows = f.rows or (drawn_rows(f, b.gap) if f.count else ())
    if not rows:
        rows = (RowConfig(k1=b.k1, k2=b.k2, gap=b.gap, offset_y=b.offset_y),)
    hinges = np.concatenate([[0.0], np.cumsum([r.spacing for r in rows[:-1]])])
    return tuple(
        BeamParams(
            k1=r.k1, k2=r.k2, damping=b.damping, gap=r.gap, offset_y=r.offset_y, hinge_x=float(x)
        )
        for r, x in zip(rows, hinges, strict=True)
    )


def row_config(config: RunConfig, row: BeamParams) -> RunConfig:
    """The one-row config of ``row``: its beams in the ``beams`` section, no field; everything
    else (strategy, sensing, control, seed) the field's. X is the row's: hinges at 0."""
    return config.replace(
        beams={"k1": row.k1, "k2": row.k2, "gap": row.gap, "offset_y": row.offset_y},
        field=FieldConfig(),
    )


def row_at(hinges: Sequence[float], x: float, current: int = 0) -> int:
    """The row (of rows hinged at ``hinges``) the body at world ``x`` is at: the last whose
    start (``START_X`` before its hinges) it has reached, never going back before ``current``."""
    r = current
    while r + 1 < len(hinges) and x >= hinges[r + 1] + START_X:
        r += 1
    return r
