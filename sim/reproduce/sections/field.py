"""Beyond the paper: random fields of beam rows (``sim.studies.field_runs``). Every strategy
crosses the same fields; force feedback against the fixed choices a robot that cannot sense
makes (always pitch, always roll), the best for all fields and each field's in hindsight; its
estimates and modes row by row against the critical stiffness; and, on the first fields, the
trajectory optimiser's row-by-row optimum as a reference (:mod:`sim.reproduce.fields`)."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path

import sim.reproduce.field_plots as plots
from sim.reproduce.fields import (
    FORCE_FEEDBACK,
    MODES,
    best_fixed_policy,
    compare,
    critical_stiffnesses,
    estimate_accuracy,
    fields_of,
    hindsight_choice,
    labels_of,
    modes_text,
    modes_vs_k0,
    optimal_fields,
    row_hindsight_mj,
    sensing_labels,
    strategy_totals,
    total,
)
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements, RunRecord
from sim.reproduce.section import Section, image
from sim.reproduce.text import and_list, fmt, mj
from sim.reproduce.verdicts import Claim, force_feedback_beats_fixed_choice_on_fields
from sim.studies import FIELD_OPTIMAL_LABEL, FIELD_OPTIMAL_SEEDS

STUDY = "field"
FIXED_NAMES = {"push": "always pitch (push)", "avoid": "always roll (avoid)"}
HINDSIGHT_NAMES = {"push": "push (always pitch)", "avoid": "avoid (always roll)"}


def _records(m: Measurements) -> tuple[RunRecord, ...]:
    return m.records(STUDY)


def _mj(value: float | None, spread: str = "") -> str:
    """A table cell in mJ, one decimal; a dash where nothing traversed."""
    return "—" if value is None else f"{value:.1f}{spread} mJ"


def _fields(n: int) -> str:
    return f"{n} field" + ("" if n == 1 else "s")


def _share(n: int | None, of: int) -> str:
    return "—" if n is None or not of else f"{n} of {of} ({n / of:.0%})"


def _cell(run: RunRecord | None) -> str:
    """A run's total, or its outcome where it did not traverse."""
    if run is None:
        return "—"
    if run.traversed:
        return fmt(run.energy_mj, 1)
    return f"{run.outcome}" + ("" if run.energy_mj is None else f" ({run.energy_mj:.1f})")


def field_claims(m: Measurements) -> list[Claim]:
    records = _records(m)
    return [
        force_feedback_beats_fixed_choice_on_fields(records, label)
        for label in sensing_labels(records)
    ]


def field_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    records = _records(m)
    if not records:
        return []
    k0s = critical_stiffnesses(records)
    made = [plots.field_energy(directory, records, policy=best_fixed_policy(records), k0s=k0s)]
    if sensing_labels(records):
        made.append(plots.field_sensing(directory, records, k0s=k0s))
    return made


def _setup(records: Sequence[RunRecord]) -> str:
    config = records[0].config
    f = config.field
    seeds = sorted({int(r.number("field_seed")) for r in records})
    rows = and_list(sorted({int(r.number("rows")) for r in records}))
    return (
        f"{len(seeds)} random fields (field seeds {seeds[0]} to {seeds[-1]}) of {rows} rows, "
        f"{f.spacing:g} m apart, each beam's k drawn log-uniform in [{f.k_min:g}, {f.k_max:g}] "
        f"N m/rad, gap {config.beams.gap:g} m (docs/model.md#beam-fields); no oscillation, the "
        f"protocol's time limit per row ({config.time_limit_s:g} s). Each strategy crosses each "
        "field row by row, force feedback sensing, estimating, planning and tracking at every "
        "row from the state the last one left. A run that does not traverse is counted, never "
        "averaged: means are over the traversed runs."
    )


def _energy_table(records: Sequence[RunRecord]) -> list[str]:
    md = [
        "| strategy | traversed | stuck | failed | mean total (sd) | median total | mean per "
        "row | cheaper than the best fixed policy | than each field's hindsight fixed choice "
        "| than the rows' hindsight choice |",
        "|---" * 10 + "|",
    ]
    for t in strategy_totals(records):
        c = compare(records, t.label)
        rows = statistics.mean(int(r.number("rows")) for r in records)
        median = statistics.median(t.totals_mj) if t.totals_mj else None
        sd = "" if t.sd_mj is None else f" ({t.sd_mj:.1f})"
        fixed = t.label in FIXED_NAMES
        md.append(
            f"| {t.label} | {t.traversed} of {t.runs} | {t.stuck} | {t.failed} | "
            f"{_mj(t.mean_mj, sd)} | {_mj(median)} | "
            f"{_mj(None if t.mean_mj is None else t.mean_mj / rows)} | "
            + (
                "— | — | — |"
                if fixed
                else f"{_share(c.beats_policy, c.fields)} | {_share(c.beats_hindsight, c.fields)}"
                f" | {_share(c.beats_row_hindsight, c.row_hindsight_fields)} |"
            )
        )
    optimal = optimal_fields(records)
    if optimal:
        md += [
            "",
            f"The optimum ran on {_fields(len(optimal))} only; it is compared field by field "
            "below.",
        ]
    return md


def _fixed_text(records: Sequence[RunRecord]) -> list[str]:
    fields = fields_of(records)
    policy = best_fixed_policy(records)
    choices = [hindsight_choice(f) for f in fields.values()]
    counts = {s: sum(c is not None and c[0] == s for c in choices) for s in FIXED_NAMES}
    neither = sum(c is None for c in choices)
    lead = (
        "No fixed choice traversed every field, so there is no best fixed policy."
        if policy is None
        else f"The best fixed policy, one choice for every field, is **{FIXED_NAMES[policy.strategy]}**: "
        f"{mj(policy.mean_mj)} on average over {_fields(len(fields))}."
    )
    text = (
        f"{lead} In hindsight each field's cheaper fixed choice is "
        + and_list([f"{HINDSIGHT_NAMES[s]} on {_fields(n)}" for s, n in counts.items()])
        + (f", neither traversing on {neither}" if neither else "")
        + ". The rows' hindsight choice sums the cheaper of the two row by row, where both "
        "traversed the field: a bound a robot choosing per row could approach, approximate "
        "because a row's energy depends on how the last row left the body."
    )
    md = [text, ""]
    for label in sensing_labels(records):
        c = compare(records, label)
        ratios = sorted(c.ratio_to_hindsight)
        spread = (
            f"; its total over the hindsight choice's is {statistics.median(ratios):.2f} "
            f"(median, {ratios[0]:.2f} to {ratios[-1]:.2f})"
            if ratios
            else ""
        )
        md.append(
            f"- **{label}** is cheaper than the best fixed policy on "
            f"{_share(c.beats_policy, c.fields)} fields and than each field's hindsight fixed "
            f"choice on {_share(c.beats_hindsight, c.fields)}{spread}."
        )
    return md + [""]


def _field_table(records: Sequence[RunRecord]) -> list[str]:
    labels = labels_of(records)
    k0s = critical_stiffnesses(records)
    k0 = k0s[0] if k0s else None
    sensing = sensing_labels(records)
    trackers = " / ".join(label.removeprefix("force_feedback ") for label in sensing)
    modes = f" force feedback's modes {trackers} |" if sensing else ""
    md = [
        "| field | beams above k0, row by row | "
        + " | ".join(labels)
        + f" | hindsight fixed choice | rows' hindsight |{modes}",
        "|---" * (len(labels) + 4 + bool(sensing)) + "|",
    ]
    for seed, field in fields_of(records).items():
        any_run = next(iter(field.values()))
        rows = any_run.rows or ()
        above = " ".join(str((row.k1 > k0) + (row.k2 > k0)) for row in rows) if k0 else "—"
        choice = hindsight_choice(field)
        md.append(
            f"| {seed} | {above} | "
            + " | ".join(_cell(field.get(label)) for label in labels)
            + f" | {'—' if choice is None else f'{choice[0]} {choice[1]:.1f}'} | "
            f"{fmt(row_hindsight_mj(field), 1)} |"
            + (
                f" {' / '.join(modes_text(field.get(label)) for label in sensing)} |"
                if sensing
                else ""
            )
        )
    return md + [
        "",
        "Energies in mJ; a run that did not traverse shows its outcome (and what it had spent). "
        "Modes per row: P pitch, R roll, - none reported; rows not reached are left out.",
        "",
    ]


def _sensing(records: Sequence[RunRecord], figures: str) -> list[str]:
    labels = sensing_labels(records)
    if not labels:
        return []
    k0s = critical_stiffnesses(records)
    md = [
        "### Force feedback row by row: estimates and modes",
        "",
        "The relative error |k-hat - k| / k of each beam of each row force feedback reached "
        "(a beam it never pushed has no k-hat and counts as a miss of the 5%):",
        "",
        "| force feedback | beams | not estimated | median error | 90th percentile | "
        "largest | within 5% |",
        "|---" * 7 + "|",
    ]
    for label in labels:
        a = estimate_accuracy(records, label)
        pct = [None if q is None else 100 * q for q in (a.quantile(0.5), a.quantile(0.9))]
        largest = 100 * max(a.errors) if a.errors else None
        within = "—" if a.within is None else f"{a.within:.0%}"
        md.append(
            f"| {label} | {a.beams} | {a.unobserved} | {fmt(pct[0], 1)}% | {fmt(pct[1], 1)}% | "
            f"{fmt(largest, 1)}% | {within} |"
        )
    k0_text = and_list([f"{k:.4f}" for k in k0s]) if k0s else "n/a"
    md += [
        "",
        f"The mode it crossed each row in, by the row's beams against the critical stiffness "
        f"it classified with (k0 = {k0_text} N m/rad, the damping-aware landscape crossing), "
        "and the beams its k-hat put on the wrong side of k0:",
        "",
        "| force feedback | rows' beams | rows | " + " | ".join(MODES) + " | none | beams "
        "misclassified |",
        "|---" * (len(MODES) + 5) + "|",
    ]
    for label in labels:
        for counts in modes_vs_k0(records, label)[1]:
            md.append(
                f"| {label} | {counts.stiffness} | {counts.rows} | "
                + " | ".join(str(counts.modes.get(mode, 0)) for mode in MODES)
                + f" | {counts.modes.get('none', 0)} | {counts.misclassified} |"
            )
    return md + [
        "",
        image("Force feedback's modes and estimates", plots.FIELD_SENSING_PNG, figures),
        "",
    ]


def _optimal(records: Sequence[RunRecord]) -> list[str]:
    fields = optimal_fields(records)
    md = ["### The optimiser's reference", ""]
    if not fields:
        return md + [
            f"The row-by-row optimum did not run here (the study runs it on its first "
            f"{FIELD_OPTIMAL_SEEDS} fields).",
            "",
        ]
    first = next(iter(fields.values()))[FIELD_OPTIMAL_LABEL]
    budget = first.config.optimal.budget
    md += [
        f"On fields {and_list(list(fields))} the trajectory optimiser's {first.config.optimal.problem} "
        f"optimum of each row ({budget} simulated traversals per row, each from the row's "
        "one-row config from rest) is replayed row by row. It is a reference, not the field's "
        "optimum: the body reaches a row moving, as the last row left it, which no row's "
        "optimum was searched from.",
        "",
        "| field | optimum, row by row (mJ) | optimum total | "
        + " | ".join(FORCE_FEEDBACK)
        + " | hindsight fixed choice | one row's optimisation: wall (traversals) |",
        "|---" * (len(FORCE_FEEDBACK) + 5) + "|",
    ]
    walls = []
    for seed, field in fields.items():
        run = field[FIELD_OPTIMAL_LABEL]
        rows = run.rows or ()
        per_row = ", ".join(f"{row.energy_mj:.1f}" for row in rows if row.reached)
        optima = [row.optimum for row in rows if row.optimum is not None]
        walls += [o.wall_s for o in optima]
        cost = (
            "—"
            if not optima
            else f"{statistics.mean(o.wall_s for o in optima):.0f} s "
            f"({statistics.mean(o.evaluations for o in optima):.0f}), mean of {len(optima)}"
        )
        choice = hindsight_choice(field)
        md.append(
            f"| {seed} | {per_row} | {_cell(run)} | "
            + " | ".join(_cell(field.get(label)) for label in FORCE_FEEDBACK)
            + f" | {'—' if choice is None else f'{choice[0]} {choice[1]:.1f}'} | {cost} |"
        )
    ff = [(total(f.get(FORCE_FEEDBACK[0])), total(f[FIELD_OPTIMAL_LABEL])) for f in fields.values()]
    ratios = [a / b for a, b in ff if a is not None and b]
    md.append("")
    if ratios:
        md.append(
            f"{FORCE_FEEDBACK[0]} spends {and_list([f'{q:.2f}' for q in ratios])} times the "
            "row-by-row optimum on the fields both traversed."
        )
    if walls:
        md.append(
            f"One row's optimisation took {min(walls):.0f} to {max(walls):.0f} s wall in its "
            "worker when it was computed (optima are kept on disk, sim.optimal.store): the "
            "reason it runs on few fields."
        )
    return md + [""]


def field_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    records = _records(m)
    if not records:
        return []
    md = [
        "## Beyond the paper: random fields of beam rows",
        "",
        _setup(records),
        "",
        *_energy_table(records),
        "",
        *_fixed_text(records),
        image("Energy over random fields", plots.FIELD_ENERGY_PNG, figures),
        "",
        "### Field by field",
        "",
        *_field_table(records),
        *_sensing(records, figures),
        *_optimal(records),
    ]
    return md


FIELD = Section(STUDY, field_markdown, claims=field_claims, plots=field_plots)
