"""BEAMSENSE_EXECUTOR=dask: the server's dispatcher feeds a (local, in-test) Dask cluster."""

from __future__ import annotations

import pytest
from live_server import ServerProcess, free_port, wait_for

distributed = pytest.importorskip("distributed")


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
    assert result["config"]["seed"] == 0 and result["schema_version"] == 1
    assert cancelled["status"] == "cancelled"
    assert health["kind"] == "dask" and len(health["workers"]) == 1
