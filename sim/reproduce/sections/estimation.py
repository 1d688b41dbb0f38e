"""Stiffness estimation (paper section 3.2): tables 1-3 and figure 6 beside the paper's values,
and, beyond the paper, the adaptive sensing window beside the paper's fixed one."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import sim.reproduce.plots as plots
from sim.config import SensingConfig
from sim.reproduce.analysis import ESTIMATE_TOLERANCE, estimation_table, window_comparison
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements, RunRecord
from sim.reproduce.section import Section, image
from sim.reproduce.text import fmt
from sim.reproduce.verdicts import (
    Claim,
    estimates_mostly_within,
    position_error_grows,
    position_error_stays_bounded,
    sensing_time_knee,
)
from sim.studies import (
    ESTIMATION_K,
    FIG6_FREQUENCY_HZ,
    TABLE1_AMPLITUDE_MM,
    TABLE2_FREQUENCY_HZ,
    TABLE3_SENSING_TIMES_MS,
)

# study -> (the label that varies, its unit, the section's title)
TABLES = {
    "table1": (
        "frequency_hz",
        "Hz",
        f"Table 1: estimation vs oscillation frequency (A = {TABLE1_AMPLITUDE_MM:g} mm)",
    ),
    "table2": (
        "amplitude_mm",
        "mm",
        f"Table 2: estimation vs oscillation amplitude (f = {TABLE2_FREQUENCY_HZ:g} Hz)",
    ),
    "fig6": (
        "amplitude_mm",
        "mm",
        f"Figure 6: estimation with Y assumed 0 (f = {FIG6_FREQUENCY_HZ:g} Hz)",
    ),
    "table3": (
        "sensing_time_ms",
        "ms",
        f"Table 3: estimation vs sensing time (f = {TABLE2_FREQUENCY_HZ:g} Hz, "
        f"A = {TABLE1_AMPLITUDE_MM:g} mm)",
    ),
}
FIGURES = {"fig6": ("Figure 6", plots.FIG6_PNG), "table3": ("Table 3", plots.TABLE3_PNG)}


def oscillation_runs(m: Measurements) -> list[RunRecord]:
    """Tables 1-2's runs: random oscillation, exact position, the paper's fixed window."""
    return [*m.records("table1"), *m.records("table2")]


def estimation_claims(m: Measurements) -> list[Claim]:
    claims = []
    if oscillation_runs(m):
        claims.append(estimates_mostly_within(oscillation_runs(m)))
    if m.has("fig6"):
        rows = estimation_table(m.records("fig6"), "amplitude_mm")
        claims.append(position_error_stays_bounded(rows))
        if len(rows) >= 2:
            claims.append(position_error_grows(rows))
    if m.has("table3"):
        rows = estimation_table(m.records("table3"), "sensing_time_ms")
        if set(TABLE3_SENSING_TIMES_MS) <= {r.value for r in rows}:
            claims.append(sensing_time_knee(rows))
    return claims


def estimation_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    made = []
    if m.has("fig6"):
        made.append(
            plots.fig6(
                directory,
                y_zero=m.records("fig6"),
                exact_y=m.records("table2"),
                bound_pct=paper.fig6_bound_pct,
            )
        )
    if m.has("table3"):
        made.append(plots.table3(directory, m.records("table3")))
    return made


def _table_md(
    records: Sequence[RunRecord], *, study: str, key: str, unit: str, paper: PaperValues
) -> list[str]:
    lines = [
        f"| {key} | trials | k1 ours (e1) | k1 paper (e1) | k2 ours (e2) | k2 paper (e2) | "
        "mean error ± sd | sensing used | traversed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in estimation_table(records, key):
        p = paper.estimation_row(study, key, row.value)
        pk1, pe1, pk2, pe2 = (None,) * 4 if p is None else (p.k1, p.e1_pct, p.k2, p.e2_pct)
        lines.append(
            f"| {row.value:g} {unit} | {row.trials} | {fmt(row.k1)} ({fmt(row.e1_pct, 1)}%) "
            f"| {fmt(pk1)} ({fmt(pe1, 1)}%) "
            f"| {fmt(row.k2)} ({fmt(row.e2_pct, 1)}%) "
            f"| {fmt(pk2)} ({fmt(pe2, 1)}%) "
            f"| {fmt(row.mean_err_pct, 1)} ± {fmt(row.mean_err_sd_pct, 1)}% "
            f"| {fmt(row.sensing_used_ms, 0)} ms "
            f"| {row.traversed}/{row.trials} |"
        )
    return lines


def estimation_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    md: list[str] = []
    for study, (key, unit, title) in TABLES.items():
        if not m.has(study):
            continue
        md += [
            f"## {title}",
            "",
            f"k1 = k2 = {ESTIMATION_K:g} N m/rad; errors are relative, mean over trials.",
            "",
        ]
        md += _table_md(m.records(study), study=study, key=key, unit=unit, paper=paper)
        md.append("")
        if study in FIGURES:
            alt, name = FIGURES[study]
            md += [image(alt, name, figures), ""]
    return md


def adaptive_markdown(m: Measurements, paper: PaperValues, figures: str) -> list[str]:
    """Tables 1-2's conditions: the paper's fixed window beside the adaptive one."""
    if not m.has("adaptive"):
        return []
    sensing_ms = 1e3 * SensingConfig().sensing_time_s
    within = f"within {ESTIMATE_TOLERANCE:.0%}"
    md = [
        "## Beyond the paper: the adaptive sensing window",
        "",
        f"The force-feedback strategy's default keeps sensing past T_s = {sensing_ms:g} ms, "
        "sample by sample, until each beam has been pushed (in contact and visibly deflected; "
        "docs/strategies.md); the paper's studies (tables 1-2 above) use the fixed window. Per "
        f"condition, over k1 and k2 of every trial: estimates {within}, estimates with the beam "
        "never pushed (k unobservable, counted as misses above), mean error of the others, mean "
        "sensing time used.",
        "",
        f"| condition | fixed: {within} | fixed: unobservable | fixed: mean error | adaptive: "
        f"{within} | adaptive: unobservable | adaptive: mean error | adaptive: sensing used |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in window_comparison(oscillation_runs(m), m.records("adaptive")):
        key, sf, sa = row.condition, row.fixed, row.adaptive
        name = "**all**" if key is None else f"{key[0]:g} Hz, {key[1]:g} mm"
        fixed_cells = (
            ["—"] * 3
            if sf is None
            else [
                f"{fmt(sf.within_pct, 0)}%",
                f"{fmt(sf.unobserved_pct, 0)}%",
                f"{fmt(sf.mean_err_pct, 1)}%",
            ]
        )
        md.append(
            f"| {name} | "
            + " | ".join(fixed_cells)
            + f" | {fmt(sa.within_pct, 0)}% | {fmt(sa.unobserved_pct, 0)}% | "
            f"{fmt(sa.mean_err_pct, 1)}% | {fmt(sa.used_ms, 0)} ms |"
        )
    return md + [""]


ESTIMATION = Section(
    "estimation", estimation_markdown, claims=estimation_claims, plots=estimation_plots
)
ADAPTIVE = Section("adaptive", adaptive_markdown)
