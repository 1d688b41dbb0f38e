"""BEAMSENSE_EXECUTOR=dask: the server's dispatcher feeds a (local, in-test) Dask cluster."""

from __future__ import annotations

import threading
import time

import distributed
import pytest
from live_server import ServerProcess, free_port, wait_for

from app.executors.dask_executor import DaskExecutor
from app.jobqueue import enqueue
from app.models import Job
from app.settings import Settings
from sim.config import RunConfig
from sim.result import SCHEMA_VERSION


@pytest.fixture(scope="module")
def cluster():
    cluster = distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=None,
    )
    yield cluster
    cluster.close()


def test_dask_executor_runs_and_cancels(cluster, tmp_path):
    server = ServerProcess(
        database_url=f"sqlite:///{tmp_path / 'beamsense.db'}",
        port=free_port(),
        workers=1,  # the server waits for this many Dask workers
        executor="dask",
        dask_scheduler=cluster.scheduler_address,
    )
    server.start()
    try:
        with server.client() as client:
            ids = [
                client.post(
                    "/api/runs", json={"strategy": "push", "time_limit_s": 2, "seed": i}
                ).json()["id"]
                for i in range(3)
            ]
            slow = client.post(
                "/api/runs", json={"strategy": "push", "time_limit_s": 60, "pace": "realtime"}
            ).json()["id"]

            def finished(run_id):
                body = client.get(f"/api/runs/{run_id}").json()
                return body if body["status"] in ("succeeded", "failed", "cancelled") else None

            runs = [wait_for(lambda i=i: finished(i), 60, what="dask run") for i in ids]
            wait_for(lambda: client.get(f"/api/runs/{slow}").json()["status"] == "running", 30)
            assert client.post(f"/api/runs/{slow}/cancel").status_code == 202
            cancelled = wait_for(lambda: finished(slow), 20, what="dask cancel")
            result = client.get(f"/api/runs/{ids[0]}/result").json()
            health = client.get("/api/health").json()["executor"]
    finally:
        server.stop()
    assert [r["status"] for r in runs] == ["succeeded"] * 3
    assert all(r["attempt_history"][0]["worker"].startswith("dask@") for r in runs)
    assert result["config"]["seed"] == 0 and result["schema_version"] == SCHEMA_VERSION
    assert cancelled["status"] == "cancelled"
    assert health["kind"] == "dask" and len(health["workers"]) == 1


def test_dask_realtime_runs_stream_live_frames_to_the_viewer_sink(cluster, db):
    """A realtime run on a Dask worker sends its frames back through the scheduler while it runs
    (batched every 0.1 s), in order, and the dispatcher hands them to the frame sink as a local
    worker's frames are; a fast run sends none."""

    received: list[tuple[str, dict, float]] = []
    lock = threading.Lock()

    def sink(run_id, frame):
        with lock:
            received.append((run_id, frame, time.monotonic()))

    live = RunConfig(strategy="push", pace="realtime", time_limit_s=2.0).to_dict()
    fast = RunConfig(strategy="push", time_limit_s=2.0).to_dict()
    with db.transaction() as session:
        live_id, fast_id = enqueue(session, [live, fast], max_attempts=1)
    settings = Settings(executor="dask", dask_scheduler=cluster.scheduler_address, workers=1)
    executor = DaskExecutor(db, settings, frame_sink=sink)
    executor.start()
    try:
        wait_for(lambda: _status(db, live_id) == "succeeded", 60, what="live run done")
        done_at = time.monotonic()
        wait_for(lambda: _status(db, fast_id) == "succeeded", 30, what="fast run done")
    finally:
        executor.stop()
    assert {run_id for run_id, _, _ in received} == {live_id}
    times = [frame["t_s"] for _, frame, _ in received]
    assert times == sorted(times) and times[-1] > 1.9  # the whole run, in order
    arrivals = [at for *_, at in received]
    assert arrivals[0] < done_at - 1.0  # live: the first frames came while the 2 s run went on
    assert arrivals[-1] - arrivals[0] > 1.0  # spread over the run's real time
    assert {"x_m", "roll_rad", "contact1_force_n"} <= set(received[0][1])
    assert _scheduler_queues(cluster) == {}  # both sides released the run's frame queue


def test_dask_realtime_run_without_a_viewer_leaves_no_frames_on_the_scheduler(cluster, db):

    live = RunConfig(strategy="push", pace="realtime", time_limit_s=1.0).to_dict()
    with db.transaction() as session:
        (job_id,) = enqueue(session, [live], max_attempts=1)
    settings = Settings(executor="dask", dask_scheduler=cluster.scheduler_address, workers=1)
    executor = DaskExecutor(db, settings, frame_sink=None)
    executor.start()
    try:
        wait_for(lambda: _status(db, job_id) == "succeeded", 30, what="realtime run done")
    finally:
        executor.stop()
    assert _scheduler_queues(cluster) == {}


def test_stopping_mid_run_stops_the_task_and_frees_its_frame_queue(cluster, db):
    """future.cancel() alone would leave a running task publishing into a queue nobody drains:
    the dispatcher also raises the run's cancel event, and the task lets go of its queue."""

    frames: list[dict] = []
    live = RunConfig(strategy="push", pace="realtime", time_limit_s=20.0).to_dict()
    with db.transaction() as session:
        (job_id,) = enqueue(session, [live], max_attempts=3)
    settings = Settings(executor="dask", dask_scheduler=cluster.scheduler_address, workers=1)
    executor = DaskExecutor(db, settings, frame_sink=lambda run_id, frame: frames.append(frame))
    executor.start()
    try:
        wait_for(lambda: len(frames) > 10, 30, what="live frames")
    finally:
        executor.stop()
    assert _status(db, job_id) == "queued"  # handed back for another executor to run
    wait_for(lambda: _scheduler_queues(cluster) == {}, 10, what="the frame queue released")
    wait_for(lambda: not cluster.scheduler.tasks, 10, what="the task stopped")


def _scheduler_queues(cluster) -> dict:
    return dict(cluster.scheduler.extensions["queues"].queues)


def _status(db, job_id) -> str:

    with db.read() as session:
        return session.get(Job, job_id).status.value
