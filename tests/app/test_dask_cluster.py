"""The docker-compose topology without Docker: scheduler, worker and API as separate processes.

``dask scheduler`` and ``dask worker`` (the CLI of the installed distributed package, as the compose
services run them) and ``python -m app.serve`` with ``BEAMSENSE_EXECUTOR=dask`` each run in their own
OS process and talk TCP on 127.0.0.1 only. A sweep submitted to the API must run on the separate
worker (its Dask task log names every job's attempt), every run exactly once, each result
downloadable. tests/app/test_dask.py covers the same dispatcher against an in-process LocalCluster.
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import distributed
import psutil
import pytest
from live_server import REPO, ServerProcess, free_port, terminate, wait_for

from sim.result import SCHEMA_VERSION

DASK = Path(sys.executable).with_name("dask")  # the CLI that dask[distributed] installs


class Proc:
    """A CLI process in its own session, logging to a file, stopped by its pid."""

    def __init__(self, name: str, args: list[str], *, cwd: Path, env: dict[str, str]):
        self.name = name
        self.log_path = cwd / f"{name}.log"
        with self.log_path.open("ab") as log:
            self.proc = subprocess.Popen(
                args, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
            )
        self.pid = self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")[-5000:]

    def stop(self, timeout_s: float = 15.0) -> None:
        """SIGTERM the process (a nanny then stops its worker), SIGKILL whatever outlives it."""
        try:
            family = [psutil.Process(self.pid), *psutil.Process(self.pid).children(recursive=True)]
        except psutil.NoSuchProcess:
            family = []
        if self.alive():
            terminate(self.proc, timeout_s)
        _, left = psutil.wait_procs(family, timeout=5)
        for p in left:  # only processes this test started (the nanny's worker process)
            with contextlib.suppress(psutil.NoSuchProcess):
                p.kill()


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("BEAMSENSE_", "DASK_"))}
    env.pop("DATABASE_URL", None)
    # The worker imports app.executors.dask_task and sim from this checkout, as the server does.
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    return env


@pytest.fixture
def cluster(tmp_path):
    """A scheduler process on 127.0.0.1 and one worker process (1 thread) attached to it."""
    env = _env()
    scheduler_file = tmp_path / "scheduler.json"
    procs: list[Proc] = []
    try:
        args = [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
        scheduler = Proc(
            "scheduler", [*args, "--scheduler-file", str(scheduler_file)], cwd=tmp_path, env=env
        )
        procs.append(scheduler)

        def address() -> str | None:
            if not scheduler.alive():
                raise AssertionError(f"dask scheduler exited:\n{scheduler.log()}")
            with contextlib.suppress(OSError, ValueError, KeyError):
                return str(json.loads(scheduler_file.read_text())["address"])
            return None

        addr = wait_for(address, 30, what="the dask scheduler's address")
        assert addr.startswith("tcp://127.0.0.1:"), addr
        args = [str(DASK), "worker", addr, "--nthreads", "1", "--nworkers", "1"]
        args += ["--host", "127.0.0.1", "--no-dashboard", "--name", "beamsense-test-worker"]
        worker = Proc("worker", args, cwd=tmp_path, env=env)
        procs.append(worker)
        with distributed.Client(addr, timeout=20, set_as_default=False) as probe:
            try:
                probe.wait_for_workers(1, timeout=45)
            except TimeoutError:
                raise AssertionError(f"no dask worker registered:\n{worker.log()}") from None
        yield addr, scheduler, worker
    finally:
        for proc in reversed(procs):  # worker first, then the scheduler
            proc.stop()
        assert all(not p.alive() for p in procs)


def _attempt_tokens(db_file: Path, run_ids: list[str]) -> dict[str, list[str]]:
    """run id -> its attempt ids (the dispatcher's Dask keys are beamsense-<attempt id>)."""
    with contextlib.closing(sqlite3.connect(db_file)) as con:
        rows = con.execute(
            f"SELECT job_id, id FROM attempts WHERE job_id IN ({','.join('?' * len(run_ids))})",
            run_ids,
        ).fetchall()
    out: dict[str, list[str]] = {run_id: [] for run_id in run_ids}
    for job_id, token in rows:
        out[job_id].append(token)
    return out


@pytest.mark.timeout(120)
def test_sweep_runs_on_a_separate_scheduler_and_worker(cluster, tmp_path):
    addr, scheduler, worker = cluster
    db_file = tmp_path / "beamsense.db"
    server = ServerProcess(
        database_url=f"sqlite:///{db_file}",
        port=free_port(),
        workers=1,  # start() waits until /api/health lists this many Dask workers
        executor="dask",
        dask_scheduler=addr,
    )

    def _worker_view(dask_worker: distributed.Worker) -> dict[str, Any]:
        """On the worker: its pid and how often it began executing each beamsense task.
        (Defined in the test, so cloudpickle ships it by value: the worker cannot import tests.)"""
        executions: dict[str, int] = {}
        for entry in dask_worker.state.log:
            key, finish = entry[0], entry[2] if len(entry) > 2 else None
            if isinstance(key, str) and key.startswith("beamsense-") and finish == "executing":
                executions[key] = executions.get(key, 0) + 1
        return {"pid": os.getpid(), "executions": executions}

    t0 = time.monotonic()
    try:
        server.start()
        with server.client() as client:
            health = client.get("/api/health").json()["executor"]
            accepted = client.post(
                "/api/sweeps",
                json={
                    "name": "dask cluster",
                    "base": {"strategy": "push", "time_limit_s": 3},
                    "grid": {"beams.k1": [0.05, 0.2], "seed": [0, 1]},
                },
            )
            assert accepted.status_code == 202, accepted.text
            sweep_id, run_ids = accepted.json()["id"], accepted.json()["run_ids"]

            def sweep_done() -> dict[str, Any] | None:
                body = client.get(f"/api/sweeps/{sweep_id}").json()
                return body if body["progress"]["done"] == body["n_runs"] else None

            sweep = wait_for(sweep_done, 45, interval_s=0.2, what="the sweep on the dask worker")
            runs = [client.get(f"/api/runs/{run_id}").json() for run_id in run_ids]
            results = [client.get(f"/api/runs/{run_id}/result") for run_id in run_ids]
            health_after = client.get("/api/health").json()["executor"]
        assert server.proc is not None and server.proc.poll() is None

        with distributed.Client(addr, timeout=10, set_as_default=False) as probe:
            views = probe.run(_worker_view)
    finally:
        server.stop()
    elapsed = time.monotonic() - t0
    print(f"dask cluster sweep: {len(run_ids)} runs, {elapsed:.1f} s from server start to stop")

    # The API reached the scheduler process and sees exactly the one worker process, not itself.
    assert server.proc.returncode is not None
    worker_pids = {p.pid for p in psutil.Process(worker.pid).children(recursive=True)}
    assert len(views) == 1, views
    ((worker_address, view),) = views.items()
    assert view["pid"] in worker_pids, (view, worker_pids)  # the process the nanny started
    assert view["pid"] not in (server.proc.pid, scheduler.pid, os.getpid())
    for h in (health, health_after):
        assert h["kind"] == "dask" and h["scheduler"] == addr
        assert [(w["name"], w["alive"]) for w in h["workers"]] == [(worker_address, True)], h
        assert h["workers"][0]["pid"] == view["pid"]  # /api/health names the worker's process
    assert health_after["in_flight"] == 0

    # Every run succeeded exactly once, on the dispatcher's Dask path, with a downloadable result.
    assert len(run_ids) == 4 and sweep["progress"]["counts"].get("succeeded") == 4, sweep
    for run, response in zip(runs, results, strict=True):
        assert run["status"] == "succeeded", run
        assert run["attempts"] == 1 and len(run["attempt_history"]) == 1, run
        attempt = run["attempt_history"][0]
        assert attempt["outcome"] == "succeeded" and attempt["worker"].startswith("dask@"), attempt
        assert response.status_code == 200, response.text
        disposition = response.headers["content-disposition"]
        assert f'filename="beamsense-run-{run["id"]}.json"' in disposition
        result = response.json()
        assert result["schema_version"] == SCHEMA_VERSION
        assert result["config"]["strategy"] == "push" and result["config"]["time_limit_s"] == 3
        assert result["config"]["beams"]["k1"] == run["config"]["beams"]["k1"]
        assert result["config"]["seed"] == run["config"]["seed"]
        assert result["outcome"] in ("traversed", "stuck")
    grid = {(r["config"]["beams"]["k1"], r["config"]["seed"]) for r in runs}
    assert grid == {(0.05, 0), (0.05, 1), (0.2, 0), (0.2, 1)}

    # The separate worker process executed each run's single attempt once, and nothing else did.
    tokens = _attempt_tokens(db_file, run_ids)
    assert all(len(t) == 1 for t in tokens.values()), tokens
    expected = {f"beamsense-{t[0]}": 1 for t in tokens.values()}
    assert view["executions"] == expected, (view, expected)
    assert worker.alive() and scheduler.alive(), worker.log() + scheduler.log()
