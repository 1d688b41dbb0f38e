"""Pure functions from the optimal study's records (:func:`sim.studies.optimal_conditions`) to its
rows: per condition, every strategy's run, the optimiser's two optima (docs/optimal.md) and what
follows from them: the best fixed choice, force feedback's saving against it, the optimum's
saving, the price of the sensing protocol and how far force feedback is from the least it could
spend. No I/O, no verdicts."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from sim.config import OPTIMAL_PROBLEMS, RunConfig
from sim.reproduce.records import CandidateRecord, RunRecord
from sim.studies import OPTIMAL_STRATEGIES, OptimalCondition

FIXED_CHOICES = ("push", "avoid")  # the strategies a robot that cannot sense picks one of
TRACKERS = ("eq7", "refined")  # force feedback's controllers (eq7: the paper's, section 2.7)
PROBLEMS = OPTIMAL_PROBLEMS  # the optimiser's problems


def strategy_label(strategy: str, setting: str | None = None) -> str:
    """The study's label of ``strategy`` with its tracker or problem (``OPTIMAL_STRATEGIES``)."""
    for label, name, value in OPTIMAL_STRATEGIES:
        if name == strategy and value == setting:
            return label
    raise ValueError(f"no run of {strategy!r} with {setting!r} in the optimal study")


FORCE_FEEDBACK = {tracker: strategy_label("force_feedback", tracker) for tracker in TRACKERS}
OPTIMUM = {problem: strategy_label("optimal", problem) for problem in PROBLEMS}
STRATEGY_LABELS = tuple(label for label, _, _ in OPTIMAL_STRATEGIES)


def condition_of(record: RunRecord) -> OptimalCondition:
    """The condition a record of the optimal study ran in, from its config."""
    beams, control = record.config.beams, record.config.control
    return OptimalCondition(
        record.text("condition"), beams.k1, beams.k2, beams.gap, control.sensorimotor_delay_s
    )


def _saving(value: float | None, reference: float | None) -> float | None:
    """(reference - value) / reference: the fraction ``value`` saves against ``reference``."""
    if value is None or reference is None or reference <= 0:
        return None
    return (reference - value) / reference


@dataclass(frozen=True)
class FixedChoice:
    """The cheaper of the fixed strategies that traverse (``FIXED_CHOICES``)."""

    strategy: str
    energy_mj: float


@dataclass(frozen=True)
class OptimalRow:
    """One condition: its runs by the study's label, and the free optimum's run, which for a
    delay condition is that of the same beams at another delay (``free_shared``: the free
    problem does not depend on the delay)."""

    condition: OptimalCondition
    runs: Mapping[str, RunRecord]
    free: RunRecord | None
    free_shared: bool = False

    def run(self, label: str) -> RunRecord | None:
        return self.free if label == OPTIMUM["free"] else self.runs.get(label)

    def energy(self, label: str) -> float | None:
        """The energy of the run ``label`` if it traversed, else None."""
        r = self.run(label)
        return r.energy_mj if r is not None and r.traversed else None

    def optimum_mj(self, problem: str) -> float | None:
        return self.energy(OPTIMUM[problem])

    def force_feedback_mj(self, tracker: str) -> float | None:
        return self.energy(FORCE_FEEDBACK[tracker])

    def winner(self, problem: str) -> CandidateRecord | None:
        """The optimum's best candidate (a family's or a strategy's), if it was run."""
        r = self.run(OPTIMUM[problem])
        return None if r is None or r.optimum is None else r.optimum.best

    @property
    def best_fixed(self) -> FixedChoice | None:
        costs = [(self.energy(s), s) for s in FIXED_CHOICES]
        known = [(e, s) for e, s in costs if e is not None]
        if not known:
            return None
        energy, strategy = min(known)
        return FixedChoice(strategy, energy)

    def saving(self, label: str) -> float | None:
        """The fraction of the best fixed choice's energy run ``label`` saves (negative where it
        costs more); None where either does not traverse."""
        fixed = self.best_fixed
        return _saving(self.energy(label), None if fixed is None else fixed.energy_mj)

    def force_feedback_saving(self, tracker: str) -> float | None:
        return self.saving(FORCE_FEEDBACK[tracker])

    @property
    def optimal_saving(self) -> float | None:
        """The fraction of the best fixed choice's energy the free optimum saves."""
        return self.saving(OPTIMUM["free"])

    @property
    def sensing_price_mj(self) -> float | None:
        """The after-sensing optimum minus the free one: what the protocol's pushing costs."""
        after, free = self.optimum_mj("after_sensing"), self.optimum_mj("free")
        return None if after is None or free is None else after - free

    def over_optimum(self, label: str) -> float | None:
        """Run ``label``'s energy over the after-sensing optimum's (for force feedback, 1: it
        spends the least its protocol allows); None where either does not traverse."""
        e, after = self.energy(label), self.optimum_mj("after_sensing")
        return None if e is None or after is None or after <= 0 else e / after

    def force_feedback_over_optimum(self, tracker: str) -> float | None:
        return self.over_optimum(FORCE_FEEDBACK[tracker])

    def beats(self, label: str, other: str) -> bool | None:
        """Whether run ``label`` traverses for less than ``other`` (None if either did not)."""
        a, b = self.energy(label), self.energy(other)
        return None if a is None or b is None else a < b


def optimal_rows(records: Sequence[RunRecord]) -> list[OptimalRow]:
    """A row per condition in the study's order; a delay condition borrows the free optimum of
    the condition with the same beams that ran one."""
    grouped: dict[OptimalCondition, dict[str, RunRecord]] = {}
    for r in records:
        grouped.setdefault(condition_of(r), {})[r.text("strategy")] = r
    beams_free = {
        (c.k1, c.k2, c.gap_m): runs[OPTIMUM["free"]]
        for c, runs in grouped.items()
        if OPTIMUM["free"] in runs
    }
    rows = []
    for condition, runs in grouped.items():
        own = runs.get(OPTIMUM["free"])
        shared = None if own is not None else beams_free.get(_beams(condition))
        rows.append(OptimalRow(condition, runs, own or shared, free_shared=shared is not None))
    return rows


def row_for(rows: Sequence[OptimalRow], config: RunConfig) -> OptimalRow | None:
    """The row of the conditions ``config`` runs in (its beams and delay), if the study has it."""
    beams, delay = config.beams, config.control.sensorimotor_delay_s
    for row in rows:
        c = row.condition
        if (c.k1, c.k2, c.gap_m, c.delay_s) == (beams.k1, beams.k2, beams.gap, delay):
            return row
    return None


def avoidance_is_best(rows: Sequence[OptimalRow]) -> list[OptimalRow]:
    """The rows where avoidance is the best fixed choice: the paper's stiff beams (section
    3.3), where force feedback is measured against avoidance."""
    return [r for r in rows if (f := r.best_fixed) is not None and f.strategy == "avoid"]


def _beams(c: OptimalCondition) -> tuple[float, float, float]:
    return (c.k1, c.k2, c.gap_m)


def condition_text(c: OptimalCondition) -> str:
    """The condition as the report names it, e.g. 'k = 0.2, gap 0.138 m, Delta_t 320 ms'."""
    k = f"k = {c.k1:g}" if c.k1 == c.k2 else f"k1 = {c.k1:g}, k2 = {c.k2:g}"
    return f"{k}, gap {c.gap_m:g} m, Delta_t {1e3 * c.delay_s:g} ms"
