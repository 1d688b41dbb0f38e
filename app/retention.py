"""An optional retention period (``BEAMSENSE_RETENTION_DAYS``): finished runs older than it are
deleted, with their results, by a thread of the API process, so a long-lived service's database
stops growing (docs/deployment.md#configuration).

Deleting is idempotent and fenced like every other write, so with several API processes on one
database each may run it; the second finds nothing left.
"""

from __future__ import annotations

import logging
import threading
import time

from sqlalchemy import delete, exists, select
from sqlalchemy.orm import Session

from app.db import Database
from app.models import TERMINAL, Job, Sweep
from app.repository import runs as runs_repo

log = logging.getLogger("beamsense.retention")
DAY_S = 86_400.0


def expire_finished(session: Session, *, older_than_s: float, now: float | None = None) -> int:
    """Delete runs that ended more than ``older_than_s`` ago, then sweeps created before that
    with no runs left; how many runs went. Queued and running runs are never touched."""
    now = time.time() if now is None else now
    cutoff = now - older_than_s
    old = list(
        session.scalars(
            select(Job.id).where(Job.status.in_(list(TERMINAL)), Job.finished_at < cutoff)
        )
    )
    n = runs_repo.delete(session, old)
    session.connection().execute(
        delete(Sweep).where(Sweep.created_at < cutoff, ~exists().where(Job.sweep_id == Sweep.id))
    )
    return n


class Retention(threading.Thread):
    """Runs :func:`expire_finished` every ``interval_s`` and gives the space back."""

    def __init__(self, db: Database, *, days: float, interval_s: float = 600.0):
        super().__init__(name="beamsense-retention", daemon=True)
        self.db, self.older_than_s, self.interval_s = db, days * DAY_S, interval_s
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            try:
                with self.db.transaction() as session:
                    n = expire_finished(session, older_than_s=self.older_than_s)
                if n:
                    self.db.reclaim()
                    log.info("retention: deleted %d finished runs", n)
            except Exception:
                log.exception("retention pass failed")
            self._halt.wait(self.interval_s)

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)
