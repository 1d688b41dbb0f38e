"""Restart the server mid-queue (gracefully, then with SIGKILL): every job finishes exactly once."""

from __future__ import annotations

import signal
import sqlite3
from collections import Counter

from live_server import ServerProcess, free_port, wait_for

N_JOBS = 10
JOB = {"strategy": "push", "time_limit_s": 1.5, "pace": "realtime"}


def _statuses(client) -> Counter:
    runs = client.get("/api/runs", params={"limit": 100}).json()["data"]
    return Counter(r["status"] for r in runs)


def test_restart_mid_queue_every_job_finishes_exactly_once(tmp_path):
    url = f"sqlite:///{tmp_path / 'beamsense.db'}"
    port = free_port()
    first = ServerProcess(database_url=url, port=port, workers=2)
    first.start()
    with first.client() as client:
        ids = [
            client.post("/api/runs", json={**JOB, "seed": i}).json()["id"] for i in range(N_JOBS)
        ]
        wait_for(lambda: _statuses(client)["succeeded"] >= 2, 30, what="two jobs done")
        mid = _statuses(client)
    assert mid["queued"] > 0, mid  # really mid-queue
    first.stop()  # SIGTERM: workers hand their running jobs back

    second = ServerProcess(database_url=url, port=port, workers=2)
    second.start()
    with second.client() as client:
        wait_for(lambda: _statuses(client)["succeeded"] >= mid["succeeded"] + 2, 30, what="more")
        assert _statuses(client)["queued"] > 0
    second.proc.send_signal(signal.SIGKILL)  # no shutdown at all: orphans notice and release
    second.proc.wait(10)

    third = ServerProcess(database_url=url, port=port, workers=2)
    third.start()
    try:
        with third.client() as client:
            wait_for(lambda: _statuses(client)["succeeded"] == N_JOBS, 60, what="all jobs done")
            runs = [client.get(f"/api/runs/{i}").json() for i in ids]
    finally:
        third.stop()

    con = sqlite3.connect(url.removeprefix("sqlite:///"))
    results = Counter(r[0] for r in con.execute("SELECT job_id FROM results"))
    succeeded = Counter(
        r[0] for r in con.execute("SELECT job_id FROM attempts WHERE outcome = 'succeeded'")
    )
    outcomes = Counter(r[0] for r in con.execute("SELECT outcome FROM attempts"))
    con.close()
    assert all(r["status"] == "succeeded" for r in runs)
    assert results == Counter(ids) and succeeded == Counter(ids)  # exactly once each
    assert outcomes["released"] + outcomes["expired"] >= 2, outcomes  # some really were cut
    assert outcomes["running"] == 0 and outcomes["stale"] == 0, outcomes
