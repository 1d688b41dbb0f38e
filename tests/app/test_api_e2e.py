"""End to end against a real uvicorn server with two real worker processes and real simulate().

Ordered: the bad-requests test runs first, on a quiet database, so its before/after hash is exact.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import os
import signal
import sqlite3
import threading
import time

import httpx
import pytest
from live_server import wait_for

from sim.result import OUTCOMES, SCHEMA_VERSION, SERIES_SCALARS, SERIES_VECTORS

SHORT = {"strategy": "push", "time_limit_s": 3}


def _db_fingerprint(server) -> str:
    """Row counts and a hash of every row of every table."""
    path = server.database_url.removeprefix("sqlite:///")
    con = sqlite3.connect(path)
    try:
        h = hashlib.sha256()
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]
        for table in sorted(tables):
            rows = sorted(repr(r) for r in con.execute(f'SELECT * FROM "{table}"'))
            h.update(f"{table}:{len(rows)}:".encode())
            for r in rows:
                h.update(r.encode())
        return h.hexdigest()
    finally:
        con.close()


def _wait_done(client, run_id: str, timeout_s: float = 60) -> dict:
    def done():
        body = client.get(f"/api/runs/{run_id}").json()
        return body if body["status"] in ("succeeded", "failed", "cancelled") else None

    return wait_for(done, timeout_s, what=f"run {run_id} to finish")


BAD_REQUESTS = [
    # (method, path, body-or-raw, headers, expected status, field (or None), text in message)
    ("POST", "/api/runs", {"beams": {"k1": 7}}, {}, 422, "beams.k1", "<= 5.0 N m/rad"),
    ("POST", "/api/runs", {"beams": {"k2": 0}}, {}, 422, "beams.k2", ">= 0.001"),
    ("POST", "/api/runs", b'{"beams": {"k1": NaN}}', {}, 422, "beams.k1", "finite"),
    ("POST", "/api/runs", b'{"time_limit_s": Infinity}', {}, 422, "time_limit_s", "finite"),
    ("POST", "/api/runs", {"speed": 3}, {}, 422, "speed", "unknown field"),
    ("POST", "/api/runs", {"beams": {"stiffness": 1}}, {}, 422, "beams.stiffness", "unknown"),
    ("POST", "/api/runs", {"strategy": "fly"}, {}, 422, "strategy", "must be one of"),
    ("POST", "/api/runs", {"seed": 1.5}, {}, 422, "seed", "integer"),
    ("POST", "/api/runs", {"time_limit_s": "3"}, {}, 422, "time_limit_s", "number"),
    ("POST", "/api/runs", {"control": {"limits": 1}}, {}, 422, "control.limits", "true or false"),
    (
        "POST",
        "/api/runs",
        {"control": {"sensorimotor_delay_s": 0.05}},
        {},
        422,
        "control.sensorimotor_delay_s",
        ">= sensing.sensing_time_s",
    ),
    ("POST", "/api/runs", {"record_hz": 300}, {}, 422, "record_hz", "divide"),
    (
        "POST",
        "/api/runs",
        {"field": {"rows": [{"spacing": 0.3}]}},
        {},
        422,
        "field.rows[0].spacing",
        ">= 0.4",
    ),
    (
        "POST",
        "/api/runs",
        {"field": {"rows": [{}], "count": 2}},
        {},
        422,
        "field.count",
        "must be 0",
    ),
    ("POST", "/api/runs", {"field": {"rows": [{}] * 13}}, {}, 422, "field.rows", "at most 12"),
    (
        "POST",
        "/api/runs",
        {"field": {"rows": [{"k1": "stiff"}]}},
        {},
        422,
        "field.rows[0].k1",
        "number",
    ),
    ("POST", "/api/runs", b"{not json", {}, 422, None, "not valid JSON"),
    ("POST", "/api/runs", [1, 2], {}, 422, None, "JSON object"),
    (
        "POST",
        "/api/runs",
        b'{"seed": 1, "pad": "' + b"x" * (1024 * 1024) + b'"}',
        {},
        413,
        None,
        "too large",
    ),
    (
        "POST",
        "/api/sweeps",
        {"grid": {"beams.k1": [0.1, 9]}},
        {},
        422,
        "grid.beams.k1[1]",
        "<= 5.0",
    ),
    ("POST", "/api/sweeps", {"grid": {"beams.kx": [0.1]}}, {}, 422, "grid.beams.kx", "unknown"),
    (
        "POST",
        "/api/sweeps",
        {"grid": {"seed": list(range(50)), "beams.k1": [0.1 * i for i in range(1, 42)]}},
        {},
        422,
        "grid",
        "limit is 2000",
    ),
    (
        "POST",
        "/api/sweeps",
        {"configs": [{}, {"beams": {"k1": -1}}]},
        {},
        422,
        "configs[1].beams.k1",
        ">= 0.001",
    ),
    ("POST", "/api/sweeps", {"study": "no-such-study"}, {}, 422, "study", "unknown study"),
    ("GET", "/api/runs?limit=0", None, {}, 422, "limit", ">= 1"),
    ("GET", "/api/landscape?k1=9", None, {}, 422, "k1", "<= 5.0"),
    ("POST", "/api/runs/does-not-exist/cancel", None, {}, 404, None, "no run"),
    # DNS rebinding arrives as a foreign Host; a cross-site page's write as a foreign Origin
    ("POST", "/api/runs", SHORT, {"Host": "attacker.example"}, 400, "Host", "not a name of"),
    ("GET", "/api/runs", None, {"Host": "attacker.example:8000"}, 400, "Host", "not a name of"),
    (
        "POST",
        "/api/runs",
        b'{"strategy": "push"}',
        {"Origin": "http://attacker.example", "content-type": "text/plain"},
        403,
        "Origin",
        "refused",
    ),
    (
        "POST",
        "/api/sweeps/does-not-exist/cancel",
        None,
        {"Origin": "http://127.0.0.1.attacker.example"},
        403,
        "Origin",
        "refused",
    ),
]


def test_bad_requests_are_4xx_and_change_nothing(server):
    before = _db_fingerprint(server)
    with server.client() as client:
        for method, path, body, headers, status, field, text in BAD_REQUESTS:
            if isinstance(body, bytes):
                kw = {"content": body, "headers": {"content-type": "application/json", **headers}}
            else:
                kw = {"json": body} if body is not None else {}
                kw["headers"] = headers
            r = client.request(method, path, **kw)
            assert r.status_code == status, (
                path,
                body if not isinstance(body, bytes) else "",
                r.text,
            )
            detail = r.json()["detail"]
            assert isinstance(detail, list) and detail, r.text
            assert detail[0]["field"] == field, (path, r.text)
            assert text in detail[0]["message"], (path, r.text)

        def chunked():  # no Content-Length: the limit is enforced while streaming
            yield b'{"seed": 1, "pad": "'
            for _ in range(300):
                yield b"x" * 4096
            yield b'"}'

        r = client.post(
            "/api/runs", content=chunked(), headers={"content-type": "application/json"}
        )
        assert r.status_code == 413 and "too large" in r.json()["detail"][0]["message"]
    assert len(BAD_REQUESTS) >= 20
    assert _db_fingerprint(server) == before


def test_submit_poll_download(server):
    with server.client() as client:
        r = client.post("/api/runs", json=SHORT)
        assert r.status_code == 202
        accepted = r.json()
        run_id = accepted["id"]
        assert accepted["links"]["result"] == f"/api/runs/{run_id}/result"
        assert r.headers["location"] == f"/api/runs/{run_id}"
        run = _wait_done(client, run_id)
        assert run["status"] == "succeeded", run
        assert run["attempts"] == 1 and run["attempt_history"][0]["outcome"] == "succeeded"
        assert run["progress"]["sim_time_s"] == pytest.approx(run["summary"]["sim_time_s"])

        r = client.get(f"/api/runs/{run_id}/result")
        assert r.status_code == 200
        assert r.headers["content-disposition"] == (
            f'attachment; filename="beamsense-run-{run_id}.json"'
        )
        result = json.loads(r.content)  # standard JSON: no NaN literals
    assert result["schema_version"] == SCHEMA_VERSION
    assert result["config"] == run["config"]
    assert result["config"]["strategy"] == "push" and result["config"]["time_limit_s"] == 3
    assert result["outcome"] in OUTCOMES
    assert result["versions"]["mujoco"]
    energy = result["energy"]
    assert energy["total_mj"] == pytest.approx(sum(energy["by_actuator_mj"].values()))
    series = result["series"]
    assert set(SERIES_SCALARS) | set(SERIES_VECTORS) <= set(series)
    t = series["t_s"]
    assert len(t) >= 100 * result["summary"]["sim_time_s"] - 1  # >= 100 Hz
    assert all(b > a for a, b in itertools.pairwise(t))
    assert result["summary"]["energy_mj"] == pytest.approx(run["summary"]["energy_mj"])


def test_a_field_runs_and_a_sweep_over_field_seeds_expands(server):
    rows = [{"k1": 0.01, "k2": 0.01}, {"k1": 0.3, "k2": 0.2, "offset_y": 0.01}, {"k1": 0.02}]
    with server.client() as client:
        r = client.post("/api/runs", json={"strategy": "push", "field": {"rows": rows}})
        assert r.status_code == 202, r.text
        run = _wait_done(client, r.json()["id"], timeout_s=120)
        assert run["status"] == "succeeded", run
        assert run["config"]["field"]["rows"][1]["offset_y"] == 0.01
        result = client.get(run["links"]["result"]).json()
        sweep = client.post(
            "/api/sweeps",
            json={
                "name": "field seeds",
                "base": {"strategy": "push", "field": {"count": 2}},
                "grid": {"field.seed": [1, 2, 3]},
            },
        )
        assert sweep.status_code == 202, sweep.text
        configs = [client.get(f"/api/runs/{i}").json()["config"] for i in sweep.json()["run_ids"]]
    assert result["outcome"] == "traversed" and result["summary"]["rows"] == 3
    assert [row["k1"] for row in result["rows"]] == [0.01, 0.3, 0.02]
    assert [row["hinge_x_m"] for row in result["rows"]] == pytest.approx([0.0, 0.45, 0.9])
    assert sum(result["energy"]["by_row_mj"]) == pytest.approx(result["energy"]["total_mj"])
    assert {f"theta{i}_rad" for i in range(1, 7)} <= set(result["series"])
    assert {f"contact{i}_force_n" for i in range(1, 7)} <= set(result["series"])
    assert sorted(c["field"]["seed"] for c in configs) == [1, 2, 3]
    assert all(c["field"]["count"] == 2 for c in configs)


def test_idempotency_key(server):
    with server.client() as client:
        headers = {"Idempotency-Key": "same-request-1"}
        first = client.post("/api/runs", json=SHORT, headers=headers)
        again = client.post("/api/runs", json=SHORT, headers=headers)
        assert first.status_code == again.status_code == 202
        assert first.json()["id"] == again.json()["id"]
        assert again.headers.get("idempotent-replayed") == "true"
        # the same request with defaults spelled out is the same request
        spelled = {**SHORT, "seed": 0, "beams": {"k1": 0.2}, "control": {"kp": 0.1}}
        same = client.post("/api/runs", json=spelled, headers=headers)
        assert same.status_code == 202 and same.json()["id"] == first.json()["id"]
        sweep_headers = {"Idempotency-Key": "same-sweep-1"}
        sweep = client.post("/api/sweeps", json={"configs": [SHORT]}, headers=sweep_headers)
        sweep_again = client.post(
            "/api/sweeps", json={"configs": [{**SHORT, "seed": 0}]}, headers=sweep_headers
        )
        assert sweep.status_code == sweep_again.status_code == 202
        assert sweep.json()["id"] == sweep_again.json()["id"]
        other = client.post("/api/runs", json={**SHORT, "seed": 5}, headers=headers)
        assert other.status_code == 422
        assert other.json()["detail"][0]["field"] == "Idempotency-Key"
        listed = client.get("/api/runs", params={"limit": 500}).json()["data"]
        assert sum(1 for r in listed if r["id"] == first.json()["id"]) == 1
        _wait_done(client, first.json()["id"])


def test_sweep_of_12_runs_and_csv(server):
    grid = {"beams.k1": [0.05, 0.1, 0.2], "strategy": ["push", "push_limited"], "seed": [0, 1]}
    with server.client() as client:
        r = client.post(
            "/api/sweeps", json={"name": "e2e", "base": {"time_limit_s": 2}, "grid": grid}
        )
        assert r.status_code == 202, r.text
        sweep = r.json()
        assert sweep["n_runs"] == 12 and len(set(sweep["run_ids"])) == 12

        etas = []  # the progress's ETA as polled: seconds while runs are left, then none

        def finished():
            body = client.get(f"/api/sweeps/{sweep['id']}/progress").json()
            etas.append((body["progress"]["done"], body["progress"]["eta_s"]))
            return body["progress"]["done"] == 12

        wait_for(finished, 90, what="sweep to finish")
        body = client.get(f"/api/sweeps/{sweep['id']}").json()
        assert etas[-1] == (12, None) and body["progress"]["eta_s"] is None
        assert all((eta is None) == (done in (0, 12)) for done, eta in etas), etas
        assert all(eta >= 0 for _, eta in etas if eta is not None)
        assert body["progress"]["counts"]["succeeded"] == 12
        assert body["varied"] == list(grid)
        r = client.get(f"/api/sweeps/{sweep['id']}", params={"format": "csv"})
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
        rows = list(csv.DictReader(io.StringIO(r.text)))
        plot = client.get(sweep["links"]["plot"])
        assert plot.status_code == 200 and plot.headers["content-type"] == "image/png"
        assert plot.content.startswith(b"\x89PNG") and len(plot.content) > 5000
        bad_axis = client.get(sweep["links"]["plot"], params={"x": "nope"})
        assert bad_axis.status_code == 422 and bad_axis.json()["detail"][0]["field"] == "x"
        runs = {rid: client.get(f"/api/runs/{rid}").json() for rid in sweep["run_ids"]}
    assert len(rows) == 12
    assert list(rows[0])[:6] == ["index", "run_id", "status", "beams.k1", "strategy", "seed"]
    expected = list(itertools.product(*grid.values()))
    for i, row in enumerate(rows):
        k1, strategy, seed = expected[i]
        assert int(row["index"]) == i and row["run_id"] == sweep["run_ids"][i]
        assert float(row["beams.k1"]) == k1 and row["strategy"] == strategy
        assert int(row["seed"]) == seed and row["status"] == "succeeded"
        run = runs[row["run_id"]]
        assert run["config"]["beams"]["k1"] == k1 and run["config"]["strategy"] == strategy
        assert float(row["energy_mj"]) == pytest.approx(run["summary"]["energy_mj"])
        assert row["outcome"] == run["summary"]["outcome"]


def test_cancel_a_running_job(server):
    with server.client() as client:
        run_id = client.post(
            "/api/runs", json={"strategy": "push", "time_limit_s": 60, "pace": "realtime"}
        ).json()["id"]
        wait_for(
            lambda: client.get(f"/api/runs/{run_id}").json()["progress"]["sim_time_s"] > 0.3,
            30,
            what="the run to make progress",
        )
        r = client.post(f"/api/runs/{run_id}/cancel")
        assert r.status_code == 202 and r.json()["cancel_requested"]
        run = _wait_done(client, run_id, timeout_s=10)
        assert run["status"] == "cancelled"
        assert run["attempt_history"][-1]["outcome"] == "cancelled"
        assert run["progress"]["sim_time_s"] < 10  # stopped long before its 60 s
        assert client.get(f"/api/runs/{run_id}/result").status_code == 409
        assert client.post(f"/api/runs/{run_id}/cancel").status_code == 202  # idempotent


def test_sigkill_a_worker_reruns_its_job(server):
    with server.client() as client:
        pids_before = {w["pid"] for w in client.get("/api/health").json()["executor"]["workers"]}
        run_id = client.post(
            "/api/runs", json={"strategy": "push", "time_limit_s": 3, "pace": "realtime"}
        ).json()["id"]
        run = wait_for(
            lambda: (
                (b := client.get(f"/api/runs/{run_id}").json())["progress"]["sim_time_s"] > 0.5
                and b
            ),
            30,
            what="the run to be mid-way",
        )
        worker = run["attempt_history"][-1]["worker"]  # "local-<i>:<pid>"
        pid = int(worker.rsplit(":", 1)[1])
        assert pid in pids_before
        os.kill(pid, signal.SIGKILL)
        run = _wait_done(client, run_id, timeout_s=30)
        health = client.get("/api/health").json()["executor"]
    assert run["status"] == "succeeded", run
    outcomes = [a["outcome"] for a in run["attempt_history"]]
    assert outcomes == ["expired", "succeeded"], run["attempt_history"]
    assert run["attempt_history"][1]["worker"] != worker
    assert health["restarts"] >= 1 and pid not in {w["pid"] for w in health["workers"]}
    assert all(w["alive"] for w in health["workers"]) and len(health["workers"]) == 2


def test_a_sweep_of_the_optimal_strategy_runs_like_any_other(server):
    """Both optimisation problems as a sweep: each run is a normal result (energy by actuator
    and phase, series for the viewer) that replays its optimum's energy, with the optimum's
    record beside it; only the after-sensing one has a sensing phase."""
    base = {
        "strategy": "optimal",
        "beams": {"k1": 0.2, "k2": 0.2},
        "optimal": {"budget": 16},
        "control": {"refine_budget": 4},
    }
    grid = {"optimal.problem": ["free", "after_sensing"]}
    with server.client() as client:
        r = client.post("/api/sweeps", json={"name": "optima", "base": base, "grid": grid})
        assert r.status_code == 202, r.text
        sweep = r.json()

        def finished():
            body = client.get(f"/api/sweeps/{sweep['id']}").json()
            return body if body["progress"]["done"] == 2 else None

        body = wait_for(finished, 400, what="the optimal sweep to finish")
        assert body["progress"]["counts"]["succeeded"] == 2, body
        results = {
            problem: json.loads(client.get(f"/api/runs/{rid}/result").content)
            for problem, rid in zip(grid["optimal.problem"], sweep["run_ids"], strict=True)
        }
    for problem, result in results.items():
        optimum = result["extras"]["optimal"]
        assert result["config"]["optimal"]["problem"] == optimum["problem"] == problem
        assert result["outcome"] == "traversed"
        energy = result["energy"]
        assert energy["total_mj"] == pytest.approx(optimum["energy_mj"], rel=0.01)
        assert energy["total_mj"] == pytest.approx(sum(energy["by_actuator_mj"].values()))
        assert (
            energy["total_mj"]
            <= min(c["energy_mj"] for c in optimum["incumbents"] if c["outcome"] == "traversed")
            + 1e-9
        )
        assert set(SERIES_SCALARS) | set(SERIES_VECTORS) <= set(result["series"])
    assert "sensing_and_delay" in results["after_sensing"]["energy"]["by_phase_mj"]
    assert "sensing_and_delay" not in results["free"]["energy"]["by_phase_mj"]


def test_oversized_sweeps_are_refused_before_validation_and_health_stays_quick(server):
    """Three sweeps of 100,000 configs (400 kB each) at once: each is counted and refused
    before its configs are validated, and the API answers health meanwhile."""
    body = json.dumps({"configs": [{}] * 100_000}).encode()
    answers: list[tuple[int, str, float]] = []

    def submit() -> None:
        with httpx.Client(base_url=server.url, timeout=30) as client:
            t0 = time.perf_counter()
            r = client.post(
                "/api/sweeps", content=body, headers={"content-type": "application/json"}
            )
            answers.append(
                (r.status_code, r.json()["detail"][0]["field"], time.perf_counter() - t0)
            )

    health: list[float] = []
    with server.client() as client:
        client.get("/api/health")  # a warm connection
        threads = [threading.Thread(target=submit) for _ in range(3)]
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            t0 = time.perf_counter()
            assert client.get("/api/health").status_code == 200
            health.append(time.perf_counter() - t0)
        for t in threads:
            t.join()
    assert [(status, field) for status, field, _ in answers] == [(422, "configs")] * 3
    assert max(s for _, _, s in answers) < 3.0, answers
    # validated on the event loop, each body stalled health for seconds; a loaded CI machine
    # adds scheduling noise of a few hundred ms (bench/service_load.py measures it quietly)
    health.sort()
    assert health and health[len(health) // 2] < 0.1 and health[-1] < 1.0, health[-3:]


def _pages(server) -> int:
    """The database file's size in pages, after folding the WAL back into it."""
    con = sqlite3.connect(server.database_url.removeprefix("sqlite:///"))
    try:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        return con.execute("PRAGMA page_count").fetchone()[0]
    finally:
        con.close()


def test_deleting_runs_and_sweeps_gives_their_space_back(server):
    with server.client() as client:
        runs = [client.post("/api/runs", json={**SHORT, "seed": i}).json()["id"] for i in range(12)]
        sweep = client.post("/api/sweeps", json={"configs": [SHORT] * 4}).json()
        for run_id in [*runs, *sweep["run_ids"]]:
            _wait_done(client, run_id)
        con = sqlite3.connect(server.database_url.removeprefix("sqlite:///"))
        stored = con.execute("SELECT sum(length(json_gzip)), count(*) FROM results").fetchone()
        page = con.execute("PRAGMA page_size").fetchone()[0]
        con.close()
        before = _pages(server)
        for run_id in runs:
            assert client.delete(f"/api/runs/{run_id}").status_code == 204
        assert client.delete(f"/api/sweeps/{sweep['id']}").status_code == 204
        after = _pages(server)
        for run_id in [runs[0], sweep["run_ids"][0]]:
            assert client.get(f"/api/runs/{run_id}").status_code == 404
            assert client.get(f"/api/runs/{run_id}/result").status_code == 404
        assert client.get(f"/api/sweeps/{sweep['id']}").status_code == 404
        assert client.delete(f"/api/runs/{runs[0]}").status_code == 404
        listed = {r["id"] for r in client.get("/api/runs", params={"limit": 500}).json()["data"]}
        assert listed.isdisjoint(runs) and listed.isdisjoint(sweep["run_ids"])
    con = sqlite3.connect(server.database_url.removeprefix("sqlite:///"))
    left = con.execute(
        f"SELECT count(*) FROM attempts WHERE job_id IN ({','.join('?' * len(runs))})", runs
    ).fetchone()[0]
    con.close()
    assert left == 0
    # at least half of the deleted results' bytes have left the file (they were most of it)
    freed_bytes = (before - after) * page
    assert stored[1] >= 16 and freed_bytes > 0.5 * stored[0] * 16 / stored[1], (before, after)


def test_deleting_a_running_run_stops_it_and_the_worker_carries_on(server):
    with server.client() as client:
        long_run = client.post(
            "/api/runs", json={"strategy": "push", "pace": "realtime", "time_limit_s": 30}
        ).json()["id"]
        wait_for(
            lambda: client.get(f"/api/runs/{long_run}").json()["status"] == "running",
            60,
            what="the run to start",
        )
        assert client.delete(f"/api/runs/{long_run}").status_code == 204
        assert client.get(f"/api/runs/{long_run}").status_code == 404
        after = [
            client.post("/api/runs", json={**SHORT, "seed": 40 + i}).json()["id"] for i in (0, 1)
        ]
        for run_id in after:  # both workers are free again: the deleted run's stopped
            assert _wait_done(client, run_id, timeout_s=60)["status"] == "succeeded"
