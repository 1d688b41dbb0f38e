"""The time-series plots of the GUI (viser's uPlot element), with a cursor at the current time.

uPlot draws what it is given and the server cannot move its cursor, so the cursor is a series
of its own: two extra samples at the current time carrying the plot's y-range, NaN elsewhere
(uPlot skips non-finite points), i.e. a vertical line. Data are decimated to ``max_points`` so
a cursor update stays a few kilobytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

from app.viewer.track import Track, decimate

COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd")
CURSOR_COLOR = "#222222"

Columns = dict[str, np.ndarray]


def _norm(v: np.ndarray) -> np.ndarray:
    """Row norms of (N, 3) with NaN rows (no contact) as 0 N."""
    n = np.linalg.norm(np.nan_to_num(v, nan=0.0), axis=1)
    return n


@dataclass(frozen=True)
class PlotSpec:
    title: str
    labels: tuple[str, ...]
    columns: tuple[str, ...]  # track columns the curves need
    curves: Callable[[Columns], tuple[np.ndarray, ...]]


PLOTS = (
    PlotSpec(
        "Contact force (N)",
        ("|F| total", "|F1| beam 1", "|F2| beam 2"),
        ("contact_force_n", "contact1_force_n", "contact2_force_n"),
        lambda c: (
            c["contact_force_n"],
            _norm(c["contact1_force_n"]),
            _norm(c["contact2_force_n"]),
        ),
    ),
    PlotSpec(
        "Beam angles (deg)",
        ("theta1", "theta2"),
        ("theta1_rad", "theta2_rad"),
        lambda c: (np.degrees(c["theta1_rad"]), np.degrees(c["theta2_rad"])),
    ),
    PlotSpec(
        "Body pitch / roll (deg)",
        ("pitch", "roll"),
        ("pitch_rad", "roll_rad"),
        lambda c: (np.degrees(c["pitch_rad"]), np.degrees(c["roll_rad"])),
    ),
    PlotSpec(
        "Cumulative energy (mJ)",
        ("energy",),
        ("energy_mj",),
        lambda c: (c["energy_mj"],),
    ),
)


def with_cursor(
    t: np.ndarray, curves: tuple[np.ndarray, ...], t_now: float
) -> tuple[np.ndarray, ...]:
    """uPlot data (x, *curves, cursor) with a vertical cursor line at ``t_now``.

    ``t``: (N,) ascending; ``curves``: each (N,), finite. uPlot's ranging breaks on NaN and a
    Float64Array cannot hold null, so the cursor lives on its own scale ``cursor`` locked to
    [0, 1]: it sits at -1 (below the plot, clipped away) except for three samples at ``t_now``
    going -1 -> 2 -> -1, a vertical line through the whole plot. Returns arrays of length N + 3.
    """
    k = int(np.searchsorted(t, t_now, side="right"))
    x = np.concatenate([t[:k], np.full(3, t_now), t[k:]])
    out = [x]
    for c in curves:
        at = float(np.interp(t_now, t, c)) if len(t) else 0.0
        out.append(np.concatenate([c[:k], np.full(3, at), c[k:]]))
    cursor = np.full(len(x), -1.0)
    cursor[k + 1] = 2.0
    out.append(cursor)
    return tuple(out)


class PlotPanel:
    """The uPlot elements of one client's GUI."""

    def __init__(self, gui: viser.GuiApi, *, max_points: int = 200) -> None:
        self.max_points = max_points
        self._t = np.zeros(0)
        self._curves: list[tuple[np.ndarray, ...]] = [tuple() for _ in PLOTS]
        self.handles: list[viser.GuiUplotHandle] = []
        for spec in PLOTS:
            series: list[uplot.Series] = [{"label": "t (s)"}]
            for label, color in zip(spec.labels, COLORS, strict=False):
                series.append({"label": label, "stroke": color, "width": 1.5})
            series.append({"label": "now", "stroke": CURSOR_COLOR, "width": 1.0, "scale": "cursor"})
            empty = with_cursor(np.array([0.0, 1.0]), tuple(np.zeros(2) for _ in spec.labels), 0.0)
            self.handles.append(
                gui.add_uplot(
                    data=empty,
                    series=tuple(series),
                    title=spec.title,
                    scales={"x": {"time": False}, "cursor": {"range": (0.0, 1.0)}},
                    axes=({"label": "t (s)"}, {}),
                    aspect=1.8,
                )
            )

    def set_track(self, track: Track) -> None:
        """Take (decimated) curves from ``track``; call again as a live track grows."""
        names = tuple({"t_s"} | {c for spec in PLOTS for c in spec.columns})
        cols = track.columns(names)
        n = len(cols["t_s"])
        idx = decimate(n, self.max_points)
        cols = {k: v[idx] for k, v in cols.items()}
        self._t = cols["t_s"]
        self._curves = [
            tuple(np.nan_to_num(c, nan=0.0) for c in spec.curves(cols)) for spec in PLOTS
        ]

    def set_time(self, t_now: float) -> None:
        """Redraw every plot with the cursor at ``t_now``."""
        for handle, curves in zip(self.handles, self._curves, strict=True):
            if curves:
                handle.data = with_cursor(self._t, curves, t_now)
