"""BEAMSENSE_RETENTION_DAYS: finished runs past the period go, with their results and emptied
sweeps; queued, running and recent runs stay."""

from __future__ import annotations

from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.jobqueue import Completion, claim, complete, enqueue
from app.main import create_app
from app.models import AttemptOutcome, Job, JobStatus, Result, Sweep
from app.repository import sweeps as sweeps_repo
from app.retention import DAY_S, expire_finished
from app.settings import Settings
from app.sweep_spec import Expanded
from sim.config import RunConfig
from tests.live_service import free_port

CONFIG = RunConfig().to_dict()
DONE = Completion(
    status=JobStatus.succeeded,
    outcome=AttemptOutcome.succeeded,
    summary={"outcome": "traversed"},
    result_gzip=b"x" * 1000,
)


def _finish(db, *, at: float, sweep: bool = False) -> str:
    with db.transaction() as s:
        if sweep:
            created, ids = sweeps_repo.create(
                s,
                name=None,
                kind="list",
                spec={},
                expanded=Expanded(configs=[CONFIG], varied=[]),
                max_attempts=3,
            )
            s.execute(Sweep.__table__.update().values(created_at=at))
        else:
            ids = enqueue(s, [CONFIG], max_attempts=3, now=at)
    with db.transaction() as s:
        job = claim(s, worker="w", lease_s=10, now=at)
        assert job is not None and job.job_id == ids[0]
        complete(s, job, DONE, now=at)
    return ids[0]


def test_finished_runs_past_the_period_go_and_the_rest_stays(db) -> None:
    now = 100 * DAY_S
    old = _finish(db, at=now - 40 * DAY_S)
    old_in_sweep = _finish(db, at=now - 50 * DAY_S, sweep=True)
    recent = _finish(db, at=now - 1 * DAY_S)
    with db.transaction() as s:
        queued = enqueue(s, [CONFIG], max_attempts=3, now=now - 60 * DAY_S)[0]
    with db.transaction() as s:
        assert expire_finished(s, older_than_s=30 * DAY_S, now=now) == 2
    with db.read() as s:
        left = set(s.scalars(select(Job.id)))
        results = s.scalar(select(func.count()).select_from(Result))
        sweeps = s.scalar(select(func.count()).select_from(Sweep))
    assert left == {recent, queued} and old not in left and old_in_sweep not in left
    assert results == 1 and sweeps == 0  # the emptied sweep went with its run
    with db.transaction() as s:
        assert expire_finished(s, older_than_s=30 * DAY_S, now=now) == 0  # idempotent


def test_the_service_runs_retention_only_when_configured(db_url) -> None:
    base = {
        "database_url": db_url,
        "workers": 0,
        "viewer_enabled": False,
        "port": free_port(),
        "warm_planner_cache": False,
    }
    with TestClient(create_app(Settings(**base))) as client:
        assert client.app.state.services.retention is None
    with TestClient(create_app(Settings(**base, retention_days=30))) as client:
        retention = client.app.state.services.retention
        assert retention is not None and retention.is_alive()
        assert retention.older_than_s == 30 * DAY_S
    assert not retention.is_alive()  # stopped with the service
