"""One browser tab: which run it shows, its playback, and the loads that feed its view.

A :class:`Session` holds its tab's :class:`~app.viewer.playback.Playback` (the clock) and
:class:`~app.viewer.run_view.RunView` (what is drawn). GUI callbacks (viser's thread pool) change
the state under the session's lock; the viewer's playback thread calls :meth:`Session.tick` at a
fixed rate under the same lock. Anything that may block (loading a result, the landscape, the
run list, the compared runs, the landscape's slices and isosurfaces) runs on the viewer's
executor, never in a tick (docs/viewer.md).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any, TypeVar

import numpy as np
import viser

from app.viewer.camera import presets
from app.viewer.field import FieldRow, result_rows, row_entries, rows_of
from app.viewer.landscape_layer import ConfigFrame
from app.viewer.landscape_source import (
    LandscapeCloud,
    LandscapeView,
    landscape_cloud,
    landscape_view,
)
from app.viewer.moments import Moment, run_moments
from app.viewer.periodic import Periodic
from app.viewer.playback import Playback
from app.viewer.run_view import PLOT_PERIOD_S, RunView
from app.viewer.runs import RunHub, StoredRun
from app.viewer.slice_layer import ORIGIN as SLICE_ORIGIN
from app.viewer.summary import compare_markdown, export_links, live_markdown, result_markdown
from app.viewer.track import Track

POLL_PERIOD_S = 0.5  # a live or pending run: has its result been stored yet?
LIST_PERIOD_S = 5.0
MAX_COMPARED = 3  # runs shown beside the tab's own
CAMERA_PRESETS = presets(landscape_centre=ConfigFrame().origin, slice_centre=SLICE_ORIGIN)
R = TypeVar("R")


class Session:
    def __init__(
        self,
        client: viser.ClientHandle,
        hub: RunHub,
        executor: Executor,
        *,
        api_url: str | None = None,
    ) -> None:
        self.client = client
        self.hub = hub
        self.api_url = api_url
        self._executor = executor
        self._lock = threading.RLock()
        self.run_id: str | None = None
        self.track: Track | None = None
        self.result: dict[str, Any] | None = None
        self.playback = Playback()
        self.fraction = 0.1  # of the landscape's states shown, lowest energy first
        self.show_landscape = True
        self.style = "isosurfaces"
        self.compared: list[tuple[str, StoredRun]] = []
        self._periodic = Periodic("poll", "list", "row")
        self._summary_state = (-1, -1.0)  # live track version and time of the last summary
        self._pending: dict[str, Future[Any]] = {}
        self.view = RunView(client, self, initial_camera=CAMERA_PRESETS["overview"])

    @property
    def live(self) -> bool:
        return self.playback.live

    # -- opening runs -----------------------------------------------------------------------

    def open_run(self, run_id: str) -> None:
        """Show ``run_id``: its stored result, its live frames, or wait for either."""
        stored = self.hub.stored(run_id)
        with self._lock:
            self.run_id = run_id
            panel = self.view.panel
            panel.set_run_id(run_id)
            if self.compared:
                self.compared = []
                self.view.set_compared([])
                panel.set_compared([])
            self.view.landscape.set_cloud(None, self.fraction)
            self.view.set_landscape_view(None)
            self.view.moments = ()
            panel.set_moments(())
            if stored is not None:
                self.playback.open_stored()
                self._show_stored(stored)
            else:
                self.result = None
                self.track = self.hub.live(run_id)
                self.playback.open_live()
                self._set_status()
                row = self.hub.find_run(run_id)
                panel.summary.content = live_markdown(run_id, row, 0.0)
                # A live run's rows and their true k, as far as its listing row tells them: its
                # field's config where the listing carries one, else its beams' k (one row).
                live = {"config": live_config(row or {})}
                self.view.set_rows(result_rows(live))
                if row is not None:
                    self._load_landscape(live)
            self.view.invalidate()
        self.refresh_runs()

    def _show_stored(self, stored: StoredRun) -> None:
        assert self.run_id is not None
        self.result, self.track = stored.result, stored.track
        self._show_summary()
        rows = result_rows(stored.result)
        self.view.set_rows(rows)
        self.view.moments = field_moments(stored.result, rows, stored.track)
        self.view.panel.set_moments(self.view.moments)
        self._set_status()
        self._load_landscape(stored.result)

    def _set_status(self) -> None:
        if self.run_id is None:
            text = "No run open."
        elif self.live:
            state = "live frames" if self.track is not None else "waiting for frames or result"
            text = f"Run `{self.run_id}`: {state}."
        else:
            n = self.track.n if self.track else 0
            text = f"Run `{self.run_id}`: stored result, {n} samples."
        self.view.panel.status.content = text

    def _show_summary(self) -> None:
        """The run's summary, or with compared runs the table of all of them; each run's
        downloads under it."""
        if self.run_id is None or self.result is None:
            return
        runs = [(self.run_id, self.result), *((rid, s.result) for rid, s in self.compared)]
        body = (
            compare_markdown(runs) if len(runs) > 1 else result_markdown(self.run_id, self.result)
        )
        links = [
            f"{rid}: {line}" if len(runs) > 1 else line
            for rid, _ in runs
            if (line := export_links(rid, self.api_url))
        ]
        self.view.panel.summary.content = "\n\n".join([body, *links])

    def _start_state(self, rows: tuple[FieldRow, ...], index: int) -> tuple[float, float, float]:
        """Where the body entered row ``index`` (X from the row's hinges, roll, pitch): the
        slice's energies are relative to it. Before any sample there, the level body at the
        grid's first X."""
        level = (ConfigFrame().x_range[0], 0.0, 0.0)
        if self.track is None or self.track.n == 0:
            return level
        cols = self.track.columns(("x_m", "roll_rad", "pitch_rad"))
        at = np.flatnonzero(rows_of(rows, cols["x_m"]) == index) if len(rows) > 1 else [0]
        if not len(at):
            return level
        i = int(at[0])
        state = (cols["x_m"][i] - rows[index].hinge_x, cols["roll_rad"][i], cols["pitch_rad"][i])
        if not np.isfinite(state).all():
            return level
        return (float(state[0]), float(state[1]), float(state[2]))

    def _load_landscape(self, result: dict[str, Any]) -> None:
        """Each row's landscape view and cloud, on the executor (the current row's first): the
        row's estimated k where the strategy estimated it, else its true k; a field's rows on
        their own geometry, one row on the paper's grid."""
        rows = result_rows(result)
        run_id, fraction = self.run_id, self.fraction
        field = len(rows) > 1
        order = sorted(range(len(rows)), key=lambda r: r != self.view.row)
        for index in order:
            row = rows[index]
            k1, k2, label = row.stiffness()
            if field:
                label = f"row {index + 1} {label}"
            beams = row.landscape_beams() if field else None
            start = self._start_state(rows, index)
            self._executor.submit(
                landscape_cloud, k1, k2, label, fraction, beams=beams
            ).add_done_callback(self._cloud_done(run_id, index, fraction))
            self._executor.submit(landscape_view, k1, k2, label, start, beams).add_done_callback(
                self._view_done(run_id, index)
            )

    def _view_done(
        self, run_id: str | None, index: int
    ) -> Callable[[Future[LandscapeView | None]], None]:
        def done(future: Future[LandscapeView | None]) -> None:
            with self._lock:
                if self.run_id != run_id:
                    return
                self.view.set_row_view(index, None if future.exception() else future.result())

        return done

    def _cloud_done(
        self, run_id: str | None, index: int, fraction: float
    ) -> Callable[[Future[LandscapeCloud | None]], None]:
        def done(future: Future[LandscapeCloud | None]) -> None:
            with self._lock:
                if self.run_id != run_id or self.fraction != fraction:
                    return
                cloud = None if future.exception() else future.result()
                self.view.set_row_cloud(index, cloud, fraction)
                self._apply_landscape()

        return done

    def _apply_landscape(self) -> None:
        landscape = self.view.landscape
        landscape.root.visible = self.show_landscape
        self.view.slice.root.visible = self.show_landscape
        landscape.set_style(
            points=self.style in ("points", "both"), surfaces=self.style != "points"
        )

    def compare(self, run_ids: list[str]) -> None:
        """Show ``run_ids[0]`` with the stored runs ``run_ids[1:]`` (up to MAX_COMPARED) as
        ghosts on its time axis, plots overlaid and the summary as a table."""
        self.open_run(run_ids[0])
        others = [r for r in run_ids[1:] if r != run_ids[0]][:MAX_COMPARED]
        if not others:
            return
        primary = run_ids[0]

        def load() -> list[tuple[str, StoredRun]]:
            found = [(r, self.hub.stored(r)) for r in others]
            return [(r, s) for r, s in found if s is not None]

        self._submit("compare", load, lambda runs: self._got_compared(primary, runs))

    def _got_compared(self, primary: str, runs: list[tuple[str, StoredRun]]) -> None:
        with self._lock:
            if self.run_id != primary:
                return
            self.compared = runs
            self.view.set_compared(
                [s.track for _, s in runs], [result_rows(s.result) for _, s in runs]
            )
            self.view.panel.set_compared([r for r, _ in runs])
            self._show_summary()
            note = ", ".join(f"`{r}`" for r, _ in runs) or "none of them stored"
            self.view.panel.status.content += f" Compared with {note} (grey ghosts)."

    def set_camera(self, preset: str) -> None:
        with self._lock:
            name = preset.lower()
            if name == "field":
                self.view.set_camera(None, whole_field=True)
            else:
                self.view.set_camera(None if name == "follow" else CAMERA_PRESETS[name])

    def set_slice_x(self, x: float | None) -> None:
        with self._lock:
            self.view.set_slice_pin(x)

    def set_landscape_style(self, style: str) -> None:
        with self._lock:
            self.style = style
            self._apply_landscape()

    def refresh_runs(self) -> None:
        self._submit("list", lambda: self.hub.list_runs(20), self._got_runs)

    def _got_runs(self, rows: list[dict[str, Any]]) -> None:
        with self._lock:
            self.view.panel.set_runs(rows, self.run_id)

    # -- GUI actions (panel.Controls) --------------------------------------------------------

    def toggle_play(self) -> None:
        with self._lock:
            if self.track is not None:
                self.playback.toggle(self._duration_s())

    def seek(self, t_s: float) -> None:
        with self._lock:
            self.playback.seek(t_s)
            self.view.invalidate()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self.playback.speed = speed

    def set_follow(self, follow: bool) -> None:
        with self._lock:
            self.playback.follow = follow

    def set_force_scale(self, scale_m_per_n: float) -> None:
        with self._lock:
            self.view.set_force_scale(scale_m_per_n)

    def set_layers(self, *, landscape: bool, fraction: float, trail: bool) -> None:
        with self._lock:
            changed = fraction != self.fraction
            self.show_landscape, self.fraction = landscape, fraction
            self.view.landscape.root.visible = landscape
            self.view.slice.root.visible = landscape
            if changed and self.result is not None:
                self._load_landscape(self.result)
            self.view.set_trail_layer(trail)

    # -- the viewer's tick -------------------------------------------------------------------

    def tick(self, dt_s: float, now: float | None = None) -> None:
        """Advance playback by ``dt_s`` of wall time and send what changed."""
        now = time.monotonic() if now is None else now
        with self._lock:
            self._poll(now)
            track = self.track if self.track is not None and self.track.n > 0 else None
            if track is not None:
                self.playback.advance(dt_s, self._duration_s())
                if self.live:
                    self._refresh_live_summary(track, now)
            self.view.update(track, self.playback, now)

    def _poll(self, now: float) -> None:
        """The run list now and then; for a live run, its stored result and its newest track."""
        if self._periodic.due("list", now, LIST_PERIOD_S):
            self.refresh_runs()
        if self.run_id is None or not self.live:
            return
        if self._periodic.due("poll", now, POLL_PERIOD_S):
            self._submit("poll", lambda: self.hub.stored(self.run_id or ""), self._got_stored)
        latest = self.hub.live(self.run_id)
        if latest is not None and latest is not self.track:
            self.track = latest
            self._set_status()

    def _refresh_live_summary(self, track: Track, now: float) -> None:
        state = (track.version, self.playback.t_s)
        if state == self._summary_state or not self._periodic.due("row", now, PLOT_PERIOD_S):
            return
        self._summary_state = state
        run_id, t_s = self.run_id or "", self.playback.t_s
        self._submit(
            "row",
            lambda: self.hub.find_run(run_id, 50),
            lambda row: self._got_row(run_id, row, t_s),
        )

    def _got_row(self, run_id: str, row: dict[str, Any] | None, t_s: float) -> None:
        with self._lock:
            if self.live and self.run_id == run_id:
                self.view.panel.summary.content = live_markdown(run_id, row, t_s)

    def _got_stored(self, stored: StoredRun | None) -> None:
        with self._lock:
            if stored is not None and self.live:
                self.playback.stored_at_last(stored.track.duration_s)
                self._show_stored(stored)
                self.view.invalidate()
                self.refresh_runs()  # its status in the picker changed too

    # -- helpers ----------------------------------------------------------------------------

    def _duration_s(self) -> float:
        """The shared time axis: to the end of the longest shown run."""
        own = self.track.duration_s if self.track is not None else 0.0
        return max([own, *(stored.track.duration_s for _, stored in self.compared)])

    def _submit(self, key: str, fn: Callable[[], R], then: Callable[[R], None]) -> None:
        """Run ``fn`` on the executor unless a ``key`` job is pending; ``then(result)`` after."""
        pending = self._pending.get(key)
        if pending is not None and not pending.done():
            return
        future = self._executor.submit(fn)
        self._pending[key] = future
        future.add_done_callback(lambda f: None if f.exception() else then(f.result()))


def live_config(row: dict[str, Any]) -> dict[str, Any]:
    """What a live run's listing row (``RunSource.list_runs``) tells of its config: its beams'
    k and, where the source lists it, its ``field`` section."""
    beams = {k: row[k] for k in ("k1", "k2") if row.get(k) is not None}
    return {"beams": beams, **({"field": row["field"]} if row.get("field") else {})}


def field_moments(
    result: dict[str, Any], rows: tuple[FieldRow, ...], track: Track
) -> tuple[Moment, ...]:
    """The run's moments (``app.viewer.moments``) and, in a field, when the body reaches each
    row after the first ("row 2", ...), in time order."""
    moments = list(run_moments(result))
    if len(rows) > 1 and track.n:
        cols = track.columns(("t_s", "x_m"))
        entries = row_entries(rows, cols["t_s"], cols["x_m"])
        moments += [Moment(f"row {r + 2}", t) for r, t in enumerate(entries)]
    return tuple(sorted(moments, key=lambda m: m.t_s))
