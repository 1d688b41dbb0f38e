"""A real beamsense service (``python -m app.serve``: uvicorn, workers, viewer) on 127.0.0.1."""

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

REPO = Path(__file__).resolve().parents[2]
T = TypeVar("T")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Service:
    """The service in a subprocess with its viewer enabled, on free ports, over a temp SQLite."""

    def __init__(self, folder: Path, *, workers: int = 2) -> None:
        self.port = free_port()
        self.viewer_port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.viewer_url = f"http://127.0.0.1:{self.viewer_port}"
        self.log_path = folder / "service.log"
        self.env = {
            "BEAMSENSE_HOST": "127.0.0.1",
            "BEAMSENSE_PORT": str(self.port),
            "BEAMSENSE_VIEWER_PORT": str(self.viewer_port),
            "BEAMSENSE_VIEWER_ENABLED": "true",
            "BEAMSENSE_DATABASE_URL": f"sqlite:///{folder / 'beamsense.db'}",
            "BEAMSENSE_WORKERS": str(workers),
            "BEAMSENSE_POLL_S": "0.2",
        }
        self.workers = workers
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout_s: float = 90.0) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("BEAMSENSE_")}
        env.pop("DATABASE_URL", None)
        env.update(self.env)
        log = self.log_path.open("ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.serve"], cwd=REPO, env=env, stdout=log, stderr=log
        )

        def up() -> bool:
            if self.proc is not None and self.proc.poll() is not None:
                raise RuntimeError(f"service exited early:\n{self.log()}")
            try:
                health = httpx.get(f"{self.url}/api/health", timeout=1).json()
            except (httpx.HTTPError, ValueError):
                return False
            return len(health["executor"]["workers"]) == self.workers and bool(health["viewer"])

        wait_for(up, timeout_s, what=f"the service at {self.url}\n{self.log()}")

    def stop(self, timeout_s: float = 30.0) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")[-4000:] if self.log_path.exists() else ""

    def api(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=10)

    def run_status(self, run_id: str) -> dict[str, Any]:
        return httpx.get(f"{self.url}/api/runs/{run_id}", timeout=10).json()


def wait_for(
    predicate: Callable[[], T], timeout_s: float, *, interval_s: float = 0.2, what: str = "it"
) -> T:
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
