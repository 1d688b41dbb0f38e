"""The viewer's view of stored runs (the ``source`` handed to app.viewer.Viewer)."""

from __future__ import annotations

from typing import Any

from app.db import Database
from app.repository import runs as runs_repo
from app.schemas.common import iso


class DatabaseResultsSource:
    """``list_runs(limit)`` and ``load_result(run_id)`` over the service's database.

    Called from the viewer's threads; every call uses its own short read session."""

    def __init__(self, db: Database):
        self.db = db

    def list_runs(self, limit: int = 50) -> list[dict[str, Any]]:
        limit = max(1, min(int(limit), 500))
        with self.db.read() as session:
            jobs, _ = runs_repo.page(session, runs_repo.RunFilter(), limit=limit, offset=0)
            out = []
            for job in jobs:
                config = runs_repo.config(job)
                created = iso(job.created_at)
                row: dict[str, Any] = {
                    "id": job.id,
                    "strategy": job.strategy,
                    "status": job.status.value,
                    "created_at": created.isoformat() if created else None,
                    "pace": job.pace,
                    "k1": config["beams"]["k1"],
                    "k2": config["beams"]["k2"],
                    "field": config.get("field"),
                    "progress_s": job.progress_s,
                    "sweep_id": job.sweep_id,
                }
                row |= runs_repo.summary(job) or {
                    "outcome": job.outcome,
                    "energy_mj": job.energy_mj,
                    "sim_time_s": job.sim_time_s,
                }
                out.append(row)
            return out

    def load_result(self, run_id: str) -> dict[str, Any] | None:
        with self.db.read() as session:
            return runs_repo.result_json(session, run_id)
