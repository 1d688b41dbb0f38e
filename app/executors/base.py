"""What the app needs from an executor, and the reaper both executors run."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any, Protocol

from app.db import Database
from app.jobqueue import requeue_expired

log = logging.getLogger("beamsense.executor")
FrameSink = Callable[[str, dict[str, Any]], None]


class Executor(Protocol):
    def start(self) -> None: ...
    def stop(self) -> None: ...
    def notify(self) -> None:
        """New jobs were committed: wake idle workers now instead of at their next poll."""

    def describe(self) -> dict[str, Any]:
        """For /api/health: kind and workers (name, pid, alive)."""


class Reaper(threading.Thread):
    """Periodically re-queues (or fails) jobs whose lease expired: a killed worker's job runs again."""

    def __init__(self, db: Database, *, interval_s: float, on_requeue: Callable[[], None]):
        super().__init__(name="beamsense-reaper", daemon=True)
        self.db = db
        self.interval_s = interval_s
        self.on_requeue = on_requeue
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            self.reap_once()
            self._halt.wait(self.interval_s)

    def reap_once(self) -> int:
        try:
            with self.db.transaction() as session:
                changed = requeue_expired(session)
        except Exception:
            log.exception("requeue_expired failed")
            return 0
        for item in changed:
            log.warning("job %s lost its lease -> %s", item.job_id, item.new_status.value)
        if changed:
            self.on_requeue()
        return len(changed)

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)


class NoExecutor:
    """workers = 0 with the local executor: accept and queue jobs, run none."""

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def notify(self) -> None:
        pass

    def describe(self) -> dict[str, Any]:
        return {"kind": "none", "workers": []}
