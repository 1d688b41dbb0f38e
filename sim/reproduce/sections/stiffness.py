"""Beam stiffness: the critical stiffness k0 (paper section 2.5, docs/landscape.md) and,
beyond the paper, every strategy's energy over a sweep of stiffness."""

from __future__ import annotations

from pathlib import Path

import sim.reproduce.plots as plots
from sim.reproduce.analysis import closed_form_height_for, sweep_grid
from sim.reproduce.computed import CRITICAL_STIFFNESS
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements, phase_mj
from sim.reproduce.section import Section, image
from sim.reproduce.text import fmt
from sim.reproduce.verdicts import Claim, critical_stiffness_separates


def ksweep_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    return (
        [plots.ksweep(directory, m.records("ksweep"), m.value(CRITICAL_STIFFNESS))]
        if m.has("ksweep")
        else []
    )


def ksweep_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    """Energy per strategy and stiffness, force feedback's mode beside its energy."""
    if not m.has("ksweep"):
        return []
    records = m.records("ksweep")
    grid = sweep_grid(records)
    delays = {r.config.control.sensorimotor_delay_s for r in records}
    delay = f", Delta_t = {1e3 * delays.pop():g} ms" if len(delays) == 1 else ""
    md = [
        "## Beyond the paper: energy vs beam stiffness",
        "",
        f"No oscillation{delay}. Force feedback plans with the beams' damping at the "
        "reference's pace and a price on backing off (default), or on the paper's quasi-static "
        "cost; its mode is given beside its energy.",
        "",
        "| k (N m/rad) | " + " | ".join(grid.strategies) + " | force_feedback: planned / spent "
        "from control start |",
        "|---" * (len(grid.strategies) + 2) + "|",
    ]
    for k in grid.ks:
        row = []
        for strategy in grid.strategies:
            r = grid.cell(strategy, k)
            if r is None or r.energy is None:
                row.append("—")
                continue
            text = f"{fmt(r.energy.total_mj, 1)} mJ"
            if not r.traversed:
                text += f" ({r.outcome})"
            if strategy.startswith("force_feedback") and r.mode:
                text += f", {r.mode}"
            row.append(text)
        ff = grid.cell("force_feedback", k)
        planned = None if ff is None else ff.plan_cost_mj
        spent = None if ff is None else phase_mj(ff.energy, "traversal")
        row.append(f"{fmt(planned, 1)} / {fmt(spent, 1)} mJ")
        md.append(f"| {k:g} | " + " | ".join(row) + " |")
    return md + ["", image("Energy vs stiffness", plots.KSWEEP_PNG, figures), ""]


def k0_claims(m: Measurements) -> list[Claim]:
    k0 = m.value(CRITICAL_STIFFNESS)
    return [] if k0 is None else [critical_stiffness_separates(k0)]


def k0_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    k0 = m.value(CRITICAL_STIFFNESS)
    if k0 is None:
        return []
    md = [
        "## Critical stiffness k0",
        "",
        "| | ours | paper |",
        "|---|---|---|",
        f"| closed form M g h_c (1 - d/2b) / acos(H/L)^2, H = H_o - c | {k0.closed_form:.4f} "
        f"N m/rad | {fmt(paper.k0)} N m/rad |",
        f"| landscape crossing (pitch cost = roll cost = {fmt(k0.roll_cost_mj, 2)} mJ) "
        f"| {fmt(k0.numeric, 4)} N m/rad | — |",
        "| landscape crossing on force feedback's damping-aware cost (beyond the paper; "
        f"{fmt(k0.damping_aware_cost_mj, 2)} mJ) "
        f"| {fmt(k0.numeric_damping_aware, 4)} N m/rad | — |",
        "",
        "The closed form takes H as the level body's bottom, H_o - c, and the similar-triangle "
        "roll barrier; on the landscape the roll barrier is the CoM lift to the clearing roll "
        "on the grid, and the pitch barrier sits at the target, where both beams are still "
        "pressed under the body.",
    ]
    height = None if paper.k0 is None else closed_form_height_for(paper.k0)
    if paper.k0 is not None and height is not None:
        md[-1] += (
            f" Neither reading of the listed parameters gives the printed {paper.k0:g} N m/rad "
            f"(the closed form would need H = {height:.3f} m, against "
            f"{k0.closed_form_height_m:.3f} m)."
        )
    return md + [""]


KSWEEP = Section("ksweep", ksweep_markdown, plots=ksweep_plots)
K0 = Section("k0", k0_markdown, claims=k0_claims)
