"""What a reproduction keeps: typed, frozen records of each run and of k0, and their JSON form
(``report.json``, docs/results.md).

A :class:`RunRecord` holds what the report needs of one :class:`sim.result.RunResult` plus the
study's labels and config (for an ``optimal`` run, the optimum it replays; for force feedback's
refined control, what the refinement chose; for a run across a beam field, each row's
:class:`RowRecord`); :class:`Measurements` holds every study's records, k0 and the roll
floor, which is everything the analysis, verdicts, plots and report read. ``to_json`` /
``from_json`` round-trip exactly, so the docs page can be rendered again from a stored report.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from planner.avoidance import RollFloor
from planner.critical import CriticalStiffness
from sim.config import RunConfig
from sim.result import Energy

LabelValue = str | int | float  # what varies between a study's runs (sim.studies.StudyRun)
SERIES_FOR_PLOTS = ("t_s", "contact_force_n", "pitch_rad", "roll_rad", "x_m")
PHASES = ("approach", "sensing_and_delay", "traversal")  # sim.result.Energy.by_phase_mj's keys


def phase_mj(energy: Energy | None, phase: str) -> float | None:
    """The energy a run spent in ``phase`` (one of ``PHASES``); None if it had no such phase."""
    if phase not in PHASES:
        raise ValueError(f"unknown phase {phase!r}; valid: {list(PHASES)}")
    return None if energy is None or energy.by_phase_mj is None else energy.by_phase_mj.get(phase)


def energy_from_json(data: Mapping[str, Any]) -> Energy:
    """:meth:`sim.result.Energy.to_dict`, read back."""
    by = data["by_actuator_mj"]
    return Energy(
        by["x"],
        by["roll"],
        by["pitch"],
        by_phase_mj=data["by_phase_mj"],
        by_row_mj=data.get("by_row_mj"),
    )


@dataclass(frozen=True)
class EstimateRecord:
    """The strategy's stiffness estimate (eq 3, docs/estimation.md); k None where a beam was
    never pushed, so its k is unobservable."""

    k1: float | None
    k2: float | None
    method: str
    residual: float
    samples: int
    solve_s: float
    sensing_time_used_s: float
    estimated_at_s: float
    relative_error: tuple[float | None, float | None]

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EstimateRecord:
        e1, e2 = data["relative_error"]
        fields = {f.name for f in dataclasses.fields(cls)} - {"relative_error"}
        return cls(**{name: data[name] for name in fields}, relative_error=(e1, e2))


@dataclass(frozen=True)
class Classification:
    """Each beam's label against the critical stiffness the strategy classified with."""

    beam1: str
    beam2: str
    critical_stiffness: float


@dataclass(frozen=True)
class RunSummary:
    """:meth:`sim.result.RunResult.summary`, field for field."""

    outcome: str
    reason: str
    energy_mj: float
    sim_time_s: float
    wall_s: float
    first_contact_s: float | None
    peak_contact_force_n: float
    peak_resistive_force_n: float
    pitch_min_deg: float
    pitch_max_deg: float
    roll_min_deg: float
    roll_max_deg: float
    final_x_m: float | None
    mode: str | None
    k1_hat: float | None
    k2_hat: float | None
    rows: int = 1
    row_modes: list[str | None] | None = None


@dataclass(frozen=True)
class Series:
    """The time series the plots draw, decimated; each a tuple of the same length."""

    t_s: tuple[float, ...]
    contact_force_n: tuple[float, ...]
    pitch_rad: tuple[float, ...]
    roll_rad: tuple[float, ...]
    x_m: tuple[float, ...]

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Series:
        return cls(**{name: tuple(data[name]) for name in SERIES_FOR_PLOTS})


@dataclass(frozen=True)
class CandidateRecord:
    """A candidate of the trajectory optimiser (docs/optimal.md): a strategy of the registry
    (``strategy``, with force feedback's ``tracker``) or a family controller (``family``); its
    energy and outcome, and its cost to the search (energy plus the infeasibility penalty)."""

    source: str
    family: str | None
    strategy: str | None
    tracker: str | None
    energy_mj: float
    cost_mj: float
    outcome: str

    @property
    def traversed(self) -> bool:
        return self.outcome == "traversed"

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> CandidateRecord:
        return cls(
            source=data["source"],
            family=data["family"],
            strategy=data["strategy"],
            tracker=data.get("tracker"),
            energy_mj=data["energy_mj"],
            cost_mj=data["cost_mj"],
            outcome=data["outcome"],
        )


@dataclass(frozen=True)
class OptimumRecord:
    """The optimum an ``optimal`` run replays (``sim.optimal.search.Optimum``): its problem
    (``free`` or ``after_sensing``), the best candidate, every incumbent strategy as run, and
    each family search's convergence as (evaluations so far, best cost so far in mJ)."""

    problem: str
    energy_mj: float
    best: CandidateRecord
    incumbents: tuple[CandidateRecord, ...]
    convergence: Mapping[str, tuple[tuple[int, float], ...]]
    evaluations: int
    wall_s: float

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> OptimumRecord:
        return cls(
            problem=data["problem"],
            energy_mj=data["energy_mj"],
            best=CandidateRecord.from_json(data["best"]),
            incumbents=tuple(CandidateRecord.from_json(c) for c in data["incumbents"]),
            convergence={
                family: tuple((int(n), float(cost)) for n, cost in trail)
                for family, trail in data["convergence"].items()
            },
            evaluations=data["evaluations"],
            wall_s=data["wall_s"],
        )

    def to_json(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["convergence"] = {f: [list(p) for p in t] for f, t in self.convergence.items()}
        return data


@dataclass(frozen=True)
class RefinementRecord:
    """Force feedback's refined control at control start (``sim.strategies.refinement``): what
    it chose and predicted, in its internal model with k-hat, from control start (mJ)."""

    chosen: str
    predicted_mj: float
    eq7_predicted_mj: float
    eq7_outcome: str
    evaluations: int
    wall_s: float

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RefinementRecord:
        return cls(**{f.name: data[f.name] for f in dataclasses.fields(cls)})


@dataclass(frozen=True)
class RowRecord:
    """One row of a run across a beam field (``sim.result.RunResult.rows``): its beams (N m/rad),
    whether the body reached it, the eq 8 energy spent from its start to the next row's (mJ),
    and what the row's strategy reported: the mode it crossed in, force feedback's estimate and
    its classification against the critical stiffness, the optimum an ``optimal`` row replays."""

    k1: float
    k2: float
    reached: bool
    energy_mj: float
    mode: str | None = None
    estimate: EstimateRecord | None = None
    classification: Classification | None = None
    optimum: OptimumRecord | None = None

    def to_json(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["optimum"] = None if self.optimum is None else self.optimum.to_json()
        return data

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RowRecord:
        estimate, classification = data.get("estimate"), data.get("classification")
        optimum = data.get("optimum")
        return cls(
            k1=data["k1"],
            k2=data["k2"],
            reached=data["reached"],
            energy_mj=data["energy_mj"],
            mode=data.get("mode"),
            estimate=None if estimate is None else EstimateRecord.from_json(estimate),
            classification=None if classification is None else Classification(**classification),
            optimum=None if optimum is None else OptimumRecord.from_json(optimum),
        )


@dataclass(frozen=True)
class RunRecord:
    """One run of a study: its labels and config, and what it produced (None where a failed
    run produced nothing)."""

    labels: Mapping[str, LabelValue]
    config: RunConfig
    outcome: str
    reason: str
    energy: Energy | None = None
    estimate: EstimateRecord | None = None
    classification: Classification | None = None
    mode: str | None = None
    summary: RunSummary | None = None
    wall_s: float | None = None
    plan_cost_mj: float | None = None  # the force-feedback plan's predicted cost
    series: Series | None = None
    optimum: OptimumRecord | None = None  # an optimal run's
    refinement: RefinementRecord | None = None  # force feedback's refined control's
    rows: tuple[RowRecord, ...] | None = None  # a beam field's, in the order crossed

    @property
    def traversed(self) -> bool:
        return self.outcome == "traversed"

    @property
    def energy_mj(self) -> float | None:
        return None if self.energy is None else self.energy.total_mj

    def label(self, key: str) -> LabelValue:
        try:
            return self.labels[key]
        except KeyError:
            raise KeyError(f"run has no label {key!r}; labels: {dict(self.labels)}") from None

    def number(self, key: str) -> float:
        """A numeric label (an int stays an int, so it prints as the study named it)."""
        value = self.label(key)
        if isinstance(value, str):
            raise TypeError(f"label {key!r} is not a number, got {value!r}")
        return value

    def text(self, key: str) -> str:
        value = self.label(key)
        if not isinstance(value, str):
            raise TypeError(f"label {key!r} is not a string, got {value!r}")
        return value

    def to_json(self) -> dict[str, Any]:
        def plain(record: Any) -> Any:
            return None if record is None else dataclasses.asdict(record)

        data: dict[str, Any] = {
            "outcome": self.outcome,
            "reason": self.reason,
            "energy": None if self.energy is None else self.energy.to_dict(),
            "estimate": plain(self.estimate),
            "classification": plain(self.classification),
            "mode": self.mode,
            "summary": plain(self.summary),
            "wall_s": self.wall_s,
            "plan_cost_mj": self.plan_cost_mj,
        }
        if self.series is not None:  # kept for the runs whose series are plotted only
            data["series"] = plain(self.series)
        if self.optimum is not None:  # written where present only, as the series
            data["optimum"] = self.optimum.to_json()
        if self.refinement is not None:
            data["refinement"] = plain(self.refinement)
        if self.rows is not None:
            data["rows"] = [row.to_json() for row in self.rows]
        data["labels"] = dict(self.labels)
        data["config"] = self.config.to_dict()
        return data

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RunRecord:
        def part(key: str, build: Any) -> Any:
            value = data.get(key)
            return None if value is None else build(value)

        return cls(
            labels=dict(data["labels"]),
            config=RunConfig.from_dict(data["config"]),
            outcome=data["outcome"],
            reason=data["reason"],
            energy=part("energy", energy_from_json),
            estimate=part("estimate", EstimateRecord.from_json),
            classification=part("classification", lambda d: Classification(**d)),
            mode=data.get("mode"),
            summary=part("summary", lambda d: RunSummary(**d)),
            wall_s=data.get("wall_s"),
            plan_cost_mj=data.get("plan_cost_mj"),
            series=part("series", Series.from_json),
            optimum=part("optimum", OptimumRecord.from_json),
            refinement=part("refinement", RefinementRecord.from_json),
            rows=part("rows", lambda rows: tuple(RowRecord.from_json(row) for row in rows)),
        )


@dataclass(frozen=True)
class K0Record:
    """Critical stiffness k0 (paper section 2.5, docs/landscape.md): the closed form and the
    landscape crossing on the paper's quasi-static cost, and the crossing on force feedback's
    damping-aware cost; N m/rad, costs in mJ at the crossing."""

    closed_form: float
    closed_form_height_m: float
    numeric: float
    pitch_cost_mj: float
    roll_cost_mj: float
    numeric_damping_aware: float
    damping_aware_cost_mj: float
    search_s: float  # the two searches' own time (zero when both came from the cache)
    wall_s: float

    @classmethod
    def from_critical(
        cls, quasi_static: CriticalStiffness, damping_aware: CriticalStiffness, *, wall_s: float
    ) -> K0Record:
        return cls(
            closed_form=quasi_static.closed_form,
            closed_form_height_m=quasi_static.closed_form_height,
            numeric=quasi_static.numeric,
            pitch_cost_mj=1e3 * quasi_static.pitch_cost,
            roll_cost_mj=1e3 * quasi_static.roll_cost,
            numeric_damping_aware=damping_aware.numeric,
            damping_aware_cost_mj=1e3 * damping_aware.roll_cost,
            search_s=quasi_static.solve_s + damping_aware.solve_s,
            wall_s=wall_s,
        )


T = TypeVar("T")


@dataclass(frozen=True)
class ComputedStudy(Generic[T]):
    """A study that is a computation rather than a set of runs (k0): how to compute its record
    and its JSON form (``report.json`` keeps it under ``name``). The registry is
    :data:`sim.reproduce.computed.COMPUTED`."""

    name: str
    compute: Callable[[], T]
    to_json: Callable[[T], dict[str, Any]]
    from_json: Callable[[Mapping[str, Any]], T]


@dataclass(frozen=True)
class Measurements:
    """Everything a reproduction measured: each study's records in the study's run order, the
    computed studies' records by name, and the roll floor the energy of the stiff-beam runs is
    read against."""

    results: Mapping[str, tuple[RunRecord, ...]]
    roll_floor: RollFloor
    computed: Mapping[str, Any] = field(default_factory=dict)

    def value(self, study: ComputedStudy[T]) -> T | None:
        """What ``study`` computed; None if it was not asked for."""
        return self.computed.get(study.name)

    def has(self, study: str) -> bool:
        return study in self.results

    def records(self, study: str) -> tuple[RunRecord, ...]:
        """The study's records; empty if it was not run."""
        return self.results.get(study, ())

    def find(self, study: str, **labels: LabelValue) -> RunRecord | None:
        """The study's record whose labels are exactly ``labels``, or None."""
        return next((r for r in self.records(study) if r.labels == labels), None)

    def failed(self) -> list[tuple[str, RunRecord]]:
        """(study, record) of every run that failed (an exception, not a stuck robot)."""
        return [(n, r) for n, recs in self.results.items() for r in recs if r.outcome == "failed"]
