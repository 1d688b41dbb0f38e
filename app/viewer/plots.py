"""The time-series plots of the GUI (viser's uPlot element), with a cursor at the current time.

uPlot draws what it is given and the server cannot move its cursor, so the cursor is a series
of its own on a scale locked to [0, 1]: a vertical line at the current time (see
:func:`with_verticals`). The run's moments (first contact, estimate, control start) are
vertical lines drawn the same way. Data are decimated to ``max_points`` so a cursor update
stays a few kilobytes.

Compared runs are overlaid, dashed, on one time axis: every run's curves are resampled on a
common grid from 0 to the longest run's end (a shorter run holds its last value; uPlot cannot
draw gaps in the typed arrays viser sends).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

from app.viewer.moments import Moment
from app.viewer.summary import RUN_NAMES
from app.viewer.track import Track, decimate

COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd")
CURSOR_COLOR = "#222222"
MOMENT_COLORS = ("#e377c2", "#ff7f0e", "#17becf")  # first contact, estimate, control start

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


def with_verticals(
    t: np.ndarray, curves: tuple[np.ndarray, ...], times: tuple[float, ...]
) -> tuple[np.ndarray, ...]:
    """uPlot data (x, *curves, *lines) with one vertical line series per entry of ``times``.

    ``t``: (N,) ascending; ``curves``: each (N,), finite. uPlot's ranging breaks on NaN and a
    Float64Array cannot hold null, so each line lives on the scale ``cursor`` locked to [0, 1]:
    it sits at -1 (below the plot, clipped away) except for three samples at its time going
    -1 -> 2 -> -1, a vertical line through the whole plot; the curves get the same three
    samples, interpolated. Returns arrays of length N + 3 len(times).
    """
    x = np.asarray(t, dtype=float)
    cs = [np.asarray(c, dtype=float) for c in curves]
    lines: list[np.ndarray] = []
    for t_line in times:
        k = int(np.searchsorted(x, t_line, side="right"))
        cs = [
            np.insert(c, k, np.full(3, float(np.interp(t_line, x, c)) if len(x) else 0.0))
            for c in cs
        ]
        lines = [np.insert(line, k, np.full(3, -1.0)) for line in lines]
        x = np.insert(x, k, np.full(3, t_line))
        line = np.full(len(x), -1.0)
        line[k + 1] = 2.0
        lines.append(line)
    return (x, *cs, *lines)


def with_cursor(
    t: np.ndarray, curves: tuple[np.ndarray, ...], t_now: float
) -> tuple[np.ndarray, ...]:
    """uPlot data (x, *curves, cursor) with a vertical cursor line at ``t_now``."""
    return with_verticals(t, curves, (t_now,))


def common_time(tracks_t: list[np.ndarray], max_points: int) -> np.ndarray:
    """The time grid the plots share: one run's decimated sample times, or for several runs
    ``max_points`` even steps from 0 to the longest run's end."""
    if len(tracks_t) == 1:
        t = tracks_t[0]
        return t[decimate(len(t), max_points)]
    end = max((float(t[-1]) for t in tracks_t if len(t)), default=1.0)
    return np.linspace(0.0, end, max_points)


class PlotPanel:
    """The uPlot elements of one client's GUI: the runs' curves, the first run's moments and
    the cursor."""

    def __init__(self, gui: viser.GuiApi, *, max_points: int = 200) -> None:
        self.max_points = max_points
        self._t = np.zeros(0)
        self._curves: list[tuple[np.ndarray, ...]] = [tuple() for _ in PLOTS]
        self._moments: tuple[Moment, ...] = ()
        self._layout: tuple[int, tuple[str, ...]] = (1, ())  # runs, moment labels
        self.handles: list[viser.GuiUplotHandle] = []
        for spec in PLOTS:
            empty = with_cursor(np.array([0.0, 1.0]), tuple(np.zeros(2) for _ in spec.labels), 0.0)
            self.handles.append(
                gui.add_uplot(
                    data=empty,
                    series=_series(spec, 1, ()),
                    title=spec.title,
                    scales={"x": {"time": False}, "cursor": {"range": (0.0, 1.0)}},
                    axes=({"label": "t (s)"}, {}),
                    aspect=1.8,
                )
            )

    def set_tracks(self, tracks: list[Track], moments: tuple[Moment, ...] = ()) -> None:
        """Take (decimated) curves from ``tracks`` (the first is the tab's run, the others
        compared runs) and the first run's ``moments``; call again as a live track grows."""
        names = tuple({"t_s"} | {c for spec in PLOTS for c in spec.columns})
        columns = [track.columns(names) for track in tracks]
        self._t = common_time([c["t_s"] for c in columns], self.max_points)
        curves: list[list[np.ndarray]] = [[] for _ in PLOTS]
        for cols in columns:
            for j, spec in enumerate(PLOTS):
                for c in spec.curves(cols):
                    y = np.nan_to_num(c, nan=0.0)
                    curves[j].append(np.interp(self._t, cols["t_s"], y) if len(y) else self._t * 0)
        self._curves = [tuple(c) for c in curves]
        self._moments = moments
        layout = (len(tracks), tuple(m.label for m in moments))
        if layout != self._layout:
            self._layout = layout
            for spec, handle in zip(PLOTS, self.handles, strict=True):
                handle.series = _series(spec, len(tracks), layout[1])

    def set_track(self, track: Track) -> None:
        """One run, no moments."""
        self.set_tracks([track])

    def set_time(self, t_now: float) -> None:
        """Redraw every plot with the cursor at ``t_now``."""
        times = (*(m.t_s for m in self._moments), t_now)
        for handle, curves in zip(self.handles, self._curves, strict=True):
            if curves:
                handle.data = with_verticals(self._t, curves, times)


def _series(spec: PlotSpec, n_runs: int, moments: tuple[str, ...]) -> tuple[uplot.Series, ...]:
    """uPlot's series: time, each run's curves (the first solid, compared runs dashed and
    named by letter), the moments and the cursor, all lines on the ``cursor`` scale."""
    series: list[uplot.Series] = [{"label": "t (s)"}]
    for r in range(n_runs):
        suffix = f" ({RUN_NAMES[r]})" if n_runs > 1 else ""
        for label, color in zip(spec.labels, COLORS, strict=False):
            line: uplot.Series = {"label": label + suffix, "stroke": color, "width": 1.5}
            if r:
                line["dash"] = (6.0, 4.0)
            series.append(line)
    for label, color in zip(moments, MOMENT_COLORS, strict=False):
        series.append(
            {"label": label, "stroke": color, "width": 1.0, "dash": (3.0, 3.0), "scale": "cursor"}
        )
    series.append({"label": "now", "stroke": CURSOR_COLOR, "width": 1.0, "scale": "cursor"})
    return tuple(series)
