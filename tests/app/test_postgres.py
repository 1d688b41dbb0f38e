"""PostgreSQL as the service's database: two API processes, each with its own workers,
dispatcher and reaper, started together on one empty database (so both migrate), share one
queue. Every job of a sweep runs exactly once. (The queue primitives run on PostgreSQL in
test_queue_unit.py.)"""

from __future__ import annotations

import threading
from collections import Counter

from sqlalchemy import create_engine, text

from tests.live_service import LiveService, free_port, wait_for

JOB = {"strategy": "push", "time_limit_s": 1.5}


def test_two_api_processes_on_one_database_run_every_job_exactly_once(postgres, tmp_path):
    url = postgres.new_database()  # empty: both processes migrate it at once
    services = [
        LiveService(database_url=url, port=free_port(), log_path=tmp_path / f"api{i}.log")
        for i in (0, 1)
    ]
    starts = [threading.Thread(target=s.start) for s in services]
    for t in starts:
        t.start()
    for t in starts:
        t.join()
    try:
        with services[0].client() as first, services[1].client() as second:
            sweep = first.post("/api/sweeps", json={"configs": [JOB] * 40}).json()
            assert len(sweep["run_ids"]) == 40

            def all_done() -> bool:  # seen from the other process: one database
                progress = second.get(f"/api/sweeps/{sweep['id']}").json()["progress"]
                return progress["counts"]["succeeded"] == 40

            wait_for(all_done, 180, what="every run of the sweep to succeed")
            pids = [
                {w["pid"] for w in c.get("/api/health").json()["executor"]["workers"]}
                for c in (first, second)
            ]
    finally:
        for s in services:
            s.stop()
    engine = create_engine(url)
    with engine.connect() as conn:
        succeeded = Counter(
            r[0]
            for r in conn.execute(text("SELECT job_id FROM attempts WHERE outcome = 'succeeded'"))
        )
        results = Counter(r[0] for r in conn.execute(text("SELECT job_id FROM results")))
        workers = [r[0] for r in conn.execute(text("SELECT worker FROM attempts"))]
        revision = conn.execute(text("SELECT version_num FROM alembic_version")).scalar()
    engine.dispose()
    assert succeeded == Counter(sweep["run_ids"]) and results == succeeded  # once each
    assert revision is not None
    worked = {int(w.rsplit(":", 1)[1]) for w in workers}
    assert worked & pids[0] and worked & pids[1], (worked, pids)  # both processes' workers
