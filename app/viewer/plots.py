"""The time-series plots of the GUI (viser's uPlot element), with a cursor at the current time.

uPlot draws what it is given and the server cannot move its cursor, so the cursor is a series
of its own on a scale locked to [0, 1]: a vertical line at the current time (see
:func:`with_verticals`). The run's moments (first contact, estimate, control start) are
vertical lines drawn the same way. Data are decimated to ``max_points`` so a cursor update
stays a few kilobytes.

In a field the per-beam curves are those of the row the body is at in each sample (its left and
right beam, ``app.viewer.field.rows_of``), so one pair of curves runs through every row; the
instants the body reaches each row are vertical lines like the moments. For one row they are
beam 1's and beam 2's.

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

from app.viewer.field import FieldRow, rows_of
from app.viewer.moments import Moment
from app.viewer.summary import RUN_NAMES
from app.viewer.track import Track, decimate

COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd")
CURSOR_COLOR = "#222222"
MOMENT_COLORS = {"first contact": "#e377c2", "estimate": "#ff7f0e", "control start": "#17becf"}
ROW_COLOR = "#8c8c8c"  # a field's row entries ("row 2", ...)
POINTS_PER_ROW = 200  # the plots' resolution grows with a field's length, up to MAX_POINTS
MAX_POINTS = 600

Columns = dict[str, np.ndarray]


def _norm(v: np.ndarray) -> np.ndarray:
    """Row norms of (N, 3) with NaN rows (no contact) as 0 N."""
    n = np.linalg.norm(np.nan_to_num(v, nan=0.0), axis=1)
    return n


def row_beams(track: Track, rows: tuple[FieldRow, ...], columns: Columns) -> Columns:
    """The current row's beams per sample: ``theta_left_rad``, ``theta_right_rad`` (N,) and
    ``contact_left_force_n``, ``contact_right_force_n`` (N, 3), taken from beam 2r+1 and 2r+2
    where the body is at row r (``columns`` holds the track's ``x_m`` and every beam's series)."""
    n_rows = track.n_beams // 2
    at = np.minimum(rows_of(rows, columns["x_m"]), n_rows - 1)
    idx = np.arange(len(at))
    out: Columns = {}
    for side, offset in (("left", 1), ("right", 2)):
        theta = np.stack([columns[f"theta{2 * r + offset}_rad"] for r in range(n_rows)])
        force = np.stack([columns[f"contact{2 * r + offset}_force_n"] for r in range(n_rows)])
        out[f"theta_{side}_rad"] = theta[at, idx]
        out[f"contact_{side}_force_n"] = force[at, idx]
    return out


@dataclass(frozen=True)
class PlotSpec:
    title: str
    labels: tuple[str, ...]
    field_labels: tuple[str, ...]  # in a field, the labels of the curves
    columns: tuple[str, ...]  # track columns the curves need (beyond every beam's series)
    curves: Callable[[Columns], tuple[np.ndarray, ...]]


PLOTS = (
    PlotSpec(
        "Contact force (N)",
        ("|F| total", "|F1| beam 1", "|F2| beam 2"),
        ("|F| total", "|F| row's left beam", "|F| row's right beam"),
        ("contact_force_n",),
        lambda c: (
            c["contact_force_n"],
            _norm(c["contact_left_force_n"]),
            _norm(c["contact_right_force_n"]),
        ),
    ),
    PlotSpec(
        "Beam angles (deg)",
        ("theta1", "theta2"),
        ("theta row's left", "theta row's right"),
        (),
        lambda c: (np.degrees(c["theta_left_rad"]), np.degrees(c["theta_right_rad"])),
    ),
    PlotSpec(
        "Body pitch / roll (deg)",
        ("pitch", "roll"),
        ("pitch", "roll"),
        ("pitch_rad", "roll_rad"),
        lambda c: (np.degrees(c["pitch_rad"]), np.degrees(c["roll_rad"])),
    ),
    PlotSpec(
        "Cumulative energy (mJ)",
        ("energy",),
        ("energy",),
        ("energy_mj",),
        lambda c: (c["energy_mj"],),
    ),
)


def beam_columns(n_beams: int) -> tuple[str, ...]:
    """Every beam's angle and contact force series of a track of ``n_beams``."""
    return tuple(
        name for b in range(1, n_beams + 1) for name in (f"theta{b}_rad", f"contact{b}_force_n")
    )


def plot_points(n_rows: int) -> int:
    """How many points the plots hold for a run of ``n_rows`` rows."""
    return min(POINTS_PER_ROW * max(n_rows, 1), MAX_POINTS)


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
        self._layout: tuple[int, tuple[str, ...], bool] = (1, (), False)  # runs, moments, field
        self.handles: list[viser.GuiUplotHandle] = []
        for spec in PLOTS:
            empty = with_cursor(np.array([0.0, 1.0]), tuple(np.zeros(2) for _ in spec.labels), 0.0)
            self.handles.append(
                gui.add_uplot(
                    data=empty,
                    series=_series(spec, 1, (), field=False),
                    title=spec.title,
                    scales={"x": {"time": False}, "cursor": {"range": (0.0, 1.0)}},
                    axes=({"label": "t (s)"}, {}),
                    aspect=1.8,
                )
            )

    def set_tracks(
        self,
        tracks: list[Track],
        moments: tuple[Moment, ...] = (),
        rows: list[tuple[FieldRow, ...]] | None = None,
    ) -> None:
        """Take (decimated) curves from ``tracks`` (the first is the tab's run, the others
        compared runs), laid out as ``rows`` (each track's rows; None or missing: one row at
        X = 0), and the first run's ``moments``; call again as a live track grows."""
        one = (FieldRow(0, 0.0, 0.0, 0.0, 0.0, 0.0),)
        layouts = [rows[k] if rows and k < len(rows) else one for k in range(len(tracks))]
        field = len(layouts[0]) > 1 if layouts else False
        base = {"t_s", "x_m"} | {c for spec in PLOTS for c in spec.columns}
        columns = []
        for track, track_rows in zip(tracks, layouts, strict=True):
            cols = track.columns(tuple(base) + beam_columns(track.n_beams))
            columns.append(cols | row_beams(track, track_rows, cols))
        n_points = max(self.max_points, plot_points(max(len(r) for r in layouts)))
        self._t = common_time([c["t_s"] for c in columns], n_points)
        curves: list[list[np.ndarray]] = [[] for _ in PLOTS]
        for cols in columns:
            for j, spec in enumerate(PLOTS):
                for c in spec.curves(cols):
                    y = np.nan_to_num(c, nan=0.0)
                    curves[j].append(np.interp(self._t, cols["t_s"], y) if len(y) else self._t * 0)
        self._curves = [tuple(c) for c in curves]
        self._moments = moments
        layout = (len(tracks), tuple(m.label for m in moments), field)
        if layout != self._layout:
            self._layout = layout
            for spec, handle in zip(PLOTS, self.handles, strict=True):
                handle.series = _series(spec, len(tracks), layout[1], field=field)

    def set_time(self, t_now: float) -> None:
        """Redraw every plot with the cursor at ``t_now``."""
        times = (*(m.t_s for m in self._moments), t_now)
        for handle, curves in zip(self.handles, self._curves, strict=True):
            if curves:
                handle.data = with_verticals(self._t, curves, times)


def moment_color(label: str) -> str:
    """A moment's line colour: its own for the run's moments, grey for a row entry."""
    return MOMENT_COLORS.get(label, ROW_COLOR)


def _series(
    spec: PlotSpec, n_runs: int, moments: tuple[str, ...], *, field: bool
) -> tuple[uplot.Series, ...]:
    """uPlot's series: time, each run's curves (the first solid, compared runs dashed and
    named by letter; a field's labels name the row's beams), the moments and the cursor, all
    lines on the ``cursor`` scale."""
    series: list[uplot.Series] = [{"label": "t (s)"}]
    labels = spec.field_labels if field else spec.labels
    for r in range(n_runs):
        suffix = f" ({RUN_NAMES[r]})" if n_runs > 1 else ""
        for label, color in zip(labels, COLORS, strict=False):
            line: uplot.Series = {"label": label + suffix, "stroke": color, "width": 1.5}
            if r:
                line["dash"] = (6.0, 4.0)
            series.append(line)
    for label in moments:
        series.append(
            {
                "label": label,
                "stroke": moment_color(label),
                "width": 1.0,
                "dash": (3.0, 3.0),
                "scale": "cursor",
            }
        )
    series.append({"label": "now", "stroke": CURSOR_COLOR, "width": 1.0, "scale": "cursor"})
    return tuple(series)
