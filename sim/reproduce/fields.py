"""The field study's analysis (``sim.studies.field_runs``, docs/model.md#beam-fields): tables
from the records of runs across random fields of beam rows.

A robot that cannot sense picks one fixed choice for every row: always pitch over the beams
(``push``) or always roll through the gap (``avoid``, :data:`~sim.reproduce.optima.FIXED_CHOICES`).
The best fixed *policy* is the one choice a designer would make for all fields: the one with the
least mean total energy among those that traverse every field. The *hindsight* choice is each
field's cheaper one, known only after both were run. A run that does not traverse is never
averaged as if it had: its field counts as lost to whichever choice traversed, and totals are
means over traversed runs, their stuck and failed runs counted beside them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sim.reproduce.analysis import ESTIMATE_TOLERANCE
from sim.reproduce.optima import FIXED_CHOICES
from sim.reproduce.records import RowRecord, RunRecord
from sim.studies import FIELD_OPTIMAL_LABEL, FIELD_STRATEGIES

FORCE_FEEDBACK = tuple(
    label for label, strategy, _ in FIELD_STRATEGIES if strategy == "force_feedback"
)
STIFFNESS_CLASSES = ("both flimsy", "one stiff", "both stiff")  # a row's beams against k0
MODES = ("pitch", "roll", "avoid")  # what a row's strategy may report; None: it reported none

Field = Mapping[str, RunRecord]  # one field's runs by the study's strategy label


def labels_of(records: Sequence[RunRecord]) -> list[str]:
    """The study's strategy labels, in its run order."""
    return list(dict.fromkeys(r.text("strategy") for r in records))


def sensing_labels(records: Sequence[RunRecord]) -> list[str]:
    """The force-feedback labels (``FORCE_FEEDBACK``) among the records, the default first."""
    present = set(labels_of(records))
    return [label for label in FORCE_FEEDBACK if label in present]


def critical_stiffnesses(records: Sequence[RunRecord]) -> tuple[float, ...]:
    """The critical stiffnesses force feedback classified the rows with (one per row geometry),
    ascending; empty without force feedback."""
    return tuple(
        sorted(
            {
                row.classification.critical_stiffness
                for label in sensing_labels(records)
                for row in crossed_rows(records, label)
                if row.classification is not None
            }
        )
    )


def fields_of(records: Sequence[RunRecord]) -> dict[int, dict[str, RunRecord]]:
    """The runs grouped by field seed (ascending), each field's by strategy label."""
    out: dict[int, dict[str, RunRecord]] = {}
    for r in sorted(records, key=lambda r: r.number("field_seed")):
        out.setdefault(int(r.number("field_seed")), {})[r.text("strategy")] = r
    return out


def total(run: RunRecord | None) -> float | None:
    """A run's total energy (mJ) if it traversed, else None."""
    return run.energy_mj if run is not None and run.traversed else None


@dataclass(frozen=True)
class StrategyTotals:
    """One strategy over the fields it ran on: the total energy (mJ) of each traversed run, and
    how many runs were stuck or failed."""

    label: str
    runs: int
    totals_mj: tuple[float, ...]
    stuck: int
    failed: int

    @property
    def traversed(self) -> int:
        return len(self.totals_mj)

    @property
    def mean_mj(self) -> float | None:
        return float(np.mean(self.totals_mj)) if self.totals_mj else None

    @property
    def sd_mj(self) -> float | None:
        return float(np.std(self.totals_mj, ddof=1)) if len(self.totals_mj) > 1 else None


def strategy_totals(records: Sequence[RunRecord]) -> list[StrategyTotals]:
    """Per strategy label, in the study's order."""
    out = []
    for label in labels_of(records):
        runs = [r for r in records if r.text("strategy") == label]
        out.append(
            StrategyTotals(
                label=label,
                runs=len(runs),
                totals_mj=tuple(e for r in runs if (e := total(r)) is not None),
                stuck=sum(r.outcome == "stuck" for r in runs),
                failed=sum(r.outcome == "failed" for r in runs),
            )
        )
    return out


@dataclass(frozen=True)
class FixedPolicy:
    """The best fixed policy: the fixed choice with the least mean total over all fields among
    those that traversed every one."""

    strategy: str
    mean_mj: float


def best_fixed_policy(records: Sequence[RunRecord]) -> FixedPolicy | None:
    """None when no fixed choice traversed every field."""
    fields = fields_of(records)
    candidates = []
    for strategy in FIXED_CHOICES:
        energies = [total(f.get(strategy)) for f in fields.values()]
        known = [e for e in energies if e is not None]
        if fields and len(known) == len(energies):
            candidates.append((float(np.mean(known)), strategy))
    if not candidates:
        return None
    mean, strategy = min(candidates)
    return FixedPolicy(strategy, mean)


def hindsight_choice(field: Field) -> tuple[str, float] | None:
    """The field's cheaper traversing fixed choice and its total (mJ); None if neither traversed."""
    known = [(e, s) for s in FIXED_CHOICES if (e := total(field.get(s))) is not None]
    if not known:
        return None
    energy, strategy = min(known)
    return strategy, energy


def row_hindsight_mj(field: Field) -> float | None:
    """The sum over rows of the cheaper fixed choice's energy on that row, where every fixed
    choice traversed: a choice per row in hindsight. Approximate, since a row's energy depends
    on the state the last row left the body in, which differs between the runs."""
    runs = [field.get(s) for s in FIXED_CHOICES]
    if any(r is None or not r.traversed or r.rows is None for r in runs):
        return None
    per_row = zip(*(r.rows for r in runs if r is not None and r.rows is not None), strict=True)
    return float(sum(min(row.energy_mj for row in rows) for rows in per_row))


def beats(energy: float | None, reference: float | None) -> bool:
    """Whether a run that spent ``energy`` (None: did not traverse) beats a reference that spent
    ``reference`` (None: did not traverse): it traversed, and for less or where the reference
    did not."""
    return energy is not None and (reference is None or energy < reference)


@dataclass(frozen=True)
class Comparison:
    """How often a strategy beats the fixed choices over the fields: the best fixed policy
    (None when there is none), each field's hindsight choice and the row-by-row hindsight (on
    the fields where it is defined); ``ratio_to_hindsight``: its total over the hindsight
    choice's, per field both traversed."""

    label: str
    fields: int
    beats_policy: int | None
    beats_hindsight: int
    beats_row_hindsight: int
    row_hindsight_fields: int
    ratio_to_hindsight: tuple[float, ...]


def compare(records: Sequence[RunRecord], label: str) -> Comparison:
    """Over the fields ``label`` ran on (the optimum runs on a few only)."""
    policy = best_fixed_policy(records)
    fields = {seed: f for seed, f in fields_of(records).items() if label in f}
    won_policy = won_hindsight = won_rows = row_fields = 0
    ratios = []
    for field in fields.values():
        ours = total(field.get(label))
        if policy is not None:
            won_policy += beats(ours, total(field.get(policy.strategy)))
        choice = hindsight_choice(field)
        won_hindsight += beats(ours, None if choice is None else choice[1])
        if choice is not None and ours is not None:
            ratios.append(ours / choice[1])
        rows = row_hindsight_mj(field)
        if rows is not None:
            row_fields += 1
            won_rows += beats(ours, rows)
    return Comparison(
        label=label,
        fields=len(fields),
        beats_policy=None if policy is None else won_policy,
        beats_hindsight=won_hindsight,
        beats_row_hindsight=won_rows,
        row_hindsight_fields=row_fields,
        ratio_to_hindsight=tuple(ratios),
    )


def crossed_rows(records: Sequence[RunRecord], label: str) -> list[RowRecord]:
    """The rows that the runs of ``label`` reached, every field's in order."""
    return [
        row
        for r in records
        if r.text("strategy") == label and r.rows is not None
        for row in r.rows
        if row.reached
    ]


@dataclass(frozen=True)
class EstimateAccuracy:
    """Force feedback's k-hat row by row: the relative error |k-hat - k| / k of each beam it
    estimated, and how many beams of the rows it sensed it could not estimate (never pushed)."""

    label: str
    errors: tuple[float, ...]
    unobserved: int

    @property
    def beams(self) -> int:
        return len(self.errors) + self.unobserved

    def quantile(self, q: float) -> float | None:
        return float(np.quantile(self.errors, q)) if self.errors else None

    @property
    def within(self) -> float | None:
        """The share of the beams within the paper's 5%; an unestimated beam counts as a miss."""
        if not self.beams:
            return None
        return sum(e < ESTIMATE_TOLERANCE for e in self.errors) / self.beams


def estimate_accuracy(records: Sequence[RunRecord], label: str) -> EstimateAccuracy:
    errors, unobserved = [], 0
    for row in crossed_rows(records, label):
        if row.estimate is None:
            continue
        for e in row.estimate.relative_error:
            if e is None or math.isnan(e):
                unobserved += 1
            else:
                errors.append(e)
    return EstimateAccuracy(label, tuple(errors), unobserved)


def stiffness_class(row: RowRecord, k0: float) -> str:
    """The row's beams against the critical stiffness ``k0`` (``STIFFNESS_CLASSES``)."""
    return STIFFNESS_CLASSES[(row.k1 > k0) + (row.k2 > k0)]


@dataclass(frozen=True)
class ModeCounts:
    """The rows of one stiffness class, by the mode force feedback crossed them in ("none"
    where it reported none), and the beams it classified on the wrong side of k0."""

    stiffness: str
    modes: Mapping[str, int]
    misclassified: int

    @property
    def rows(self) -> int:
        return sum(self.modes.values())


def modes_vs_k0(
    records: Sequence[RunRecord], label: str
) -> tuple[tuple[float, ...], list[ModeCounts]]:
    """The critical stiffnesses force feedback classified with (one per row geometry) and, per
    stiffness class of the rows it classified (their true k against their row's k0), the modes
    it crossed them in."""
    rows = [r for r in crossed_rows(records, label) if r.classification is not None]
    out = []
    for stiffness in STIFFNESS_CLASSES:
        counts = dict.fromkeys((*MODES, "none"), 0)
        wrong = 0
        for row in rows:
            c = row.classification
            if c is None or stiffness_class(row, c.critical_stiffness) != stiffness:
                continue
            counts[row.mode or "none"] = counts.get(row.mode or "none", 0) + 1
            for k, labelled in ((row.k1, c.beam1), (row.k2, c.beam2)):
                truth = "stiff" if k > c.critical_stiffness else "flimsy"
                wrong += labelled in ("stiff", "flimsy") and labelled != truth
        out.append(ModeCounts(stiffness, counts, wrong))
    k0s = tuple(sorted({r.classification.critical_stiffness for r in rows if r.classification}))
    return k0s, out


def optimal_fields(records: Sequence[RunRecord]) -> dict[int, dict[str, RunRecord]]:
    """The fields the row-by-row optimum ran on."""
    return {seed: f for seed, f in fields_of(records).items() if FIELD_OPTIMAL_LABEL in f}


def modes_text(run: RunRecord | None) -> str:
    """A run's mode per row as letters (P pitch, R roll, A avoid, - none), rows not reached
    left out: e.g. 'RRPRR'."""
    if run is None or run.rows is None:
        return "—"
    letters = {"pitch": "P", "roll": "R", "avoid": "A"}
    return "".join(letters.get(row.mode or "", "-") for row in run.rows if row.reached) or "—"
