"""Queue primitives with no-op jobs: claim, heartbeat, fencing, requeue, cap, cancel, release;
each test on SQLite and on a real PostgreSQL server."""

from __future__ import annotations

import threading

import pytest
from sqlalchemy import func, select

from app.db import Database
from app.jobqueue import (
    Completion,
    claim,
    complete,
    enqueue,
    heartbeat,
    release,
    request_cancel,
    requeue_expired,
    should_stop,
)
from app.models import Attempt, AttemptOutcome, Job, JobStatus, Result
from sim.config import RunConfig

CONFIG = RunConfig().to_dict()
DONE = Completion(
    status=JobStatus.succeeded,
    outcome=AttemptOutcome.succeeded,
    summary={"outcome": "traversed", "energy_mj": 1.0},
    result_gzip=b"x",
)


@pytest.fixture
def db_url(queue_db_url: str) -> str:
    """The conftest's ``db`` and these tests on every backend (``queue_db_url``)."""
    return queue_db_url


def _enqueue(db: Database, n: int = 1, *, max_attempts: int = 3, now: float = 1000.0) -> list[str]:
    with db.transaction() as s:
        return enqueue(s, [CONFIG] * n, max_attempts=max_attempts, now=now)


def _claim(db: Database, *, now: float = 1000.0, lease_s: float = 10.0, worker: str = "w"):
    with db.transaction() as s:
        return claim(s, worker=worker, lease_s=lease_s, now=now)


def _job(db: Database, job_id: str) -> Job:
    with db.read() as s:
        return s.get(Job, job_id)


def test_claim_takes_oldest_once(db):
    first = _enqueue(db, now=1.0)[0]
    second = _enqueue(db, now=2.0)[0]
    a = _claim(db)
    b = _claim(db)
    assert (a.job_id, b.job_id) == (first, second)
    assert _claim(db) is None
    job = _job(db, first)
    assert job.status == JobStatus.running and job.lease_token == a.token and job.attempts == 1
    assert job.lease_expires_at == 1010.0


def test_concurrent_claims_never_share_a_job(db_url):
    dbs = [Database.connect(db_url) for _ in range(4)]
    _enqueue(dbs[0], 60)
    claimed: list[str] = []
    lock = threading.Lock()

    def worker(d: Database) -> None:
        while (c := _claim(d)) is not None:
            with lock:
                claimed.append(c.job_id)

    threads = [threading.Thread(target=worker, args=(d,)) for d in dbs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(claimed) == 60 and len(set(claimed)) == 60
    for d in dbs:
        d.dispose()


def test_complete_stores_result_and_is_fenced(db):
    [job_id] = _enqueue(db)
    c = _claim(db)
    with db.transaction() as s:
        assert complete(s, c, DONE)
    with db.transaction() as s:  # a second completion by the same attempt is stale
        assert not complete(s, c, DONE)
    job = _job(db, job_id)
    assert job.status == JobStatus.succeeded and job.outcome == "traversed"
    with db.read() as s:
        assert s.scalar(select(func.count()).select_from(Result)) == 1
        assert s.get(Attempt, c.token).outcome == AttemptOutcome.succeeded


def test_expired_lease_is_requeued_and_old_attempt_cannot_write(db):
    [job_id] = _enqueue(db)
    old = _claim(db, now=1000.0, lease_s=5.0)
    with db.transaction() as s:
        assert requeue_expired(s, now=1004.0) == []  # not yet expired
        [expired] = requeue_expired(s, now=1006.0)
    assert expired.job_id == job_id and expired.new_status == JobStatus.queued
    new = _claim(db, now=1007.0, worker="w2")
    assert new.job_id == job_id and new.attempt == 2
    with db.transaction() as s:  # the killed worker comes back from the dead: fenced out
        assert not heartbeat(s, old, lease_s=5.0, now=1008.0)
        assert not complete(s, old, DONE, now=1008.0)
        assert should_stop(s, old)
        assert heartbeat(s, new, lease_s=5.0, progress_s=1.5, now=1008.0)
        assert complete(s, new, DONE, now=1009.0)
    with db.read() as s:
        outcomes = {a.id: a.outcome for a in s.scalars(select(Attempt))}
        assert s.scalar(select(Result.attempt_id)) == new.token
    assert outcomes == {old.token: AttemptOutcome.expired, new.token: AttemptOutcome.succeeded}


def test_heartbeat_keeps_the_lease(db):
    _enqueue(db)
    c = _claim(db, now=1000.0, lease_s=5.0)
    with db.transaction() as s:
        assert heartbeat(s, c, lease_s=5.0, progress_s=2.0, now=1004.0)
        assert requeue_expired(s, now=1006.0) == []
    assert _job(db, c.job_id).progress_s == 2.0


def test_heartbeat_records_the_phase_until_the_attempt_ends(db):
    """A phase and its message stay until another phase replaces them (None keeps them); the
    attempt's end and a hand-back clear them."""
    _enqueue(db, n=2)
    first, second = _claim(db, now=1000.0), _claim(db, now=1000.0)
    waiting = ("waiting_for_cache", "waiting for the planner cache (geometry grid, built by x)")
    with db.transaction() as s:
        assert heartbeat(s, first, lease_s=5.0, phase=waiting[0], message=waiting[1], now=1001)
        assert heartbeat(s, first, lease_s=5.0, progress_s=1.0, now=1002)
        assert heartbeat(s, second, lease_s=5.0, phase=waiting[0], message=waiting[1], now=1001)
    job = _job(db, first.job_id)
    assert (job.progress_phase, job.progress_message, job.progress_s) == (*waiting, 1.0)
    with db.transaction() as s:
        assert heartbeat(s, first, lease_s=5.0, phase="simulating", message=None, now=1003)
    assert (_job(db, first.job_id).progress_phase, _job(db, first.job_id).progress_message) == (
        "simulating",
        None,
    )
    with db.transaction() as s:
        assert complete(s, first, DONE, now=1004)
        assert release(s, second, now=1004)
    for job_id in (first.job_id, second.job_id):
        assert (_job(db, job_id).progress_phase, _job(db, job_id).progress_message) == (None, None)


def test_attempt_cap_fails_the_job(db):
    [job_id] = _enqueue(db, max_attempts=2)
    now = 1000.0
    for _ in range(2):
        assert _claim(db, now=now, lease_s=1.0) is not None
        with db.transaction() as s:
            requeue_expired(s, now=now + 2)
        now += 3
    job = _job(db, job_id)
    assert job.status == JobStatus.failed and "2 attempts" in job.error
    assert _claim(db, now=now) is None


def test_cancel_queued_and_running(db):
    queued, running = _enqueue(db, 2)
    c = _claim(db)
    assert c.job_id == queued
    with db.transaction() as s:
        assert request_cancel(s, running) == JobStatus.cancelled  # still queued: at once
        assert request_cancel(s, queued) == JobStatus.running  # flagged for its worker
        assert request_cancel(s, "nope") is None
    with db.read() as s:
        assert should_stop(s, c)
    assert _job(db, running).status == JobStatus.cancelled


def test_release_returns_job_without_counting(db):
    [job_id] = _enqueue(db)
    c = _claim(db)
    with db.transaction() as s:
        assert release(s, c)
    job = _job(db, job_id)
    assert job.status == JobStatus.queued and job.attempts == 0
    again = _claim(db)
    assert again.job_id == job_id and again.attempt == 1
