"""The field study's figures (:mod:`sim.reproduce.fields`): each strategy's total energy over the
fields and its energy row by row against the row's stiffness; force feedback's mode and
estimate error against the beams' stiffness and the critical stiffness."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from sim.reproduce.analysis import ESTIMATE_TOLERANCE
from sim.reproduce.fields import (
    FORCE_FEEDBACK,
    MODES,
    FixedPolicy,
    crossed_rows,
    labels_of,
    sensing_labels,
    strategy_totals,
)
from sim.reproduce.plots import STRATEGY_COLORS, save_figure
from sim.reproduce.records import RunRecord

FIELD_ENERGY_PNG = "field_energy.png"
FIELD_SENSING_PNG = "field_sensing.png"
MODE_STYLES = {"pitch": ("^", "#9467bd"), "roll": ("o", "#2ca02c"), "avoid": ("s", "#1f77b4")}
NO_MODE_STYLE = ("x", "#7f7f7f")


def _color(records: Sequence[RunRecord], label: str) -> str:
    """The colour of the strategy behind ``label`` (black for the optimum); force feedback's
    second tracker a lighter green."""
    strategy = next(r.config.strategy for r in records if r.text("strategy") == label)
    if strategy == "force_feedback" and label != FORCE_FEEDBACK[0]:
        return "#98df8a"
    return STRATEGY_COLORS.get(strategy, "#000000")


def _k0_lines(ax: Axes, k0s: Sequence[float], *, horizontal: bool = False) -> None:
    for i, k0 in enumerate(k0s):
        label = "k0 (force feedback's)" if i == 0 else None
        ax.axvline(k0, color="k", ls=":", lw=0.8, label=label)
        if horizontal:
            ax.axhline(k0, color="k", ls=":", lw=0.8)


def field_energy(
    directory: Path,
    records: Sequence[RunRecord],
    *,
    policy: FixedPolicy | None,
    k0s: Sequence[float],
) -> str:
    """Left: each strategy's total over the fields, a dot per traversed field, its mean +- one
    standard deviation, and how many runs were stuck or failed (never drawn as energies).
    Right: the energy of each row of the traversed runs against the row's stiffness
    sqrt(k1 k2), log-log."""
    fig = Figure(figsize=(11, 4.2))
    left, right = fig.subplots(1, 2, gridspec_kw={"width_ratios": (1.1, 1)})
    rng = np.random.default_rng(0)  # the dots' jitter only
    totals = strategy_totals(records)
    for i, t in enumerate(totals):
        color = _color(records, t.label)
        x = i + rng.uniform(-0.15, 0.15, size=t.traversed)
        left.plot(x, t.totals_mj, "o", color=color, ms=3.5, alpha=0.7)
        if t.mean_mj is not None:
            left.errorbar(
                i, t.mean_mj, yerr=t.sd_mj or 0.0, fmt="_", color="k", ms=18, capsize=4, lw=1.2
            )
        lost = [f"{n} {word}" for n, word in ((t.stuck, "stuck"), (t.failed, "failed")) if n]
        if lost:
            left.annotate(
                ", ".join(lost),
                (i, 1.0),
                xycoords=("data", "axes fraction"),
                ha="center",
                va="top",
                fontsize=7,
                color="#d62728",
            )
    if policy is not None:
        left.axhline(
            policy.mean_mj, color="#444444", ls="--", lw=0.8, label=f"best fixed: {policy.strategy}"
        )
        left.legend(fontsize=7, loc="center right")
    left.set_xticks(range(len(totals)), [t.label for t in totals], rotation=20, fontsize=7)
    left.set_ylabel("total energy over the field (mJ)")
    left.set_title("Total per field (dots), mean +- sd (bars)", fontsize=9)

    for label in labels_of(records):
        rows = [
            row
            for r in records
            if r.text("strategy") == label and r.traversed and r.rows is not None
            for row in r.rows
        ]
        if not rows:
            continue
        k = [math.sqrt(row.k1 * row.k2) for row in rows]
        right.plot(
            k, [row.energy_mj for row in rows], ".", color=_color(records, label), label=label
        )
    _k0_lines(right, k0s)
    right.set_xscale("log")
    right.set_yscale("log")
    right.set_xlabel("row stiffness sqrt(k1 k2) (N m/rad)")
    right.set_ylabel("energy spent on the row (mJ)")
    right.set_title("Per row, runs that traversed", fontsize=9)
    right.legend(fontsize=6, ncols=2)
    return save_figure(fig, directory / FIELD_ENERGY_PNG)


def field_sensing(directory: Path, records: Sequence[RunRecord], *, k0s: Sequence[float]) -> str:
    """Left: the rows force feedback (its default tracker where it ran) crossed, at their
    (k1, k2), marked by the mode it chose, with k0. Right: the relative error of each beam's
    k-hat against its k, each tracker."""
    fig = Figure(figsize=(10, 4.2))
    left, right = fig.subplots(1, 2)
    sensing = sensing_labels(records)
    label = sensing[0]
    rows = crossed_rows(records, label)
    for mode in (*MODES, None):
        chosen = [row for row in rows if row.mode == mode]
        if not chosen:
            continue
        marker, color = MODE_STYLES.get(mode or "", NO_MODE_STYLE)
        left.plot(
            [row.k1 for row in chosen],
            [row.k2 for row in chosen],
            marker,
            color=color,
            ls="",
            ms=5,
            label=mode or "no mode",
        )
    _k0_lines(left, k0s, horizontal=True)
    left.set_xscale("log")
    left.set_yscale("log")
    left.set_xlabel("k1 (N m/rad)")
    left.set_ylabel("k2 (N m/rad)")
    left.set_title(f"{label}: the mode chosen per row", fontsize=9)
    left.legend(fontsize=7)

    for label in sensing:
        k, err = [], []
        for row in crossed_rows(records, label):
            if row.estimate is None:
                continue
            for k_true, e in zip((row.k1, row.k2), row.estimate.relative_error, strict=True):
                if e is not None:
                    k.append(k_true)
                    err.append(max(100 * e, 1e-3))  # a log axis: an exact estimate at its floor
        if k:
            right.plot(k, err, ".", color=_color(records, label), label=label)
    right.axhline(100 * ESTIMATE_TOLERANCE, color="k", ls="--", lw=0.8, label="5%")
    _k0_lines(right, k0s)
    right.set_xscale("log")
    right.set_yscale("log")
    right.set_xlabel("beam stiffness k (N m/rad)")
    right.set_ylabel("|k-hat - k| / k (%)")
    right.set_title("Estimate error per beam, row by row", fontsize=9)
    right.legend(fontsize=7)
    return save_figure(fig, directory / FIELD_SENSING_PNG)
