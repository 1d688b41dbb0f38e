"""A PNG of a sweep's aggregate table: one figure per request, matplotlib's Agg backend."""

from __future__ import annotations

import io
from typing import Any

NUMERIC_Y = ("energy_mj", "sim_time_s", "wall_s", "peak_contact_force_n", "final_x_m")


def default_x(varied: list[str], rows: list[dict[str, Any]]) -> str:
    """The first varied parameter with numeric values, else the run index."""
    for name in varied:
        if rows and all(isinstance(r.get(name), int | float) for r in rows):
            return name
    return "index"


def render_png(rows: list[dict[str, Any]], *, x: str, y: str, group: str, title: str) -> bytes:
    """``y`` against ``x``, one series per value of ``group``; failed runs are left out."""
    from matplotlib.figure import Figure  # no pyplot: no global figure state

    fig = Figure(figsize=(7, 4.2), dpi=100)
    ax = fig.add_subplot()
    groups: dict[str, list[tuple[float, float]]] = {}
    for row in rows:
        xv, yv = row.get(x), row.get(y)
        if isinstance(xv, int | float) and isinstance(yv, int | float):
            groups.setdefault(str(row.get(group)), []).append((xv, yv))
    for label, points in sorted(groups.items()):
        points.sort()
        ax.plot([p[0] for p in points], [p[1] for p in points], "o-", label=label, ms=4)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    if groups:
        ax.legend(title=group, fontsize=8)
    else:
        ax.text(0.5, 0.5, "no finished runs yet", ha="center", va="center", transform=ax.transAxes)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png")
    return out.getvalue()
