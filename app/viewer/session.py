"""One browser tab's playback: which run it shows, the time, play/pause, speed, follow-latest.

A :class:`Session` owns its client's scene layers and panel. The viewer's playback thread calls
:meth:`Session.tick` at a fixed rate; GUI callbacks (viser's thread pool) change the state under
the same lock. Scene updates are grouped per tick in ``client.atomic()``. Anything that may block
(loading a result, the landscape, the run list) runs on the viewer's executor, never in a tick.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Executor, Future
from typing import Any

import viser

from app.viewer.landscape_layer import LandscapeLayer
from app.viewer.landscape_source import LandscapeCloud, landscape_cloud, plan_path, run_stiffness
from app.viewer.panel import FORCE_SCALE, Panel
from app.viewer.robot_scene import RobotScene
from app.viewer.runs import RunHub, StoredRun
from app.viewer.summary import live_markdown, result_markdown
from app.viewer.track import Track

TRAIL_PERIOD_S = 0.2  # trail and executed path
SLIDER_PERIOD_S = 0.1
PLOT_PERIOD_S = 0.5
POLL_PERIOD_S = 0.5  # a live or pending run: has its result been stored yet?
LIST_PERIOD_S = 5.0
PATH_POINTS = 120  # trail and executed path, decimated: each redraw resends the polyline


class Session:
    def __init__(
        self,
        client: viser.ClientHandle,
        hub: RunHub,
        executor: Executor,
    ) -> None:
        self.client = client
        self.hub = hub
        self._executor = executor
        self._lock = threading.RLock()
        self.run_id: str | None = None
        self.track: Track | None = None
        self.result: dict[str, Any] | None = None
        self.live = False
        self.t = 0.0
        self.playing = False
        self.speed = 1.0
        self.follow = True
        self.fraction = 0.1  # of the landscape's states shown, lowest energy first
        self.show_landscape = True
        self.show_trail = True
        self._cloud: LandscapeCloud | None = None
        self._shown = -1
        self._trail_shown = -1
        self._plot_state: tuple[int, float] = (-1, -1.0)
        self._due = {"trail": 0.0, "slider": 0.0, "plot": 0.0, "poll": 0.0, "list": 0.0}
        self._pending: dict[str, Future[Any]] = {}
        self.updates = 0  # scene updates sent (for the bench)
        with client.atomic():
            self.robot = RobotScene(client.scene, scale_m_per_n=FORCE_SCALE)
            self.landscape = LandscapeLayer(client.scene)
            self.panel = Panel(client.gui, self)

    # -- opening runs -----------------------------------------------------------------------

    def open_run(self, run_id: str) -> None:
        """Show ``run_id``: its stored result, its live frames, or wait for either."""
        stored = self.hub.stored(run_id)
        with self._lock:
            self.run_id = run_id
            self.panel.run_id.value = run_id
            self._cloud = None
            self.landscape.set_cloud(None, self.fraction)
            self.landscape.set_plan(None)
            if stored is not None:
                self._show_stored(stored, keep_time=False)
            else:
                self.result = None
                self.track = self.hub.live(run_id)
                self.live = True
                self.follow = True
                self.panel.follow.value = True
                self.playing = False
                self.panel.set_playing(True)  # following the live frames
                self._set_status()
                row = self.hub.find_run(run_id)
                self.panel.summary.content = live_markdown(run_id, row, 0.0)
                if row is not None:  # draw the landscape of the true k while the run is live
                    self._load_landscape(
                        {"config": {"beams": {"k1": row.get("k1"), "k2": row.get("k2")}}}
                    )
            self._refresh_views()
        self.refresh_runs()

    def _show_stored(self, stored: StoredRun, *, keep_time: bool) -> None:
        assert self.run_id is not None
        self.result, self.track, self.live = stored.result, stored.track, False
        if not keep_time:
            self.t = 0.0
            self.playing = True
        self.t = min(self.t, self.track.duration_s)
        self.panel.set_playing(self.playing)
        self.panel.summary.content = result_markdown(self.run_id, stored.result)
        self.panel.plots.set_track(self.track)
        gap = ((stored.result.get("config") or {}).get("beams") or {}).get("gap")
        if gap is not None:
            self.robot.set_gap(float(gap))
        self.landscape.set_plan(plan_path(stored.result))
        self._set_status()
        self._load_landscape(stored.result)

    def _set_status(self) -> None:
        if self.run_id is None:
            text = "No run open."
        elif self.live:
            state = "live frames" if self.track is not None else "waiting for frames or result"
            text = f"Run `{self.run_id}`: {state}."
        else:
            text = (
                f"Run `{self.run_id}`: stored result, {self.track.n if self.track else 0} samples."
            )
        self.panel.status.content = text

    def _load_landscape(self, result: dict[str, Any]) -> None:
        k = run_stiffness(result)
        if k is None:
            return
        run_id, fraction = self.run_id, self.fraction

        def done(future: Future[LandscapeCloud | None]) -> None:
            with self._lock:
                if self.run_id != run_id or self.fraction != fraction:
                    return
                self._cloud = None if future.exception() else future.result()
                self._apply_landscape()

        self._executor.submit(landscape_cloud, *k, fraction).add_done_callback(done)

    def _apply_landscape(self) -> None:
        self.landscape.root.visible = self.show_landscape
        self.panel.landscape_note.content = self.landscape.set_cloud(self._cloud, self.fraction)

    def refresh_runs(self) -> None:
        self._submit("list", lambda: self.hub.list_runs(20), self._got_runs)

    def _got_runs(self, rows: list[dict[str, Any]]) -> None:
        with self._lock:
            self.panel.set_runs(rows, self.run_id)

    # -- GUI actions (Controls) ------------------------------------------------------------

    def toggle_play(self) -> None:
        with self._lock:
            if self.track is None:
                return
            if self.live and self.follow:  # following a live run reads as playing: pause it
                self.follow = False
                self.panel.follow.value = False
                self.playing = False
                self.panel.set_playing(False)
                return
            if not self.playing and self.t >= self.track.duration_s - 1e-9:
                self.t = 0.0
            self.playing = not self.playing
            self.panel.set_playing(self.playing)

    def seek(self, t_s: float) -> None:
        with self._lock:
            self.t = max(0.0, float(t_s))
            if self.follow:
                self.follow = False
                self.panel.follow.value = False
            self._refresh_views()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self.speed = speed

    def set_follow(self, follow: bool) -> None:
        with self._lock:
            self.follow = follow
            if self.live:
                self.panel.set_playing(follow or self.playing)

    def set_force_scale(self, scale_m_per_n: float) -> None:
        with self._lock:
            self.robot.scale_m_per_n = scale_m_per_n
            self._shown = -1

    def set_layers(self, *, landscape: bool, fraction: float, trail: bool) -> None:
        with self._lock:
            changed = fraction != self.fraction
            self.show_landscape, self.fraction, self.show_trail = landscape, fraction, trail
            self.landscape.root.visible = landscape
            if changed and self.result is not None:
                self._load_landscape(self.result)
            if not trail:
                self.robot.trail.visible = False
            self._trail_shown = -1

    # -- playback ---------------------------------------------------------------------------

    def _refresh_views(self) -> None:
        """Redraw everything at the next tick."""
        self._shown = self._trail_shown = -1
        self._plot_state = (-1, -1.0)
        for key in ("trail", "slider", "plot"):
            self._due[key] = 0.0

    def tick(self, dt_s: float, now: float | None = None) -> None:
        """Advance playback by ``dt_s`` of wall time and send what changed."""
        now = time.monotonic() if now is None else now
        with self._lock:
            if self.run_id is not None and self.live and self._every("poll", now, POLL_PERIOD_S):
                self._submit("poll", lambda: self.hub.stored(self.run_id or ""), self._got_stored)
            if self._every("list", now, LIST_PERIOD_S):
                self.refresh_runs()
            if self.live and self.run_id is not None:
                latest = self.hub.live(self.run_id)
                if latest is not None and latest is not self.track:
                    self.track = latest
                    self._set_status()
            track = self.track
            if track is None or track.n == 0:
                return
            self._advance(track, dt_s)
            self._draw(track, now)

    def _advance(self, track: Track, dt_s: float) -> None:
        duration = track.duration_s
        if self.live and self.follow:
            self.t = duration
        elif self.playing:
            self.t += dt_s * self.speed
            if self.t >= duration:
                self.t = duration
                if not self.live:
                    self.playing = False
                    self.panel.set_playing(False)
        self.t = min(max(self.t, 0.0), duration)

    def _draw(self, track: Track, now: float) -> None:
        i = track.index_at(self.t)
        with self.client.atomic():
            if i != self._shown:
                sample = track.sample(i)
                if sample is not None:
                    self.robot.update(sample)
                    self.landscape.set_now((sample.position[0], sample.roll, sample.pitch))
                    self._shown = i
                    self.updates += 1
            if i != self._trail_shown and self._every("trail", now, TRAIL_PERIOD_S):
                if self.show_trail:
                    self.robot.set_trail(track.path(i, PATH_POINTS))
                self.landscape.set_executed(track.configuration_path(i, PATH_POINTS))
                self._trail_shown = i
        if self._every("slider", now, SLIDER_PERIOD_S):
            self.panel.set_duration(track.duration_s)
            self.panel.time.value = round(self.t, 2)
        if self._every("plot", now, PLOT_PERIOD_S) and self._plot_state != (track.version, self.t):
            if self.live:
                self.panel.plots.set_track(track)
                run_id, t = self.run_id or "", self.t
                self._submit(
                    "row",
                    lambda: self.hub.find_run(run_id, 50),
                    lambda row: self._got_row(run_id, row, t),
                )
            self.panel.plots.set_time(self.t)
            self._plot_state = (track.version, self.t)

    def _got_row(self, run_id: str, row: dict[str, Any] | None, t_s: float) -> None:
        with self._lock:
            if self.live and self.run_id == run_id:
                self.panel.summary.content = live_markdown(run_id, row, t_s)

    def _got_stored(self, stored: StoredRun | None) -> None:
        with self._lock:
            if stored is not None and self.live:
                self._show_stored(stored, keep_time=True)
                self._refresh_views()
                self.refresh_runs()  # its status in the picker changed too

    # -- helpers ----------------------------------------------------------------------------

    def _every(self, key: str, now: float, period_s: float) -> bool:
        if now < self._due[key]:
            return False
        self._due[key] = now + period_s
        return True

    def _submit(self, key: str, fn: Any, then: Any) -> None:
        """Run ``fn`` on the executor unless a ``key`` job is pending; ``then(result)`` after."""
        pending = self._pending.get(key)
        if pending is not None and not pending.done():
            return
        future = self._executor.submit(fn)
        self._pending[key] = future
        future.add_done_callback(lambda f: None if f.exception() else then(f.result()))
