"""The viewer: a viser server beside the API, one playback session per browser tab.

``start()`` is plain sync code: viser runs its own event loop in its own thread, and one
playback thread ticks every session at ``tick_hz``; nothing runs on FastAPI's event loop.
"""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import viser

from app.viewer.page_query import page_query
from app.viewer.runs import RunHub, RunSource
from app.viewer.session import CAMERA_PRESETS, Session

log = logging.getLogger(__name__)


class Viewer:
    def __init__(
        self,
        *,
        host: str,
        port: int,
        source: RunSource,
        tick_hz: float = 45.0,
        api_url: str | None = None,
    ) -> None:
        """``api_url``: the service's base URL, for the summary's download links (None: no
        links, as when serving result files)."""
        if tick_hz <= 0:
            raise ValueError(f"tick_hz must be > 0, got {tick_hz!r}")
        self.host = host
        self.api_url = api_url
        self.port = port
        self.hub = RunHub(source)
        self.tick_hz = tick_hz
        self._server: viser.ViserServer | None = None
        self._sessions: dict[int, Session] = {}
        self._sessions_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._executor: ThreadPoolExecutor | None = None

    @property
    def url(self) -> str:
        """The page URL (the bound port once started: ``port=0`` picks a free one)."""
        port = self._server.get_port() if self._server is not None else self.port
        return f"http://{self.host}:{port}"

    def start(self) -> None:
        """Serve on ``port``. Raises OSError when it is taken: viser would quietly move to the
        next free port, where nobody who read the configured one would look."""
        if self._server is not None:
            return
        server = viser.ViserServer(host=self.host, port=self.port, label="beamsense", verbose=False)
        if self.port != 0 and server.get_port() != self.port:
            moved = server.get_port()
            server.stop()
            raise OSError(f"port {self.port} is taken (viser would have moved to {moved})")
        self._executor = ThreadPoolExecutor(max_workers=4, thread_name_prefix="viewer-io")
        # No HDRI environment: its prefiltering blocks a software-rendered page for seconds.
        server.scene.configure_environment_map(None)
        server.scene.add_light_hemisphere(
            "/light/sky", sky_color=(255, 255, 255), ground_color=(160, 150, 140), intensity=1.6
        )
        overview = CAMERA_PRESETS["overview"]
        server.initial_camera.position = overview.position
        server.initial_camera.look_at = overview.look_at
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        self._server = server
        self._stop.clear()
        self._thread = threading.Thread(target=self._playback, name="viewer-playback", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        if self._server is not None:
            self._server.stop()
            self._server = None
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
        with self._sessions_lock:
            self._sessions.clear()

    def publish_frame(self, run_id: str, frame: dict[str, Any]) -> None:
        """A live frame of a realtime run (the result's series names; vectors as 3-lists)."""
        self.hub.publish_frame(run_id, frame)

    def sessions(self) -> list[Session]:
        with self._sessions_lock:
            return list(self._sessions.values())

    # -- internals ------------------------------------------------------------------------

    def _connect(self, client: viser.ClientHandle) -> None:
        assert self._executor is not None
        session = Session(client, self.hub, self._executor, api_url=self.api_url)
        with self._sessions_lock:
            self._sessions[client.client_id] = session
        run_ids = page_query(client).get("run", [])
        if not run_ids:
            latest = self.hub.list_runs(1)
            run_ids = [str(latest[0]["id"])] if latest else []
        if len(run_ids) > 1:
            session.compare(run_ids)
        elif run_ids:
            session.open_run(run_ids[0])
        else:
            session.refresh_runs()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._sessions_lock:
            self._sessions.pop(client.client_id, None)

    def _playback(self) -> None:
        period = 1.0 / self.tick_hz
        last = time.monotonic()
        next_tick = last
        while not self._stop.is_set():
            now = time.monotonic()
            dt, last = now - last, now
            for session in self.sessions():
                try:
                    session.tick(dt, now)
                except Exception:  # one broken tab must not stop the others
                    log.exception("viewer tick failed for client %s", session.client.client_id)
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay < 0:  # running late: do not try to catch up in a burst
                next_tick = time.monotonic()
            self._stop.wait(max(delay, 0.0))
