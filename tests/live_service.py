"""A real beamsense service (``python -m app.serve``) in a subprocess on 127.0.0.1, for the suites
that test it from outside (tests/app, tests/browser)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import httpx

from planner.cache import CACHE_ENV

REPO = Path(__file__).resolve().parents[1]
T = TypeVar("T")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(
    predicate: Callable[[], T], timeout_s: float, *, interval_s: float = 0.1, what: str = "it"
) -> T:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def terminate(proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    """SIGTERM ``proc``, then SIGKILL it if it is still running after ``timeout_s``."""
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


class LiveService:
    """The service in a subprocess, configured only by its ``BEAMSENSE_*`` environment.

    ``settings`` are further Settings fields (``lease_s=2`` sets ``BEAMSENSE_LEASE_S=2``). The
    viewer runs on ``viewer_port`` when one is given, and is disabled otherwise. With
    ``new_session`` the service leads its own process group (and session), so a test can signal
    the whole group as systemd or Kubernetes do.
    """

    def __init__(
        self,
        *,
        database_url: str,
        port: int,
        log_path: Path,
        workers: int = 2,
        viewer_port: int | None = None,
        new_session: bool = False,
        **settings: Any,
    ) -> None:
        self.new_session = new_session
        self.database_url = database_url
        self.port = port
        self.url = f"http://127.0.0.1:{port}"
        self.log_path = log_path
        self.workers = workers
        self.viewer_enabled = viewer_port is not None
        self.env = {
            "BEAMSENSE_HOST": "127.0.0.1",
            "BEAMSENSE_PORT": str(port),
            # a free one even when disabled: Settings refuses viewer_port == port
            "BEAMSENSE_VIEWER_PORT": str(viewer_port or free_port()),
            "BEAMSENSE_VIEWER_ENABLED": "true" if self.viewer_enabled else "false",
            "BEAMSENSE_DATABASE_URL": database_url,
            "BEAMSENSE_WORKERS": str(workers),
            "BEAMSENSE_POLL_S": "0.2",
        } | {f"BEAMSENSE_{k.upper()}": str(v) for k, v in settings.items()}
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout_s: float = 90.0) -> None:
        """Start the process and wait until /api/health lists every worker (and the viewer)."""
        # the session's planner cache (tests/conftest.py) unless ``cache_dir`` names another
        env = {
            k: v for k, v in os.environ.items() if not k.startswith("BEAMSENSE_") or k == CACHE_ENV
        }
        env.pop("DATABASE_URL", None)
        env.update(self.env)
        with self.log_path.open("ab") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "app.serve"],
                cwd=REPO,
                env=env,
                stdout=log,
                stderr=log,
                start_new_session=self.new_session,
            )
        try:
            wait_for(self._up, timeout_s, what=f"the service at {self.url}")
        except AssertionError as e:
            raise RuntimeError(f"{e}:\n{self.log()}") from None

    def _up(self) -> bool:
        if self.proc is not None and self.proc.poll() is not None:
            raise RuntimeError(f"the service exited early:\n{self.log()}")
        try:
            health = httpx.get(f"{self.url}/api/health", timeout=1).json()
        except (httpx.HTTPError, ValueError):
            return False
        workers_up = len(health["executor"]["workers"]) == self.workers
        return workers_up and (bool(health["viewer"]) or not self.viewer_enabled)

    def stop(self, timeout_s: float = 30.0) -> None:
        """SIGTERM (the service hands running jobs back), then SIGKILL after ``timeout_s``."""
        if self.proc is not None and self.proc.poll() is None:
            terminate(self.proc, timeout_s)

    def log(self) -> str:
        """The tail of the service's stdout and stderr."""
        return self.log_path.read_text(errors="replace")[-5000:] if self.log_path.exists() else ""

    def client(self, **kw: Any) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=10, **kw)

    def run_status(self, run_id: str) -> dict[str, Any]:
        return httpx.get(f"{self.url}/api/runs/{run_id}", timeout=10).json()
