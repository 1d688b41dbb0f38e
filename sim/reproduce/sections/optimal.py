"""Beyond the paper: every strategy against the trajectory optimiser's two optima
(docs/optimal.md) over stiffness, gap, sensorimotor delay and unequal beams, and, from the same
numbers, force feedback against avoidance (the paper's section 3.3 claim), where it wins, where
it could, and where the paper's protocol leaves no controller the search reached able to."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import sim.reproduce.optimal_plots as plots
from sim.reproduce.optima import (
    FIXED_CHOICES,
    FORCE_FEEDBACK,
    OPTIMUM,
    PROBLEMS,
    STRATEGY_LABELS,
    TRACKERS,
    OptimalRow,
    avoidance_is_best,
    condition_text,
    optimal_rows,
)
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements, RunRecord
from sim.reproduce.section import Section, image
from sim.reproduce.text import and_list, fmt, mj
from sim.reproduce.verdicts import (
    NEAR_OPTIMUM_RATIO,
    Claim,
    after_sensing_optimum_bounds_force_feedback,
    force_feedback_beats_avoidance,
    force_feedback_near_optimum,
    free_optimum_is_least,
    protocol_allows_beating_avoidance,
    sensing_price_is_never_negative,
)
from sim.studies import FLIMSY_K, OPTIMAL_BUDGET, PAPER_DELAY_S, PAPER_GAP_M, STIFF_K

CONDITION_KINDS = ("stiffness", "gap", "delay", "unequal")  # sim.studies.optimal_conditions


def rows_of(m: Measurements) -> list[OptimalRow]:
    return optimal_rows(m.records("optimal"))


def _pct(fraction: float | None) -> str:
    return "—" if fraction is None else f"{100 * fraction:+.0f}%"


def _energy(r: RunRecord | None) -> str:
    """A table cell: the energy, with the outcome where the run did not traverse."""
    if r is None or r.energy_mj is None:
        return "—" if r is None else r.outcome
    return f"{r.energy_mj:.1f}" + ("" if r.traversed else f" ({r.outcome})")


# -- the study's section ---------------------------------------------------------------------
def optimal_claims(m: Measurements) -> list[Claim]:
    if not m.has("optimal"):
        return []
    rows = rows_of(m)
    kinds = [k for k in CONDITION_KINDS if any(r.condition.kind == k for r in rows)]
    return [
        free_optimum_is_least(rows),
        sensing_price_is_never_negative(rows),
        after_sensing_optimum_bounds_force_feedback(rows),
        *(force_feedback_near_optimum(rows, tracker="refined", kind=k) for k in kinds),
        force_feedback_near_optimum(rows, tracker="eq7"),
    ]


def representative(rows: Sequence[OptimalRow]) -> list[OptimalRow]:
    """The rows whose searches the convergence figure shows: the paper's flimsy and stiff beams
    at the paper's gap and delay, and the unequal beams."""

    def paper(r: OptimalRow, k: float) -> bool:
        c = r.condition
        return c.k1 == c.k2 == k and c.gap_m == PAPER_GAP_M and c.delay_s == PAPER_DELAY_S

    chosen = [r for k in (FLIMSY_K, STIFF_K) for r in rows if paper(r, k) and not r.free_shared]
    return chosen + [r for r in rows if r.condition.kind == "unequal"]


def optimal_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    if not m.has("optimal"):
        return []
    rows = rows_of(m)
    stiffness = [r for r in rows if r.condition.kind == "stiffness"]
    delay_ks = {r.condition.k1 for r in rows if r.condition.kind == "delay"}
    over_delay = [  # the delay conditions' beams at every delay run
        r
        for r in rows
        if r.condition.k1 == r.condition.k2 in delay_ks and r.condition.gap_m == PAPER_GAP_M
    ]
    made = []
    if stiffness:
        made.append(plots.energy_vs_k(directory, stiffness))
    made.append(plots.cheapest_map(directory, rows))
    if chosen := representative(rows):
        made.append(plots.convergence(directory, chosen))
    if over_delay:
        made.append(plots.sensing_price(directory, over_delay))
    return made


def _summary_table(rows: Sequence[OptimalRow]) -> list[str]:
    md = [
        "| condition | push | avoid | FF eq7 | FF refined | free optimum | after-sensing "
        "optimum | best fixed | FF saving (eq7 / refined) | optimal saving | price of "
        "sensing | FF / after-sensing optimum (eq7 / refined) | the optima's way (free / "
        "after-sensing) |",
        "|---" * 13 + "|",
    ]
    for row in rows:
        fixed = row.best_fixed
        free = _energy(row.free) + (" ¹" if row.free_shared else "")
        md.append(
            f"| {condition_text(row.condition)} | {_energy(row.run('push'))} "
            f"| {_energy(row.run('avoid'))} "
            + "".join(f"| {_energy(row.run(FORCE_FEEDBACK[t]))} " for t in TRACKERS)
            + f"| {free} | {_energy(row.run(OPTIMUM['after_sensing']))} "
            f"| {'—' if fixed is None else f'{fixed.strategy} {fixed.energy_mj:.1f}'} "
            f"| {' / '.join(_pct(row.force_feedback_saving(t)) for t in TRACKERS)} "
            f"| {_pct(row.optimal_saving)} | {fmt(row.sensing_price_mj, 1)} "
            f"| {' / '.join(fmt(row.force_feedback_over_optimum(t)) for t in TRACKERS)} "
            f"| {' / '.join(plots.winner_text(row.winner(p)) for p in PROBLEMS)} |"
        )
    return md


def _winner(row: OptimalRow, problem: str) -> str:
    best = row.winner(problem)
    return "—" if best is None else f"{plots.winner_text(best)} ({best.source})"


def _condition_table(row: OptimalRow) -> list[str]:
    """Every run of one condition, its outcome (force feedback's mode and, refined, what the
    refinement chose; an optimum's winning candidate), saving and ratio to the optimum."""
    md = [
        f"#### {condition_text(row.condition)} ({row.condition.kind})",
        "",
        "| run | energy (mJ) | outcome | saving vs the best fixed choice | over the "
        "after-sensing optimum |",
        "|---|---|---|---|---|",
    ]
    for label in STRATEGY_LABELS:
        r = row.run(label)
        if r is None:
            continue
        outcome = r.outcome + (f", {r.mode} mode" if r.mode and r.optimum is None else "")
        if r.refinement is not None:
            outcome += f"; refinement chose {r.refinement.chosen}"
        if r.optimum is not None:
            outcome += f"; best: {_winner(row, r.optimum.problem)}"
        if label == OPTIMUM["free"] and row.free_shared:
            outcome += f" (of the same beams at Delta_t {1e3 * r.config.control.sensorimotor_delay_s:g} ms)"
        md.append(
            f"| {label} | {fmt(r.energy_mj, 1)} | {outcome} | {_pct(row.saving(label))} "
            f"| {fmt(row.over_optimum(label))} |"
        )
    fixed = row.best_fixed
    md += [
        "",
        f"Best fixed choice: {'none traverses' if fixed is None else f'{fixed.strategy}, {mj(fixed.energy_mj)}'}; "
        f"price of the sensing protocol: {mj(row.sensing_price_mj)}.",
        "",
    ]
    return md


def optimal_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    if not m.has("optimal"):
        return []
    rows = rows_of(m)
    md = [
        "## Beyond the paper: every strategy against the optimum",
        "",
        "The trajectory optimiser (docs/optimal.md) searches its controller families (push, "
        "roll, lean) with CMA-ES, warm-started from every strategy's own motion, each strategy "
        f"also a candidate, over {OPTIMAL_BUDGET} simulated traversals per optimum. The *free* "
        "optimum starts from rest with the true k known and no sensing; the *after-sensing* "
        "optimum follows force feedback's protocol (push until first contact + Delta_t), free "
        "from control start. Both are the least the search found, not proven bounds. No "
        "oscillation; force feedback, avoidance, push_limited and the optima under the force "
        "and torque limits, push without (the paper's). The best fixed choice is the cheaper of "
        f"{and_list(FIXED_CHOICES)} that traverses (what a robot that cannot sense could pick); "
        "a saving is the fraction of its energy saved (negative: spent more); the price of "
        "sensing is the after-sensing optimum minus the free one. Energies in mJ; a run that "
        f"does not traverse shows its outcome. The goal for force feedback is at most "
        f"{NEAR_OPTIMUM_RATIO:g} times the after-sensing optimum.",
        "",
        *_summary_table(rows),
        "",
    ]
    if any(r.free_shared for r in rows):
        md += [
            "¹ the free optimum of the same beams at the paper's delay: the free problem does "
            "not depend on the delay.",
            "",
        ]
    md += [
        image(
            "Energy vs stiffness, every strategy and both optima", plots.OPTIMAL_ENERGY_PNG, figures
        ),
        "",
        image(
            "The cheapest way through, and force feedback's saving", plots.OPTIMAL_MAP_PNG, figures
        ),
        "",
        image("Convergence of the optimisations", plots.OPTIMAL_CONVERGENCE_PNG, figures),
        "",
        image(
            "The price of the sensing protocol vs delay", plots.OPTIMAL_SENSING_PRICE_PNG, figures
        ),
        "",
        "<details><summary>Every condition, run by run</summary>",
        "",
    ]
    for row in rows:
        md += _condition_table(row)
    return md + ["</details>", ""]


OPTIMAL = Section("optimal", optimal_markdown, claims=optimal_claims, plots=optimal_plots)


# -- force feedback versus avoidance -----------------------------------------------------------
def versus_avoidance_claims(m: Measurements) -> list[Claim]:
    if not m.has("optimal"):
        return []
    rows = rows_of(m)
    return [
        *(force_feedback_beats_avoidance(rows, tracker=t) for t in TRACKERS),
        protocol_allows_beating_avoidance(rows),
    ]


def _against_avoidance(row: OptimalRow) -> str:
    """Under the paper's protocol: whether force feedback wins, could win, or cannot."""
    avoid, after = row.energy("avoid"), row.optimum_mj("after_sensing")
    if avoid is None or after is None:
        return "—"
    if after >= avoid:
        return f"no controller the search reached can win: the optimum spends {after - avoid:+.1f}"
    winners = [t for t in TRACKERS if row.beats(FORCE_FEEDBACK[t], "avoid")]
    if winners:
        return "force feedback wins: " + ", ".join(
            f"{t} by {avoid - (row.force_feedback_mj(t) or avoid):.1f}" for t in winners
        )
    spent = [e for t in TRACKERS if (e := row.force_feedback_mj(t)) is not None]
    misses = f"misses by {min(spent) - avoid:.1f}" if spent else "does not traverse"
    return f"possible (the optimum spends {after - avoid:.1f}); force feedback {misses}"


def _span(values: Sequence[float]) -> str:
    low, high = min(values), max(values)
    return (
        f"{low:.1f} mJ" if math.isclose(low, high, abs_tol=0.05) else f"{low:.1f} to {high:.1f} mJ"
    )


def versus_avoidance_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    """The paper's section 3.3 claim against the optimal study's numbers."""
    if not m.has("optimal"):
        return []
    rows = rows_of(m)
    chosen = avoidance_is_best(rows)
    md = [
        "## Force feedback versus avoidance",
        "",
        "The paper finds force feedback cheaper than avoidance on stiff beams (section 3.3), "
        "where avoidance is the best fixed choice. Over the optimal study's conditions where it "
        f"is ({len(chosen)} of {len(rows)}), energies in mJ:",
        "",
        "| condition | avoid | FF eq7 | FF refined | after-sensing optimum | free optimum "
        "| price of sensing | under the paper's protocol |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in chosen:
        md.append(
            f"| {condition_text(row.condition)} | {_energy(row.run('avoid'))} "
            + "".join(f"| {_energy(row.run(FORCE_FEEDBACK[t]))} " for t in TRACKERS)
            + f"| {_energy(row.run(OPTIMUM['after_sensing']))} | {_energy(row.free)} "
            f"| {fmt(row.sensing_price_mj, 1)} | {_against_avoidance(row)} |"
        )
    md.append("")
    if not chosen:
        return md
    md += _versus_avoidance_text(chosen)
    md += _contactless_text(m, rows)
    return md + [""]


def _versus_avoidance_text(chosen: Sequence[OptimalRow]) -> list[str]:
    def where(rs: Sequence[OptimalRow]) -> str:
        return "; ".join(condition_text(r.condition) for r in rs) or "none"

    wins = {t: [r for r in chosen if r.beats(FORCE_FEEDBACK[t], "avoid")] for t in TRACKERS}
    hopeless = [r for r in chosen if r.beats(OPTIMUM["after_sensing"], "avoid") is False]
    missed = [
        r
        for r in chosen
        if r.beats(OPTIMUM["after_sensing"], "avoid")
        and not any(r.beats(FORCE_FEEDBACK[t], "avoid") for t in TRACKERS)
    ]
    md = [
        f"The paper's claim holds for its controller (eq 7) on {len(wins['eq7'])} of "
        f"{len(chosen)}: {where(wins['eq7'])}; for the refined controller on "
        f"{len(wins['refined'])}: {where(wins['refined'])}.",
        "",
    ]
    if hopeless:
        excess = [
            after - avoid
            for r in hopeless
            if (after := r.optimum_mj("after_sensing")) is not None
            and (avoid := r.energy("avoid")) is not None
        ]
        md += [
            f"Under the paper's protocol it cannot hold on {len(hopeless)}: {where(hopeless)}. "
            "There the after-sensing optimum, the cheapest traversal the search found after "
            "pushing until first contact + Delta_t, itself spends more than avoidance, by "
            f"{_span(excess)}, so no controller the search reached, force feedback's included, "
            "can win. That excess is the price of sensing less the margin by which the free "
            "optimum undercuts avoidance: what the protocol's pushing costs is more than what "
            "leaning on the beams saves.",
            "",
        ]
    if missed:
        md += [
            f"On {len(missed)} the protocol leaves room that force feedback does not take: "
            + "; ".join(
                f"{condition_text(r.condition)}: optimum {mj(r.optimum_mj('after_sensing'))}, "
                f"avoid {mj(r.energy('avoid'))}, force feedback "
                + " / ".join(mj(r.force_feedback_mj(t)) for t in TRACKERS)
                + " (eq7 / refined)"
                for r in missed
            )
            + ".",
            "",
        ]
    return md


def _contactless_text(m: Measurements, rows: Sequence[OptimalRow]) -> list[str]:
    """Avoidance against the least a roll touching neither beam can spend (the paper's
    geometry), and the free optimum against it: the beams' springs can pay part of a roll."""
    floor = m.roll_floor
    floor_mj = 1e3 * floor.total
    paper_gap = [
        r for r in avoidance_is_best(rows) if r.condition.gap_m == PAPER_GAP_M and not r.free_shared
    ]
    avoid = [e for r in paper_gap if (e := r.energy("avoid")) is not None]
    if not avoid:
        return []
    below = [
        (r, free)
        for r in paper_gap
        if (free := r.optimum_mj("free")) is not None and free < floor_mj
    ]
    low, high = min(avoid) / floor_mj, max(avoid) / floor_mj
    times = f"{low:.2f}" if round(low, 2) == round(high, 2) else f"{low:.2f} to {high:.2f}"
    text = (
        "A roll touching neither beam lifts the CoM to the clearance roll, "
        f"{math.degrees(floor.clearance_roll):.2f} deg: with starting the body it spends at "
        f"least {mj(floor_mj)} (planner.avoidance.roll_floor, the paper's gap); avoidance "
        f"spends {times} times that. "
    )
    if below:
        text += (
            "Where the free optimum spends less ("
            + "; ".join(
                f"{condition_text(r.condition)}: {mj(free)}, {plots.winner_text(r.winner('free'))}"
                for r, free in below
            )
            + "), it touches the beams: their springs pay part of the way through, so the "
            "contactless figure is no floor for a traversal."
        )
    return [text, ""]


FORCE_FEEDBACK_VS_AVOIDANCE = Section(
    "force_feedback_vs_avoidance", versus_avoidance_markdown, claims=versus_avoidance_claims
)
