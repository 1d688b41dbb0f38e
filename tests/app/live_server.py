"""A real beamsense server (``python -m app.serve``) in a subprocess, on 127.0.0.1."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServerProcess:
    def __init__(self, *, database_url: str, port: int, workers: int = 2, **env: Any):
        self.database_url = database_url
        self.port = port
        self.url = f"http://127.0.0.1:{port}"
        self.env = {
            "BEAMSENSE_HOST": "127.0.0.1",
            "BEAMSENSE_PORT": str(port),
            "BEAMSENSE_VIEWER_PORT": str(free_port()),
            "BEAMSENSE_VIEWER_ENABLED": "false",
            "BEAMSENSE_DATABASE_URL": database_url,
            "BEAMSENSE_WORKERS": str(workers),
            "BEAMSENSE_LEASE_S": "2",
            "BEAMSENSE_HEARTBEAT_S": "0.25",
            "BEAMSENSE_POLL_S": "0.2",
        } | {f"BEAMSENSE_{k.upper()}": str(v) for k, v in env.items()}
        self.proc: subprocess.Popen[bytes] | None = None
        self.log_path: Path | None = None

    def start(self, timeout_s: float = 60.0) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("BEAMSENSE_")}
        env.pop("DATABASE_URL", None)
        env.update(self.env)
        db_file = Path(self.database_url.removeprefix("sqlite:///"))
        self.log_path = db_file.with_suffix(f".{self.port}.log")
        log = self.log_path.open("ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.serve"], cwd=REPO, env=env, stdout=log, stderr=log
        )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited early:\n{self.log()}")
            try:
                health = httpx.get(f"{self.url}/api/health", timeout=1).json()
                workers = health["executor"]["workers"]
                if len(workers) == int(self.env["BEAMSENSE_WORKERS"]):
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"server did not come up:\n{self.log()}")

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
        return self.log_path.read_text(errors="replace")[-5000:] if self.log_path else ""

    def client(self, **kw: Any) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=10, **kw)


def wait_for(predicate, timeout_s: float, interval_s: float = 0.1, what: str = "condition"):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
