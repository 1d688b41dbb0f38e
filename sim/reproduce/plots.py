"""The report's matplotlib figures, one function per PNG: each draws from typed records (and the
analysis' rows), writes ``directory / <its file name>`` and returns that name."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from sim.reproduce.analysis import estimation_table, table4_rows
from sim.reproduce.records import K0Record, RunRecord, phase_mj
from sim.reproduce.text import and_list
from sim.studies import FIG6_FREQUENCY_HZ, FIG8_EXTRA_DELAYS_MS, TABLE2_FREQUENCY_HZ

FIG6_PNG = "fig6.png"
FIG8_PNG = "fig8.png"
KSWEEP_PNG = "ksweep.png"
TABLE3_PNG = "table3.png"
TABLE4_ENERGY_PNG = "table4_energy.png"
TABLE4_SERIES_PNG = "table4_series.png"

STRATEGY_COLORS = {
    "push": "#d62728",
    "push_limited": "#ff7f0e",
    "avoid": "#1f77b4",
    "force_feedback": "#2ca02c",
}


def save_figure(fig: Figure, path: Path, *, dpi: int = 120) -> str:
    """Lay out and write a figure; its file name. Figures are built without pyplot, so no
    backend or global figure list is involved."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path.name


def fig6(
    directory: Path,
    *,
    y_zero: Sequence[RunRecord],
    exact_y: Sequence[RunRecord],
    bound_pct: float | None,
) -> str:
    """Figure 6: mean error (e1 + e2) / 2 against amplitude with Y assumed 0, beside table 2's
    runs with exact Y; shaded +- one standard deviation over trials."""
    fig = Figure(figsize=(5, 3.5))
    ax = fig.subplots()
    for records, label, color in (
        (y_zero, f"Y assumed 0 ({FIG6_FREQUENCY_HZ:g} Hz)", "#1f77b4"),
        (exact_y, f"exact Y ({TABLE2_FREQUENCY_HZ:g} Hz)", "#999999"),
    ):
        if not records:
            continue
        rows = estimation_table(records, "amplitude_mm")
        a = np.array([r.value for r in rows], dtype=float)
        m = np.array([r.mean_err_pct for r in rows])
        sd = np.array([r.mean_err_sd_pct for r in rows])
        ax.plot(a, m, "o-", color=color, label=label)
        ax.fill_between(a, m - sd, m + sd, color=color, alpha=0.2)
    if bound_pct is not None:
        ax.axhline(bound_pct, color="k", ls=":", lw=1, label=f"paper's bound {bound_pct:g}%")
    ax.set_xlabel("lateral oscillation amplitude (mm)")
    ax.set_ylabel("mean relative error (e1 + e2)/2 (%)")
    ax.set_title("Figure 6: estimation with position-sensing error")
    ax.legend(fontsize=8)
    return save_figure(fig, directory / FIG6_PNG)


@dataclass(frozen=True)
class DelayOptima:
    """The optimiser's optima on figure 8's beams (docs/optimal.md): after sensing by delay (ms),
    and free (which does not depend on the delay)."""

    after_sensing_mj: Mapping[int, float]
    free_mj: float | None


def fig8(
    directory: Path,
    records: Sequence[RunRecord],
    *,
    avoid_stiff_mj: float | None,
    optima: DelayOptima | None = None,
) -> str:
    """Figure 8: force feedback's energy on stiff beams against delay, stacked by actuator and by
    phase, with avoidance's cost and, where the optimal study ran these beams, the optima."""
    recs = sorted(records, key=lambda r: r.number("delay_ms"))
    d = [str(r.label("delay_ms")) for r in recs]
    nan = math.nan
    by_actuator = {
        "x": [nan if r.energy is None else r.energy.x_mj for r in recs],
        "roll": [nan if r.energy is None else r.energy.roll_mj for r in recs],
        "pitch": [nan if r.energy is None else r.energy.pitch_mj for r in recs],
    }
    by_phase = {
        phase: [or_nan(phase_mj(r.energy, phase)) for r in recs]
        for phase in ("approach", "sensing_and_delay", "traversal")
    }
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 2, sharey=True)
    for ax, parts, colors in (
        (axes[0], by_actuator, ("#8c564b", "#e377c2", "#17becf")),
        (axes[1], by_phase, ("#bbbbbb", "#ff7f0e", "#2ca02c")),
    ):
        bottom = np.zeros(len(d))
        for (k, vals), color in zip(parts.items(), colors, strict=True):
            v = np.nan_to_num(np.array(vals, dtype=float))
            ax.bar(d, v, bottom=bottom, color=color, label=k.replace("_", " "))
            bottom += v
        ax.set_xlabel("sensorimotor delay (ms)")
    if avoid_stiff_mj is not None:
        axes[1].axhline(avoid_stiff_mj, color=STRATEGY_COLORS["avoid"], lw=1.5, label="avoid")
    if optima is not None:
        at = [i for i, r in enumerate(recs) if r.number("delay_ms") in optima.after_sensing_mj]
        axes[1].plot(
            at,
            [optima.after_sensing_mj[int(recs[i].number("delay_ms"))] for i in at],
            "k*",
            ms=10,
            label="after-sensing optimum",
        )
        if optima.free_mj is not None:
            axes[1].axhline(optima.free_mj, color="k", ls=":", lw=1, label="free optimum")
    axes[0].set_ylabel("energy cost (mJ)")
    axes[0].set_title("Figure 8: by actuator (stiff beams)")
    axes[1].set_title(f"by phase; {and_list(FIG8_EXTRA_DELAYS_MS)} ms beyond the paper")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, directory / FIG8_PNG)


def or_nan(value: float | None) -> float:
    return math.nan if value is None else value


KSWEEP_STYLES = {  # strategy label of the sweep -> (colour, line style)
    "push": (STRATEGY_COLORS["push"], "-"),
    "avoid": (STRATEGY_COLORS["avoid"], "-"),
    "force_feedback": (STRATEGY_COLORS["force_feedback"], "-"),
    "force_feedback, quasi-static plan": (STRATEGY_COLORS["force_feedback"], ":"),
}


def ksweep(directory: Path, records: Sequence[RunRecord], k0: K0Record | None) -> str:
    """Energy against beam stiffness per strategy (log-log; a run that does not traverse is left
    out), force feedback's mode marked, and both k0 crossings."""
    fig = Figure(figsize=(6.5, 4))
    ax = fig.subplots()
    for label, (color, ls) in KSWEEP_STYLES.items():
        recs = sorted(
            (r for r in records if r.text("strategy") == label), key=lambda r: r.number("k")
        )
        if not recs:
            continue
        k = [r.number("k") for r in recs]
        e = [r.energy_mj if r.energy_mj is not None and r.traversed else np.nan for r in recs]
        ax.plot(k, e, ls, color=color, label=label)
        for kk, ee, r in zip(k, e, recs, strict=True):
            if label.startswith("force_feedback") and r.mode in ("pitch", "roll"):
                ax.plot(kk, ee, "^" if r.mode == "pitch" else "o", color=color, ms=4)
    if k0 and k0.numeric:
        ax.axvline(k0.numeric, color="k", ls=":", lw=0.8, label="k0, quasi-static crossing")
    if k0 and k0.numeric_damping_aware:
        ax.axvline(
            k0.numeric_damping_aware,
            color="k",
            ls="--",
            lw=0.8,
            label="k0, damping-aware crossing (force feedback's)",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("beam stiffness k1 = k2 (N m/rad)")
    ax.set_ylabel("energy cost (mJ)")
    ax.set_title("Energy vs stiffness (force feedback: ^ pitch, o roll)")
    ax.legend(fontsize=7)
    return save_figure(fig, directory / KSWEEP_PNG)


def table3(directory: Path, records: Sequence[RunRecord]) -> str:
    """Table 3's e1 + e2 against the sensing time."""
    rows = estimation_table(records, "sensing_time_ms")
    fig = Figure(figsize=(5, 3.5))
    ax = fig.subplots()
    ax.plot([r.value for r in rows], [r.sum_err_pct for r in rows], "o-")
    ax.set_xscale("log")
    ax.set_xlabel("sensing time T_s (ms)")
    ax.set_ylabel("e1 + e2 (%)")
    ax.set_title("Table 3: estimation error vs sensing time")
    return save_figure(fig, directory / TABLE3_PNG)


def table4_energy(directory: Path, records: Sequence[RunRecord]) -> str:
    """Table 4 as bars: per strategy, stiff (solid) and flimsy (hatched), the outcome written on
    a run that did not traverse."""
    rows = table4_rows(records)
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    x = np.arange(len(rows))
    for j, (beams, hatch) in enumerate((("stiff", ""), ("flimsy", "//"))):
        vals = [row.cell(beams).energy_mj or 0.0 for row in rows]
        bars = ax.bar(
            x + (j - 0.5) * 0.38,
            vals,
            0.38,
            label=f"{beams} beams",
            hatch=hatch,
            color=[STRATEGY_COLORS[row.strategy] for row in rows],
            edgecolor="k",
        )
        for bar, row in zip(bars, rows, strict=True):
            if row.cell(beams).outcome != "traversed":
                ax.annotate(
                    row.cell(beams).outcome or "?",
                    (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    rotation=90,
                )
    ax.set_xticks(x, [row.strategy for row in rows], fontsize=8)
    ax.set_ylabel("energy cost (mJ)")
    ax.set_yscale("symlog", linthresh=10)
    ax.set_title("Table 4: energy per strategy (solid stiff, hatched flimsy)")
    return save_figure(fig, directory / TABLE4_ENERGY_PNG)


def table4_series(directory: Path, records: Sequence[RunRecord]) -> str:
    """Contact force, pitch and roll against time, per strategy, stiff and flimsy beams."""
    fig = Figure(figsize=(10, 7))
    axes = fig.subplots(3, 2, sharex=True)
    for col, beams in enumerate(("stiff", "flimsy")):
        for r in records:
            if r.text("beams") != beams or r.series is None:
                continue
            s, color = r.series, STRATEGY_COLORS[r.text("strategy")]
            t = np.array(s.t_s)
            axes[0, col].plot(t, s.contact_force_n, color=color, lw=1, label=r.text("strategy"))
            axes[1, col].plot(t, np.degrees(s.pitch_rad), color=color, lw=1)
            axes[2, col].plot(t, np.degrees(s.roll_rad), color=color, lw=1)
        axes[0, col].set_title(f"{beams} beams")
        axes[2, col].set_xlabel("time (s)")
    axes[0, 0].set_ylabel("contact force (N)")
    axes[1, 0].set_ylabel("pitch (deg, <0 nose up)")
    axes[2, 0].set_ylabel("roll (deg)")
    axes[0, 0].legend(fontsize=7)
    return save_figure(fig, directory / TABLE4_SERIES_PNG, dpi=110)
