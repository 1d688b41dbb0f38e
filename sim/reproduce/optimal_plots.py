"""The optimal study's figures (docs/optimal.md), one function per PNG, drawn from the study's
rows (:mod:`sim.reproduce.optima`): energy against stiffness for every strategy and both optima,
a map of the cheapest way through and of force feedback's saving over (k, gap), the searches'
convergence, and the price of the sensing protocol against the delay."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from sim.reproduce.optima import (
    FORCE_FEEDBACK,
    OPTIMUM,
    PROBLEMS,
    STRATEGY_LABELS,
    TRACKERS,
    OptimalRow,
    condition_text,
)
from sim.reproduce.plots import STRATEGY_COLORS, or_nan, save_figure
from sim.reproduce.records import CandidateRecord, OptimumRecord, RunRecord
from sim.reproduce.text import fmt

OPTIMAL_ENERGY_PNG = "optimal_energy_vs_k.png"
OPTIMAL_MAP_PNG = "optimal_map.png"
OPTIMAL_CONVERGENCE_PNG = "optimal_convergence.png"
OPTIMAL_SENSING_PRICE_PNG = "optimal_sensing_price.png"

STYLES = {  # the study's strategy label -> (colour, line style, marker)
    "push": (STRATEGY_COLORS["push"], "-", "v"),
    "push_limited": (STRATEGY_COLORS["push_limited"], "-", "v"),
    "avoid": (STRATEGY_COLORS["avoid"], "-", "s"),
    FORCE_FEEDBACK["eq7"]: (STRATEGY_COLORS["force_feedback"], "-", "o"),
    FORCE_FEEDBACK["refined"]: (STRATEGY_COLORS["force_feedback"], "--", "o"),
    OPTIMUM["free"]: ("k", "-", "*"),
    OPTIMUM["after_sensing"]: ("#7f7f7f", "--", "*"),
}
FAMILY_COLORS = {"push": "#d62728", "roll": "#9467bd", "lean": "#8c564b"}
CONVERGENCE_HEADROOM = 2.5  # the convergence plots show costs up to this times the optimum


def winner_text(best: CandidateRecord | None) -> str:
    """What an optimum's best candidate is: its family, or the strategy it replays."""
    if best is None:
        return "—"
    if best.family is not None:
        return f"{best.family} family"
    name = best.strategy or best.source
    return name if best.tracker is None else f"{name} ({best.tracker})"


def energy_vs_k(directory: Path, rows: Sequence[OptimalRow]) -> str:
    """Every strategy's energy and both optima against k1 = k2 (log-log); a run that does not
    traverse is drawn as a cross at what it spent."""
    rows = sorted(rows, key=lambda r: r.condition.k1)
    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    ks = np.array([r.condition.k1 for r in rows])
    for label in STRATEGY_LABELS:
        color, ls, marker = STYLES[label]
        runs = [r.run(label) for r in rows]
        spent = np.array([math.nan if x is None else x.energy_mj or math.nan for x in runs])
        through = np.array([x is not None and x.traversed for x in runs])
        ax.plot(
            ks, np.where(through, spent, np.nan), ls, color=color, marker=marker, ms=5, label=label
        )
        if (~through).any():
            ax.plot(ks[~through], spent[~through], "x", color=color, ms=7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("beam stiffness k1 = k2 (N m/rad)")
    ax.set_ylabel("energy cost (mJ)")
    ax.set_title("Energy vs stiffness, every strategy and both optima (x: did not traverse)")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, ncol=2)
    return save_figure(fig, directory / OPTIMAL_ENERGY_PNG)


def cheapest_map(directory: Path, rows: Sequence[OptimalRow]) -> str:
    """Over the sampled (k, gap) conditions of equal beams, on a grid of the sampled values (a
    cell per condition, blank where none ran): the free optimum's way through (its family, or
    the strategy it replays) with its energy, and force feedback's saving against the best fixed
    choice for each tracker (blue: it saves, red: it costs more)."""
    rows = [r for r in rows if r.condition.k1 == r.condition.k2 and not r.free_shared]
    ks = sorted({r.condition.k1 for r in rows})
    gaps = sorted({r.condition.gap_m for r in rows})
    x = np.array([ks.index(r.condition.k1) for r in rows])
    y = np.array([gaps.index(r.condition.gap_m) for r in rows])
    fig = Figure(figsize=(15, 4.2))
    axes = fig.subplots(1, 3, sharey=True)
    ways = [winner_text(r.winner("free")) for r in rows]
    ax = axes[0]
    for way in dict.fromkeys(ways):
        at = np.array([w == way for w in ways])
        color = FAMILY_COLORS.get(way.removesuffix(" family"), STRATEGY_COLORS["avoid"])
        ax.scatter(x[at], y[at], s=650, marker="s", color=color, label=way, edgecolor="k")
    for r, xx, yy in zip(rows, x, y, strict=True):
        ax.annotate(
            fmt(r.optimum_mj("free"), 1), (xx, yy), ha="center", va="center", fontsize=7, color="w"
        )
    ax.set_title("the cheapest way through: the free optimum (mJ)", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, markerscale=0.4)
    savings = {t: np.array([_pct(r.force_feedback_saving(t)) for r in rows]) for t in TRACKERS}
    outcomes = {t: [_outcome(r.run(FORCE_FEEDBACK[t])) for r in rows] for t in TRACKERS}
    finite = np.concatenate([s[np.isfinite(s)] for s in savings.values()] + [np.zeros(1)])
    span = max(1.0, float(np.max(np.abs(finite))))
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-span, vmax=span)
    points = None
    for ax, tracker in zip(axes[1:], TRACKERS, strict=True):
        v = savings[tracker]
        points = ax.scatter(
            x, y, c=np.nan_to_num(v), s=650, marker="s", cmap="RdBu", norm=norm, edgecolor="k"
        )
        for xx, yy, value, outcome in zip(x, y, v, outcomes[tracker], strict=True):
            dark = not math.isnan(value) and abs(value) > 0.6 * span
            ax.annotate(
                outcome if math.isnan(value) else f"{value:+.0f}%",
                (xx, yy),
                ha="center",
                va="center",
                fontsize=7,
                color="w" if dark else "k",
            )
        ax.set_title(f"force feedback ({tracker}): saving vs best fixed", fontsize=9)
    assert points is not None
    fig.colorbar(points, ax=list(axes[1:]), label="saving (%)", shrink=0.9)
    for ax in axes:
        ax.set_xticks(range(len(ks)), [f"{k:g}" for k in ks])
        ax.set_xlim(-0.6, len(ks) - 0.4)
        ax.set_ylim(-0.6, len(gaps) - 0.4)
        ax.set_xlabel("beam stiffness k1 = k2 (N m/rad)")
    axes[0].set_yticks(range(len(gaps)), [f"{g:g}" for g in gaps])
    axes[0].set_ylabel("gap d (m)")
    fig.savefig(directory / OPTIMAL_MAP_PNG, dpi=110, bbox_inches="tight")
    return OPTIMAL_MAP_PNG


def _outcome(record: RunRecord | None) -> str:
    """What a cell without a saving shows: the run's outcome where it did not traverse."""
    return "—" if record is None or record.traversed else record.outcome


def _pct(fraction: float | None) -> float:
    return math.nan if fraction is None else 100 * fraction


def convergence(directory: Path, rows: Sequence[OptimalRow]) -> str:
    """Per row and problem (a panel each): the best cost found against the evaluations of each
    family's search, beside the best incumbent strategy and the optimum."""
    panels = [(r, p, o) for r in rows for p in PROBLEMS if (o := _optimum(r, p)) is not None]
    fig = Figure(figsize=(10, 2.8 * math.ceil(len(panels) / 2)))
    axes = np.atleast_1d(fig.subplots(math.ceil(len(panels) / 2), 2, squeeze=False)).ravel()
    for ax, (row, problem, optimum) in zip(axes, panels, strict=False):
        top = CONVERGENCE_HEADROOM * optimum.energy_mj
        for family, trail in optimum.convergence.items():
            n = [p[0] for p in trail]
            cost = [min(p[1], 10 * top) for p in trail]
            least = min(p[1] for p in trail)
            label = family if least <= top else f"{family} (best {least:.0f} mJ, off the axis)"
            ax.step(n, cost, where="post", color=FAMILY_COLORS.get(family), label=label)
        through = [c for c in optimum.incumbents if c.traversed]
        if through:
            best = min(through, key=lambda c: c.energy_mj)
            ax.axhline(
                best.energy_mj, color="k", ls=":", lw=1, label=f"best incumbent: {best.source}"
            )
        ax.axhline(optimum.energy_mj, color="k", lw=0.8, label=f"optimum ({optimum.best.source})")
        ax.set_ylim(0.9 * optimum.energy_mj, top)
        ax.set_xlabel("evaluations of the family")
        ax.set_ylabel("best cost (mJ)")
        ax.set_title(f"{problem}: {condition_text(row.condition)}", fontsize=8)
        ax.legend(fontsize=6)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    return save_figure(fig, directory / OPTIMAL_CONVERGENCE_PNG, dpi=110)


def _optimum(row: OptimalRow, problem: str) -> OptimumRecord | None:
    r = None if row.free_shared and problem == "free" else row.run(OPTIMUM[problem])
    return None if r is None else r.optimum


def sensing_price(directory: Path, rows: Sequence[OptimalRow]) -> str:
    """Against the sensorimotor delay, per stiffness: the price of the sensing protocol (the
    after-sensing optimum minus the free one), and force feedback's energy (both trackers)
    beside both optima and avoidance's."""
    by_k: dict[float, list[OptimalRow]] = {}
    for r in rows:
        by_k.setdefault(r.condition.k1, []).append(r)
    fig = Figure(figsize=(11, 3.8))
    price_ax, *energy_axes = fig.subplots(1, 1 + len(by_k))
    for (k, group), ax in zip(sorted(by_k.items()), energy_axes, strict=True):
        group = sorted(group, key=lambda r: r.condition.delay_s)
        delay = [1e3 * r.condition.delay_s for r in group]
        price = [or_nan(r.sensing_price_mj) for r in group]
        price_ax.plot(delay, price, "o-", label=f"k = {k:g}")
        for label in (*FORCE_FEEDBACK.values(), *OPTIMUM.values(), "avoid"):
            color, ls, marker = STYLES[label]
            ax.plot(
                delay,
                [or_nan(r.energy(label)) for r in group],
                ls,
                color=color,
                marker=marker,
                label=label,
            )
        ax.set_title(f"k = {k:g} N m/rad", fontsize=9)
        ax.set_xlabel("sensorimotor delay (ms)")
        ax.set_ylabel("energy cost (mJ)")
        ax.legend(fontsize=6, loc="best")
    price_ax.axhline(0.0, color="k", lw=0.6)
    price_ax.set_xlabel("sensorimotor delay (ms)")
    price_ax.set_ylabel("after-sensing minus free optimum (mJ)")
    price_ax.set_title("price of the sensing protocol", fontsize=9)
    price_ax.legend(fontsize=7)
    return save_figure(fig, directory / OPTIMAL_SENSING_PRICE_PNG)
