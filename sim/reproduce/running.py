"""Running a reproduction's studies: every run in a pool of processes, a progress bar, and each
:class:`sim.result.RunResult` turned into the :class:`RunRecord` the report reads."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import Any, TextIO, TypeVar

from sim.reproduce.records import (
    SERIES_FOR_PLOTS,
    Classification,
    EstimateRecord,
    OptimumRecord,
    RefinementRecord,
    RowRecord,
    RunRecord,
    RunSummary,
    Series,
)
from sim.result import RunResult
from sim.studies import Study, StudyRun

MAX_PLOTTED_SAMPLES = 1000  # per kept series; the plots need no more
UNOBSERVED = "unobserved"  # a beam's classification where it was never pushed (no k-hat)
T = TypeVar("T")


def record_result(run: StudyRun, result: RunResult, *, keep_series: bool) -> RunRecord:
    """What the report needs of one run's result, with the study's labels and config."""
    series = None
    if keep_series:
        step = max(1, len(result.series["t_s"]) // MAX_PLOTTED_SAMPLES)
        series = Series(
            **{name: tuple(result.series[name][::step].tolist()) for name in SERIES_FOR_PLOTS}
        )
    return RunRecord(
        labels=run.labels,
        config=run.config,
        outcome=result.outcome,
        reason=result.reason,
        energy=result.energy,
        estimate=None if result.estimate is None else EstimateRecord.from_json(result.estimate),
        classification=None
        if result.classification is None
        else _classification(result.classification),
        mode=result.mode,
        summary=RunSummary(**result.summary()),
        wall_s=result.wall_s,
        plan_cost_mj=None if not result.plan else result.plan.get("predicted_cost_mj"),
        series=series,
        optimum=_extra(result, "optimal", OptimumRecord.from_json),
        refinement=_extra(result, "refinement", RefinementRecord.from_json),
        rows=_rows(result) if run.config.field.rows or run.config.field.count else None,
    )


def _rows(result: RunResult) -> tuple[RowRecord, ...]:
    """Each row of a field run, as crossed (``RunResult.rows``)."""
    return tuple(
        RowRecord(
            k1=row["k1"],
            k2=row["k2"],
            reached=row["reached"],
            energy_mj=row["energy_mj"],
            mode=row["mode"],
            estimate=None if row["estimate"] is None else EstimateRecord.from_json(row["estimate"]),
            classification=None
            if row["classification"] is None
            else _classification(row["classification"]),
            optimum=None
            if not row["extras"] or row["extras"].get("optimal") is None
            else OptimumRecord.from_json(row["extras"]["optimal"]),
        )
        for row in result.rows or ()
    )


def _extra(result: RunResult, key: str, read: Callable[[Mapping[str, Any]], T]) -> T | None:
    """A strategy's extra figures (``RunResult.extras[key]``) as a record, if it has them."""
    value = result.extras.get(key)
    return None if value is None else read(value)


def _classification(labels: Mapping[str, Any]) -> Classification:
    """A strategy's classification (beam labels, and critical_stiffness as a float, although
    RunResult types the mapping as str to str); a beam it has no k-hat for is unobserved."""
    return Classification(
        labels.get("beam1", UNOBSERVED),
        labels.get("beam2", UNOBSERVED),
        float(labels["critical_stiffness"]),
    )


def run_one(run: StudyRun, keep_series: bool) -> RunRecord:
    """Simulate one run (in a worker process); a broken run is recorded as failed, never fatal
    to the reproduction."""
    from sim.run import simulate

    try:
        result = simulate(run.config)
    except Exception as e:
        return RunRecord(
            labels=run.labels,
            config=run.config,
            outcome="failed",
            reason=f"{type(e).__name__}: {e}",
        )
    return record_result(run, result, keep_series=keep_series)


class Progress:
    """A one-line progress bar on ``stream`` (a line per 10% when it is not a terminal).

    With the ``kinds`` of the runs (:func:`expected_cost`, one per run) and the ``workers``
    they share, the ETA is each kind's remaining runs times that kind's mean run time so far,
    over the workers: a reproduction runs its optimisations first, and one of them takes a
    hundred single simulations' time, so a rate over all runs would be far off. Runs of a kind
    none of which has ended yet are counted, not guessed ("+ N runs not yet timed"). Without
    kinds: elapsed time per run done, times the runs left."""

    WIDTH = 30

    def __init__(
        self,
        total: int,
        stream: TextIO = sys.stderr,
        *,
        kinds: Sequence[int] | None = None,
        workers: int = 1,
    ):
        self.total, self.done, self.stream = total, 0, stream
        self.start = time.perf_counter()
        self.tty = stream.isatty()
        self.last_decile = -1
        self.workers = max(1, workers)
        self.left: dict[int, int] = {}
        for kind in kinds or ():
            self.left[kind] = self.left.get(kind, 0) + 1
        self.timed: dict[int, tuple[float, int]] = {}  # per kind: run seconds so far, runs

    def eta(self, elapsed: float) -> str:
        if not self.left:
            return f"{elapsed / self.done * (self.total - self.done):4.0f} s"
        known = untimed = 0.0
        for kind, n in self.left.items():
            seconds, runs = self.timed.get(kind, (0.0, 0))
            if runs:
                known += n * seconds / runs
            else:
                untimed += n
        text = f"{known / self.workers:4.0f} s"
        return text + (f" + {untimed:.0f} runs not yet timed" if untimed else "")

    def step(self, label: str = "", *, kind: int | None = None, run_s: float | None = None) -> None:
        """One run has ended: of ``kind`` (if kinds were given), taking ``run_s`` s in its
        worker (None: unknown, e.g. it failed)."""
        self.done += 1
        if kind is not None and kind in self.left:
            self.left[kind] -= 1
            if run_s is not None:
                seconds, runs = self.timed.get(kind, (0.0, 0))
                self.timed[kind] = (seconds + run_s, runs + 1)
        elapsed = time.perf_counter() - self.start
        filled = round(self.WIDTH * self.done / max(self.total, 1))
        line = (
            f"[{'#' * filled}{'.' * (self.WIDTH - filled)}] {self.done}/{self.total} runs "
            f"{elapsed:5.1f} s elapsed, ETA {self.eta(elapsed)} {label}"
        )
        decile = 10 * self.done // max(self.total, 1)
        if self.tty:
            self.stream.write("\r" + line[:120].ljust(120))
            if self.done == self.total:
                self.stream.write("\n")
        elif decile != self.last_decile:
            self.stream.write(line + "\n")
        self.last_decile = decile
        self.stream.flush()


def expected_cost(run: StudyRun) -> int:
    """A rank of how long ``run`` takes: 2 for an optimal run (it may compute its optimum, many
    simulated traversals), 1 for force feedback's refined control (a short search at control
    start), 0 for a single simulation."""
    config = run.config
    if config.strategy == "optimal":
        return 2
    return int(config.strategy == "force_feedback" and config.control.tracker == "refined")


def run_studies(
    studies: Sequence[Study], *, workers: int, keep_series: frozenset[str] = frozenset()
) -> dict[str, tuple[RunRecord, ...]]:
    """Every run of ``studies`` across ``workers`` spawned processes; each study's records in its
    run order. Runs of the studies named in ``keep_series`` keep their (decimated) series. The
    longest runs are submitted first, so that none is left running alone at the end."""
    jobs = [(study.name, i, run) for study in studies for i, run in enumerate(study.runs)]
    jobs.sort(key=lambda job: -expected_cost(job[2]))  # stable: study order within a rank
    slots: dict[tuple[str, int], RunRecord] = {}
    progress = Progress(
        len(jobs), kinds=[expected_cost(run) for _, _, run in jobs], workers=workers
    )
    if jobs:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = {
                pool.submit(run_one, run, name in keep_series): (name, i, run)
                for name, i, run in jobs
            }
            for future in as_completed(futures):
                name, i, run = futures[future]
                slots[name, i] = record = future.result()
                progress.step(f"{name} {run.labels}", kind=expected_cost(run), run_s=record.wall_s)
    return {
        study.name: tuple(slots[study.name, i] for i in range(len(study.runs))) for study in studies
    }
