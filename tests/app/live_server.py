"""The API suite's server: the live service without its viewer, with short leases so that a
restart recovers orphaned jobs within seconds; its log lies beside its SQLite file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tests.live_service import REPO, LiveService, free_port, terminate, wait_for

__all__ = ["REPO", "ServerProcess", "free_port", "terminate", "wait_for"]


class ServerProcess(LiveService):
    def __init__(self, *, database_url: str, port: int, workers: int = 2, **settings: Any):
        log_path = Path(database_url.removeprefix("sqlite:///")).with_suffix(f".{port}.log")
        super().__init__(
            database_url=database_url,
            port=port,
            log_path=log_path,
            workers=workers,
            **({"lease_s": 2, "heartbeat_s": 0.25} | settings),
        )
