"""Table 4 (paper sections 3.1 and 3.3): the four strategies on stiff and flimsy beams, where
force feedback's energy goes on stiff beams against avoidance and, where the optimal study ran
those beams, against the optimiser's optima (docs/optimal.md), and section 3.1.1's figures for
pushing without limits."""

from __future__ import annotations

from pathlib import Path

import sim.reproduce.plots as plots
from sim.reproduce.analysis import TABLE4_BEAM_TYPES, table4, table4_rows
from sim.reproduce.optima import OptimalRow, optimal_rows, row_for
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements, RunRecord, phase_mj
from sim.reproduce.section import Section, image
from sim.reproduce.text import fmt, mj
from sim.reproduce.verdicts import (
    Claim,
    avoidance_costs_the_same,
    beams_help_the_roll,
    force_feedback_is_cheapest_on_stiff,
    force_feedback_on_flimsy,
    push_costs_far_more_on_stiff,
    push_limited_is_stuck,
)


def table4_claims(m: Measurements) -> list[Claim]:
    if not m.has("table4"):
        return []
    t4 = table4(m.records("table4"))
    ff_stiff = m.find("table4", strategy="force_feedback", beams="stiff")
    avoid_stiff = m.find("table4", strategy="avoid", beams="stiff")
    optimum = None if ff_stiff is None else stiff_row(m, ff_stiff)
    return [
        push_limited_is_stuck(t4),
        push_costs_far_more_on_stiff(t4),
        avoidance_costs_the_same(t4),
        force_feedback_is_cheapest_on_stiff(
            t4, ff_stiff, None if optimum is None else optimum.optimum_mj("after_sensing")
        ),
        beams_help_the_roll(ff_stiff, avoid_stiff),
        force_feedback_on_flimsy(t4),
    ]


def table4_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    if not m.has("table4"):
        return []
    records = m.records("table4")
    return [plots.table4_energy(directory, records), plots.table4_series(directory, records)]


def table4_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    if not m.has("table4"):
        return []
    md = [
        "## Table 4: energy cost per strategy",
        "",
        "| strategy | stiff ours | stiff paper | flimsy ours | flimsy paper |",
        "|---|---|---|---|---|",
    ]
    for row in table4_rows(m.records("table4")):
        cells = []
        for beams in TABLE4_BEAM_TYPES:
            outcome, mode = row.cell(beams).outcome, row.cell(beams).mode
            ours = f"{fmt(row.cell(beams).energy_mj, 1)} mJ" + (
                "" if outcome == "traversed" else f" ({outcome})"
            )
            if mode:
                ours += f", {mode} mode"
            theirs = paper.table4(row.strategy, beams)
            cells += [ours, "failure" if theirs is None else f"{theirs} mJ"]
        md.append(f"| {row.strategy} | " + " | ".join(cells) + " |")
    return md + [
        "",
        image("Table 4 energy", plots.TABLE4_ENERGY_PNG, figures),
        "",
        image("Table 4 time series", plots.TABLE4_SERIES_PNG, figures),
        "",
    ]


def stiff_row(m: Measurements, record: RunRecord) -> OptimalRow | None:
    """The optimal study's row of ``record``'s beams and delay, if the study ran them."""
    return row_for(optimal_rows(m.records("optimal")), record.config)


def stiff_budget_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    """Where the energy goes on stiff beams, force feedback against avoidance, and, where the
    optimal study ran these beams, both against the optima (docs/optimal.md)."""
    ff_rec = m.find("table4", strategy="force_feedback", beams="stiff")
    av_rec = m.find("table4", strategy="avoid", beams="stiff")
    ff = None if ff_rec is None else ff_rec.energy
    av = None if av_rec is None else av_rec.energy
    if ff_rec is None or ff is None or av is None or not ff.by_phase_mj:
        return []
    md = [
        "### Stiff beams: where force feedback's energy goes",
        "",
        "| | force feedback | avoid |",
        "|---|---|---|",
        f"| approach (to first contact) | {fmt(phase_mj(ff, 'approach'), 1)} mJ | "
        f"{fmt(av.total_mj, 1)} mJ (no contact) |",
        f"| sensing and delay (pushing) | {fmt(phase_mj(ff, 'sensing_and_delay'), 1)} mJ | — |",
        f"| control (plan tracking) | {fmt(phase_mj(ff, 'traversal'), 1)} mJ | — |",
        f"| roll actuator | {fmt(ff.roll_mj, 1)} mJ | {fmt(av.roll_mj, 1)} mJ |",
        f"| **total** | **{fmt(ff.total_mj, 1)} mJ** | **{fmt(av.total_mj, 1)} mJ** |",
        "",
        "Force feedback leans on the beams: their springs, wound up while it pushed, can help it "
        "roll (compare the roll actuator row); but actuators do not recycle energy (eq 8), so "
        "the X work of the sensing and delay phase is spent, and its reference stops to roll "
        "in place and starts again (docs/strategies.md).",
    ]
    row = stiff_row(m, ff_rec)
    free = None if row is None else row.optimum_mj("free")
    after = None if row is None else row.optimum_mj("after_sensing")
    if row is not None and free is not None and after is not None:
        md.append(
            f"On these beams the optimiser (below) finds no traversal cheaper than {mj(free)} "
            f"from rest (the free optimum) and none under force feedback's protocol cheaper "
            f"than {mj(after)} (the after-sensing optimum): force feedback spends "
            f"{ff.total_mj / after:.2f} times the latter, avoidance {av.total_mj / free:.2f} "
            "times the former."
        )
        p_av = paper.table4("avoid", "stiff")
        p_ff = paper.table4("force_feedback", "stiff")
        if p_av and p_ff:
            md.append(
                f"The paper's force feedback ({p_ff} mJ) is {p_ff / after:.2f} times our "
                f"after-sensing optimum and its avoidance ({p_av} mJ) {p_av / free:.2f} times "
                "our free optimum."
            )
    return md + [""]


def push_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    """Section 3.1.1's figures for pushing without limits, ours beside the paper's."""
    push = {r.text("beams"): r for r in m.records("table4") if r.text("strategy") == "push"}
    if not push:
        return []
    md = ["### Section 3.1.1: pushing without limits", "", "| figure | ours | paper |"]
    md.append("|---|---|---|")
    for beams in ("flimsy", "stiff"):
        record = push.get(beams)
        s = None if record is None else record.summary
        if s is None:
            md.append(f"| {beams} | {'not run' if record is None else record.outcome} | — |")
            continue
        pitch = "push_stiff_pitch_range_deg" if beams == "stiff" else "push_flimsy_pitch_deg"
        md += [
            f"| {beams}: energy | {s.energy_mj:.1f} mJ | "
            f"{paper.section_3_1(f'push_{beams}_energy_mj').text('mJ')} |",
            f"| {beams}: peak resistive force (against X) | {s.peak_resistive_force_n:.3f} N | "
            f"{paper.section_3_1(f'push_{beams}_peak_force_n').text('N')} |",
            f"| {beams}: peak contact force magnitude (incl. lateral squeeze) | "
            f"{s.peak_contact_force_n:.3f} N | — |",
            f"| {beams}: pitch range | {s.pitch_min_deg:.1f} to {s.pitch_max_deg:.1f} deg | "
            f"{paper.section_3_1(pitch).text('deg')} |",
        ]
    return md + [""]


TABLE4 = Section("table4", table4_markdown, claims=table4_claims, plots=table4_plots)
STIFF_BUDGET = Section("stiff_budget", stiff_budget_markdown)
PUSH_WITHOUT_LIMITS = Section("push_without_limits", push_markdown)
