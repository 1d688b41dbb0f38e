"""Pure functions from typed run records to the report's tables: estimation errors per condition
(tables 1-3, figure 6), table 4 per strategy and beam type, the fixed and adaptive sensing
windows side by side, figure 8's points, the stiffness sweep's grid. No I/O, no verdicts."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from planner.params import BeamParams, critical_stiffness_closed_form
from sim.reproduce.records import RunRecord
from sim.studies import TABLE4_BEAMS, TABLE4_STRATEGIES

ESTIMATE_TOLERANCE = 0.05  # a k estimate "within 5%" (paper section 3.2.1)


def nanmean(values: Iterable[float | None]) -> float:
    """Mean over the finite values (None counts as NaN); NaN when there are none."""
    a = np.asarray(list(values), dtype=float)
    return float(np.nanmean(a)) if np.any(np.isfinite(a)) else math.nan


def relative_errors(record: RunRecord) -> tuple[float, float]:
    """|k-hat - k| / k per beam; NaN where the run has no (finite) estimate of that beam."""
    est, beams = record.estimate, record.config.beams
    k1, k2 = (None, None) if est is None else (est.k1, est.k2)
    return _relative_error(k1, beams.k1), _relative_error(k2, beams.k2)


def _relative_error(k: float | None, truth: float) -> float:
    return abs(k - truth) / truth if k is not None and math.isfinite(k) else math.nan


def _errors(records: Sequence[RunRecord]) -> np.ndarray:
    """(n, 2) relative errors of k1 and k2 per record."""
    return np.array([relative_errors(r) for r in records], dtype=float).reshape(-1, 2)


@dataclass(frozen=True)
class EstimationRow:
    """One condition of an estimation study: means over its trials; errors in %."""

    value: float  # the condition as labelled, e.g. 2.0 (Hz) for frequency_hz, 25 (ms)
    trials: int
    k1: float
    e1_pct: float
    k2: float
    e2_pct: float
    mean_err_pct: float  # (e1 + e2) / 2 per trial, averaged (figure 6)
    mean_err_sd_pct: float
    sum_err_pct: float  # e1 + e2 (table 3)
    traversed: int
    sensing_used_ms: float


def estimation_table(records: Sequence[RunRecord], key: str) -> list[EstimationRow]:
    """A row per value of the label ``key``, in increasing order."""
    rows = []
    for value in sorted({r.number(key) for r in records}):
        group = [r for r in records if r.number(key) == value]
        errs = _errors(group)
        mean_err = np.nanmean(errs, axis=1)
        rows.append(
            EstimationRow(
                value=value,
                trials=len(group),
                k1=nanmean(r.estimate.k1 if r.estimate else None for r in group),
                e1_pct=100 * nanmean(errs[:, 0]),
                k2=nanmean(r.estimate.k2 if r.estimate else None for r in group),
                e2_pct=100 * nanmean(errs[:, 1]),
                mean_err_pct=100 * nanmean(mean_err),
                mean_err_sd_pct=100 * float(np.nanstd(mean_err)),
                sum_err_pct=100 * (nanmean(errs[:, 0]) + nanmean(errs[:, 1])),
                traversed=sum(r.traversed for r in group),
                sensing_used_ms=1e3
                * nanmean(r.estimate.sensing_time_used_s if r.estimate else None for r in group),
            )
        )
    return rows


@dataclass(frozen=True)
class EstimateShare:
    """Of ``count`` k estimates (two per run), the share within ``ESTIMATE_TOLERANCE``."""

    within: float  # fraction in [0, 1]
    count: int
    runs: int


def estimates_within(records: Sequence[RunRecord]) -> EstimateShare:
    """An unobservable k (a beam never pushed) counts as a miss."""
    errs = _errors(records).ravel()
    within = float(np.mean(errs < ESTIMATE_TOLERANCE)) if errs.size else math.nan
    return EstimateShare(within=within, count=errs.size, runs=len(records))


@dataclass(frozen=True)
class WindowStats:
    """Over the k estimates of a set of runs (percent of them): within 5%, unobservable (a beam
    never pushed), the mean error of the observed ones; and the mean sensing time used."""

    estimates: int
    within_pct: float
    unobserved_pct: float
    mean_err_pct: float
    used_ms: float


def window_stats(records: Sequence[RunRecord]) -> WindowStats:
    errs = _errors(records).ravel()
    used = [r.estimate.sensing_time_used_s if r.estimate else None for r in records]
    return WindowStats(
        estimates=errs.size,
        within_pct=100 * float(np.mean(errs < ESTIMATE_TOLERANCE)) if errs.size else math.nan,
        unobserved_pct=100 * float(np.mean(np.isnan(errs))) if errs.size else math.nan,
        mean_err_pct=100 * float(np.nanmean(errs)) if np.isfinite(errs).any() else math.nan,
        used_ms=1e3 * float(np.nanmean(np.array(used, dtype=float))) if used else math.nan,
    )


Condition = tuple[float, float]  # (oscillation frequency Hz, lateral amplitude mm)


def oscillation_condition(record: RunRecord) -> Condition:
    osc = record.config.oscillation
    return (osc.frequency_hz, osc.lateral_amplitude_mm)


@dataclass(frozen=True)
class WindowComparison:
    """One condition (None: all of them) with the fixed window's stats, if it was run with the
    fixed window, beside the adaptive window's."""

    condition: Condition | None
    fixed: WindowStats | None
    adaptive: WindowStats


def window_comparison(
    fixed_runs: Sequence[RunRecord], adaptive_runs: Sequence[RunRecord]
) -> list[WindowComparison]:
    """Per condition of ``adaptive_runs``, then over all of them. A fixed-window run shared by
    two studies (the same condition and seed) counts once."""
    fixed = list({(oscillation_condition(r), r.config.seed): r for r in fixed_runs}.values())
    conditions = sorted({oscillation_condition(r) for r in adaptive_runs})
    out = []
    for key in [*conditions, None]:
        a = [r for r in adaptive_runs if key is None or oscillation_condition(r) == key]
        f = [
            r
            for r in fixed
            if (key is None and oscillation_condition(r) in conditions)
            or oscillation_condition(r) == key
        ]
        out.append(WindowComparison(key, window_stats(f) if f else None, window_stats(a)))
    return out


@dataclass(frozen=True)
class Table4Cell:
    """One strategy on one beam type: the energy (None if the run failed) and how it ended;
    every field None where it was not run."""

    energy_mj: float | None = None
    outcome: str | None = None
    mode: str | None = None
    reason: str | None = None


NOT_RUN = Table4Cell()


@dataclass(frozen=True)
class Table4Row:
    strategy: str
    cells: Mapping[str, Table4Cell]  # by beam type, "stiff" / "flimsy"

    def cell(self, beams: str) -> Table4Cell:
        return self.cells.get(beams, NOT_RUN)


TABLE4_BEAM_TYPES = tuple(name for name, _ in TABLE4_BEAMS)


def table4_rows(records: Sequence[RunRecord]) -> list[Table4Row]:
    """A row per strategy of table 4 in the paper's order, a cell per beam type it was run on."""
    rows = []
    for strategy in TABLE4_STRATEGIES:
        cells = {
            r.text("beams"): Table4Cell(r.energy_mj, r.outcome, r.mode, r.reason)
            for r in records
            if r.text("strategy") == strategy
        }
        rows.append(Table4Row(strategy, cells))
    return rows


def table4(records: Sequence[RunRecord]) -> dict[str, Table4Row]:
    """:func:`table4_rows` by strategy."""
    return {row.strategy: row for row in table4_rows(records)}


@dataclass(frozen=True)
class DelayPoint:
    """Figure 8: one sensorimotor delay, its energy (NaN if the run failed) and outcome."""

    delay_ms: float  # as labelled (an int)
    energy_mj: float
    outcome: str


def delay_points(records: Sequence[RunRecord], delays_ms: Iterable[int]) -> list[DelayPoint]:
    """The runs at ``delays_ms``, by increasing delay."""
    wanted = set(delays_ms)
    points = [
        DelayPoint(
            r.number("delay_ms"), math.nan if r.energy_mj is None else r.energy_mj, r.outcome
        )
        for r in records
        if r.number("delay_ms") in wanted
    ]
    return sorted(points, key=lambda p: (p.delay_ms, p.energy_mj, p.outcome))


@dataclass(frozen=True)
class SweepGrid:
    """The stiffness sweep: strategies (in run order) by k (increasing), a record per cell."""

    strategies: tuple[str, ...]
    ks: tuple[float, ...]
    cells: Mapping[tuple[str, float], RunRecord]

    def cell(self, strategy: str, k: float) -> RunRecord | None:
        return self.cells.get((strategy, k))


def sweep_grid(records: Sequence[RunRecord]) -> SweepGrid:
    return SweepGrid(
        strategies=tuple(dict.fromkeys(r.text("strategy") for r in records)),
        ks=tuple(sorted({r.number("k") for r in records})),
        cells={(r.text("strategy"), r.number("k")): r for r in records},
    )


def closed_form_height_for(k0: float, *, beams: BeamParams | None = None) -> float | None:
    """The height H (m) at which the paper's closed form (section 2.5,
    :func:`planner.params.critical_stiffness_closed_form`) gives ``k0``; None if no H in (0, L)
    does."""
    beams = beams or BeamParams()
    length = beams.length
    low, high = 1e-9 * length, (1 - 1e-9) * length

    def gap(h: float) -> float:
        return critical_stiffness_closed_form(beams=beams, height=h) - k0

    if gap(low) * gap(high) > 0:
        return None
    return float(brentq(gap, low, high, xtol=1e-9))
