"""Where the viewer gets runs: the service's ``source`` (stored results) and live frames.

``RunSource`` is the contract with the service: ``list_runs(limit)`` gives the latest runs as
dicts (id, strategy, status, created_at and summary fields) and ``load_result(run_id)`` the
stored result JSON (or None while the run has none). Live frames of ``pace="realtime"`` runs
arrive through :meth:`RunHub.publish_frame` from whichever thread the service calls it on.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Protocol

from app.viewer.track import Track
from sim.result import n_beams_of


class RunSource(Protocol):
    def list_runs(self, limit: int) -> list[dict[str, Any]]: ...

    def load_result(self, run_id: str) -> dict[str, Any] | None: ...


@dataclass
class StoredRun:
    result: dict[str, Any]
    track: Track


class RunHub:
    """Live tracks by run id, and a small cache of parsed stored results. Thread-safe."""

    def __init__(self, source: RunSource, *, max_live: int = 16, max_cached: int = 8) -> None:
        self.source = source
        self._lock = threading.Lock()
        self._live: OrderedDict[str, Track] = OrderedDict()
        self._stored: OrderedDict[str, StoredRun] = OrderedDict()
        self._max_live = max_live
        self._max_cached = max_cached

    def publish_frame(self, run_id: str, frame: dict[str, Any]) -> None:
        """Append one live frame of ``run_id`` (scalars and 3-lists keyed by series name)."""
        with self._lock:
            track = self._live.get(run_id)
            t = frame.get("t_s")
            restarted = track is not None and t is not None and track.n and t < track.duration_s
            if track is None or restarted:  # a re-run attempt starts a fresh track
                track = self._live[run_id] = Track(n_beams=n_beams_of(frame))
                while len(self._live) > self._max_live:
                    self._live.popitem(last=False)
            self._live.move_to_end(run_id)
        track.append(frame)

    def live(self, run_id: str) -> Track | None:
        with self._lock:
            return self._live.get(run_id)

    def stored(self, run_id: str) -> StoredRun | None:
        """The stored result of ``run_id`` (parsed once, then cached), or None if not stored."""
        with self._lock:
            hit = self._stored.get(run_id)
            if hit is not None:
                self._stored.move_to_end(run_id)
                return hit
        result = self.source.load_result(run_id)
        if result is None:
            return None
        run = StoredRun(result=result, track=Track.from_series(result.get("series") or {}))
        with self._lock:
            self._stored[run_id] = run
            while len(self._stored) > self._max_cached:
                self._stored.popitem(last=False)
            self._live.pop(run_id, None)  # the stored result supersedes the live frames
        return run

    def list_runs(self, limit: int = 20) -> list[dict[str, Any]]:
        try:
            return list(self.source.list_runs(limit))
        except Exception:
            return []

    def find_run(self, run_id: str, limit: int = 200) -> dict[str, Any] | None:
        """The listing row of ``run_id`` among the latest ``limit`` runs."""
        return next((r for r in self.list_runs(limit) if str(r.get("id")) == run_id), None)
