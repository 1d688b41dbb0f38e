"""Restart the server mid-queue (gracefully, then with SIGKILL): every job finishes exactly once."""

from __future__ import annotations

import os
import signal
import sqlite3
import time
from collections import Counter
from pathlib import Path

import pytest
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


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_to_the_whole_group_hands_the_running_jobs_back(tmp_path, sig):
    """What systemd's KillMode=control-group, Kubernetes and ``kill -TERM -PGID`` do: every
    process of the service gets the signal at once. Each running job goes back to the queue
    with its attempt released, not counted, and every process exits."""
    url = f"sqlite:///{tmp_path / 'beamsense.db'}"
    server = ServerProcess(database_url=url, port=free_port(), workers=2, new_session=True)
    server.start()
    long_run = {"strategy": "push", "time_limit_s": 30, "pace": "realtime"}
    with server.client() as client:
        ids = [client.post("/api/runs", json={**long_run, "seed": i}).json()["id"] for i in (0, 1)]

        def both_simulating() -> bool:
            runs = [client.get(f"/api/runs/{i}").json() for i in ids]
            return all(r["status"] == "running" and r["progress"]["sim_time_s"] > 0 for r in runs)

        wait_for(both_simulating, 60, what="both runs simulating")
        pids = [w["pid"] for w in client.get("/api/health").json()["executor"]["workers"]]
    assert server.proc is not None
    t0 = time.monotonic()
    os.killpg(server.proc.pid, sig)
    server.proc.wait(30)
    stopped_s = time.monotonic() - t0

    def workers_gone() -> bool:  # exited: no such process, or a zombie not yet reaped
        for pid in pids:
            try:
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except FileNotFoundError:
                continue
            if state != "Z":
                return False
        return True

    wait_for(workers_gone, 10, what="the worker processes to exit")
    con = sqlite3.connect(url.removeprefix("sqlite:///"))
    jobs = {r[0]: r[1:] for r in con.execute("SELECT id, status, attempts, progress_s FROM jobs")}
    outcomes = Counter(r[0] for r in con.execute("SELECT outcome FROM attempts"))
    con.close()
    assert jobs == {i: ("queued", 0, 0.0) for i in ids}, server.log()
    assert outcomes == Counter(released=2)
    assert stopped_s < 15, f"the service took {stopped_s:.1f} s to stop"
