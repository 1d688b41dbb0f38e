"""Figure 8 (paper section 3.4): force feedback's energy on stiff beams against the
sensorimotor delay, by actuator and by phase; and, beyond the paper, the shortest delays the
protocol allows."""

from __future__ import annotations

from pathlib import Path

import sim.reproduce.plots as plots
from sim.reproduce.optima import optimal_rows
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements, phase_mj
from sim.reproduce.section import Section, image
from sim.reproduce.text import and_list, fmt
from sim.reproduce.verdicts import Claim, energy_rises_with_delay
from sim.studies import FIG8_EXTRA_DELAYS_MS


def fig8_claims(m: Measurements) -> list[Claim]:
    return [energy_rises_with_delay(m.records("fig8"))] if m.has("fig8") else []


def fig8_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    if not m.has("fig8"):
        return []
    avoid = m.find("table4", strategy="avoid", beams="stiff")
    return [
        plots.fig8(
            directory,
            m.records("fig8"),
            avoid_stiff_mj=None if avoid is None else avoid.energy_mj,
            optima=delay_optima(m),
        )
    ]


def delay_optima(m: Measurements) -> plots.DelayOptima | None:
    """The optimal study's optima on figure 8's beams (its first run's), by delay: the
    after-sensing optimum at each delay the study ran, and the free one."""
    runs = m.records("fig8")
    if not runs or not m.has("optimal"):
        return None
    beams = runs[0].config.beams
    rows = [
        r
        for r in optimal_rows(m.records("optimal"))
        if (r.condition.k1, r.condition.k2, r.condition.gap_m) == (beams.k1, beams.k2, beams.gap)
    ]
    after = {
        round(1e3 * r.condition.delay_s): e
        for r in rows
        if (e := r.optimum_mj("after_sensing")) is not None
    }
    free = next((e for r in rows if (e := r.optimum_mj("free")) is not None), None)
    return plots.DelayOptima(after_sensing_mj=after, free_mj=free) if after or free else None


def fig8_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    if not m.has("fig8"):
        return []
    md = [
        "## Figure 8: energy vs sensorimotor delay (stiff beams)",
        "",
        "| delay | total | X | roll | pitch | approach | sensing and delay | control "
        "| outcome | mode |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(m.records("fig8"), key=lambda r: r.number("delay_ms")):
        e = r.energy
        cells = (
            [None] * 7
            if e is None
            else [
                e.total_mj,
                e.x_mj,
                e.roll_mj,
                e.pitch_mj,
                phase_mj(e, "approach"),
                phase_mj(e, "sensing_and_delay"),
                phase_mj(e, "traversal"),
            ]
        )
        total, *parts = (fmt(v, 1) for v in cells)
        md.append(
            f"| {r.label('delay_ms')} ms | {total} mJ | "
            + " | ".join(parts)
            + f" | {r.outcome} | {r.mode} |"
        )
    return md + [
        "",
        "The paper plots this (Figure 8) without printing numbers: energy rises with delay. "
        f"The {and_list(FIG8_EXTRA_DELAYS_MS)} ms rows (T_s and 2 T_s, the shortest delays the "
        "protocol allows) go beyond the paper. Until control starts the robot keeps pushing; the "
        "X work of that phase winds up the beams' springs, which can return only part of it to "
        "the roll.",
        "",
        image("Figure 8", plots.FIG8_PNG, figures),
        "",
    ]


FIG8 = Section("fig8", fig8_markdown, claims=fig8_claims, plots=fig8_plots)
