"""The app in-process (TestClient runs the real lifespan): settings, auth, docs, studies, viewer."""

from __future__ import annotations

import logging
import socket
import time
from importlib import metadata

import pytest
from fastapi.testclient import TestClient
from live_server import free_port, wait_for
from pydantic import ValidationError

from app.main import create_app
from app.settings import Settings
from sim.config import RunConfig
from sim.result import SCHEMA_VERSION
from sim.studies import study_configs, study_names

TOKEN = "t" * 24


def _settings(db_url: str, **kw) -> Settings:
    """Without the planner cache's start-up warm-up (a child process per app), but where a test
    asks for it."""
    base = {
        "database_url": db_url,
        "workers": 0,
        "viewer_enabled": False,
        "port": free_port(),
        "allowed_hosts": ["testserver"],  # TestClient's Host
        "warm_planner_cache": False,
    }
    return Settings(**(base | kw))


@pytest.mark.parametrize(
    ("kw", "text"),
    [
        ({"host": "0.0.0.0"}, "not a loopback address"),
        ({"api_token": "short"}, "at least 16 characters"),
        ({"port": 9000, "viewer_port": 9000}, "must differ"),
        ({"executor": "dask"}, "BEAMSENSE_DASK_SCHEDULER"),
        ({"lease_s": 1, "heartbeat_s": 1}, "at least twice"),
        ({"workers": -1}, "greater than or equal to 0"),
        ({"database_url": "beamsense.db"}, "SQLAlchemy URL"),
        ({"executor": "threads"}, "'local' or 'dask'"),
    ],
)
def test_settings_refuse_unsafe_values(kw, text):
    with pytest.raises(ValidationError, match=text):
        Settings(**kw)


def test_settings_from_environment(monkeypatch):
    for var in ("BEAMSENSE_DATABASE_URL", "DATABASE_URL"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("DATABASE_URL", "sqlite:////tmp/fallback.db")
    monkeypatch.setenv("BEAMSENSE_PORT", "8123")
    monkeypatch.setenv("BEAMSENSE_HOST", "0.0.0.0")
    monkeypatch.setenv("BEAMSENSE_API_TOKEN", TOKEN)
    s = Settings()
    assert (s.database_url, s.port, s.host) == ("sqlite:////tmp/fallback.db", 8123, "0.0.0.0")
    monkeypatch.setenv("BEAMSENSE_DATABASE_URL", "sqlite:////tmp/preferred.db")
    assert Settings().database_url == "sqlite:////tmp/preferred.db"
    assert Settings().workers >= 1 and Settings().executor == "local"


def test_token_guards_writes_only(db_url):
    with TestClient(create_app(_settings(db_url, api_token=TOKEN))) as client:
        r = client.post("/api/runs", json={})
        assert r.status_code == 401 and "Bearer" in r.json()["detail"][0]["message"]
        assert r.headers["www-authenticate"] == "Bearer"
        wrong = client.post("/api/runs", json={}, headers={"Authorization": "Bearer nope"})
        assert wrong.status_code == 401
        ok = client.post("/api/runs", json={}, headers={"Authorization": f"Bearer {TOKEN}"})
        assert ok.status_code == 202
        assert client.get("/api/runs").json()["count"] == 1  # reads stay open


def test_docs_are_served_offline(db_url):
    with TestClient(create_app(_settings(db_url))) as client:
        html = client.get("/docs").text
        assert "/docs-assets/swagger-ui-bundle.js" in html and "/docs-assets/swagger-ui.css" in html
        assert "cdn" not in html.lower()
        js = client.get("/docs-assets/swagger-ui-bundle.js")
        assert js.status_code == 200 and len(js.content) > 100_000
        assert client.get("/docs-assets/swagger-ui.css").status_code == 200
        redoc = client.get("/redoc").text
        assert "/docs-assets/redoc.standalone.js" in redoc and "fonts.googleapis" not in redoc
        schema = client.get("/openapi.json").json()
        k1 = schema["components"]["schemas"]["BeamsConfigIn"]["properties"]["k1"]
        assert (k1["minimum"], k1["maximum"]) == (0.001, 5.0)  # from sim.config.BOUNDS
        assert client.get("/api/version").json()["result_schema_version"] == SCHEMA_VERSION


def test_version_names_the_installed_packages(db_url):
    with TestClient(create_app(_settings(db_url))) as client:
        versions = client.get("/api/version").json()
        title = client.get("/openapi.json").json()["info"]
    assert versions["beamsense"] == metadata.version("beamsense") == title["version"]
    assert versions["mujoco"] == metadata.version("mujoco")
    assert versions["fastapi"] == metadata.version("fastapi")
    assert versions["sqlalchemy"] == metadata.version("sqlalchemy")


def test_health_says_whether_the_planner_cache_is_warm(db_url):
    """The start-up warm-up runs in the background and says so: warming, then warm with what the
    cache holds (the session's cache is already warm, so it only reads); off when disabled."""
    with TestClient(create_app(_settings(db_url, warm_planner_cache=True))) as client:
        first = client.get("/api/health").json()
        assert first["planner_cache"]["status"] in ("warming", "warm")
        health = wait_for(
            lambda: (h := client.get("/api/health").json())["warm"] and h, timeout_s=120
        )
    cache = health["planner_cache"]
    assert cache["status"] == "warm" and cache["error"] is None and cache["wall_s"] > 0
    assert cache["held"][0] == "geometry grid" and len(cache["held"]) == 3
    with TestClient(create_app(_settings(db_url))) as client:
        health = client.get("/api/health").json()
    assert health["warm"] is False and health["planner_cache"]["status"] == "off"


def test_listing_filters_and_pages(db_url):
    with TestClient(create_app(_settings(db_url))) as client:
        for strategy in ["push", "push", "push_limited", "push", "push_limited"]:
            assert client.post("/api/runs", json={"strategy": strategy}).status_code == 202
        page = client.get("/api/runs", params={"limit": 2}).json()
        assert page["count"] == 5 and len(page["data"]) == 2 and page["links"]["next"]
        assert "config" not in page["data"][0]
        last = client.get("/api/runs", params={"limit": 2, "offset": 4}).json()
        assert len(last["data"]) == 1 and last["links"]["next"] is None
        seen = {r["id"] for r in page["data"]} | {r["id"] for r in last["data"]}
        assert len(seen) == 3
        limited = client.get("/api/runs", params={"strategy": "push_limited"}).json()
        assert limited["count"] == 2
        assert all(r["strategy"] == "push_limited" for r in limited["data"])
        assert client.get("/api/runs", params={"status": "queued"}).json()["count"] == 5
        run_id = page["data"][0]["id"]
        cancelled = client.post(f"/api/runs/{run_id}/cancel").json()
        assert cancelled["status"] == "cancelled"  # queued: cancelled at once
        assert client.get("/api/runs", params={"status": "cancelled"}).json()["count"] == 1
        assert client.get(f"/api/runs/{run_id}/result").status_code == 409


def test_a_fields_progress_counts_against_the_whole_runs_time_limit(db_url):
    with TestClient(create_app(_settings(db_url))) as client:
        body = {"strategy": "push", "time_limit_s": 15, "field": {"rows": [{}, {}, {}]}}
        field = client.post("/api/runs", json=body).json()
        drawn = client.post("/api/runs", json={**body, "field": {"count": 4}}).json()
        one = client.post("/api/runs", json={"strategy": "push", "time_limit_s": 15}).json()
        limits = [client.get(f"/api/runs/{r['id']}").json() for r in (field, drawn, one)]
    assert [r["progress"]["time_limit_s"] for r in limits] == [45.0, 60.0, 15.0]


def test_named_study_sweep(db_url):
    name = study_names()[0]
    with TestClient(create_app(_settings(db_url))) as client:
        r = client.post("/api/sweeps", json={"study": name})
        assert r.status_code == 202, r.text
        sweep = r.json()
        assert sweep["n_runs"] == len(study_configs(name))
        body = client.get(f"/api/sweeps/{sweep['id']}").json()
        assert body["kind"] == "study" and body["progress"]["counts"]["queued"] == sweep["n_runs"]
        first = client.get(f"/api/runs/{sweep['run_ids'][0]}").json()
        assert first["config"] == study_configs(name)[0].to_dict()
        cancel = client.post(f"/api/sweeps/{sweep['id']}/cancel").json()
        assert cancel["cancelled_queued"] == sweep["n_runs"]


def test_landscape(db_url):
    with TestClient(create_app(_settings(db_url))) as client:
        r = client.get("/api/landscape", params={"k1": 0.2, "k2": 0.3, "max_points": 500})
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["critical_stiffness"]["numeric_status"] in ("computing", "done")
        # The landscape crossing is computed once, in the background; wait for it.
        critical = wait_for(
            lambda: (
                (c := client.get("/api/landscape", params={"max_points": 1}).json())[
                    "critical_stiffness"
                ]["numeric_status"]
                != "computing"
                and c["critical_stiffness"]
            ),
            180,
            interval_s=0.5,
            what="the numeric critical stiffness",
        )
    assert critical["numeric_status"] == "done", critical
    assert 0 < critical["closed_form_n_m_per_rad"] < 1
    assert 0 < critical["numeric_n_m_per_rad"] < 1
    assert critical["pitch_cost_mj"] == pytest.approx(critical["roll_cost_mj"], rel=1e-2)
    points = body["points"]
    assert 0 < len(points["x_m"]) <= 500
    assert len(points["x_m"]) == len(points["alpha_deg"]) == len(points["energy_j"])
    assert body["k1"] == 0.2 and body["k2"] == 0.3
    assert body["energy_min_j"] <= min(points["energy_j"]) <= body["energy_max_j"]


def test_viewer_redirect_unavailable_when_disabled(db_url):
    with TestClient(create_app(_settings(db_url))) as client:
        r = client.get("/viewer", params={"run": "abc"}, follow_redirects=False)
        assert r.status_code == 503


def test_viewer_gets_live_frames_and_stored_runs(db_url):
    settings = _settings(
        db_url, workers=1, viewer_enabled=True, viewer_port=free_port(), heartbeat_s=0.25
    )
    app = create_app(settings)
    with TestClient(app) as client:
        viewer = app.state.services.viewer
        assert viewer is not None
        run_id = client.post(
            "/api/runs", json={"strategy": "push", "time_limit_s": 1.5, "pace": "realtime"}
        ).json()["id"]
        wait_for(
            lambda: client.get(f"/api/runs/{run_id}").json()["status"] == "succeeded",
            30,
            what="the realtime run",
        )
        time.sleep(0.3)  # the drain thread publishes the last frames
        track = viewer.hub.live(run_id)
        r = client.get("/viewer", params={"run": run_id}, follow_redirects=False)
        compared = client.get(
            "/viewer", params=[("run", run_id), ("run", "other")], follow_redirects=False
        )
        source = viewer.hub.source
        listed = source.list_runs(10)
        stored = source.load_result(run_id)
    assert track is not None and track.n >= 100  # 1.5 s at 100 Hz, streamed live
    assert r.status_code == 307 and r.headers["location"] == f"{viewer.url}?run={run_id}"
    assert compared.headers["location"] == f"{viewer.url}?run={run_id}&run=other"
    assert listed[0]["id"] == run_id and listed[0]["status"] == "succeeded"
    assert {"strategy", "created_at", "energy_mj", "outcome"} <= set(listed[0])
    assert stored is not None and stored["config"]["pace"] == "realtime"


def test_foreign_hosts_and_origins_are_refused_before_any_route(db_url) -> None:
    settings = _settings(db_url, cors_origins=["http://lab.example:3000"])
    with TestClient(create_app(settings)) as client:
        rebound = client.get("/api/runs", headers={"Host": "attacker.example"})
        assert rebound.status_code == 400 and rebound.json()["detail"][0]["field"] == "Host"
        cross = client.post(
            "/api/runs",
            content=b'{"strategy": "push"}',
            headers={"Origin": "http://attacker.example", "Content-Type": "text/plain"},
        )
        assert (
            cross.status_code == 403 and "attacker.example" in cross.json()["detail"][0]["message"]
        )
        assert client.get("/api/runs").json()["count"] == 0  # nothing was created
        own = client.post("/api/runs", json={}, headers={"Origin": "http://testserver"})
        listed = client.post("/api/runs", json={}, headers={"Origin": "http://lab.example:3000"})
        no_origin = client.post("/api/runs", json={})  # scripts send none
        assert own.status_code == listed.status_code == no_origin.status_code == 202
        preflight = client.options(
            "/api/runs",
            headers={
                "Origin": "http://lab.example:3000",
                "Access-Control-Request-Method": "POST",
                "Access-Control-Request-Headers": "content-type",
            },
        )
        assert preflight.headers["access-control-allow-origin"] == "http://lab.example:3000"
        assert client.get("/api/runs").json()["count"] == 3
    loopback_only = _settings(db_url, allowed_hosts=[])
    with TestClient(create_app(loopback_only), base_url="http://127.0.0.1:8000") as client:
        assert client.get("/api/version").status_code == 200
        assert client.get("/api/version", headers={"Host": "testserver"}).status_code == 400
        assert client.get("/api/version", headers={"Host": "[::1]:8000"}).status_code == 200


def test_a_method_a_route_does_not_take_is_the_routers_405(db_url) -> None:
    with TestClient(create_app(_settings(db_url))) as client:
        options = client.options("/api/runs")
        assert options.status_code == 405
        # Starlette's router names the first route on the path that matched (here POST)
        assert "POST" in options.headers["allow"] and "HEAD" not in options.headers["allow"]
        assert client.get("/").status_code == 200  # the page is still served at /
        assert client.get("/api/no-such-route").status_code == 404


def test_a_taken_viewer_port_is_refused_not_moved(db_url, caplog) -> None:
    """viser would move to the next free port, away from the configured one: the service says
    so and runs without its viewer (health: viewer null)."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        settings = _settings(db_url, viewer_enabled=True, viewer_port=port)
        with caplog.at_level(logging.ERROR), TestClient(create_app(settings)) as client:
            assert client.get("/api/health").json()["viewer"] is None
            assert client.get("/viewer").status_code == 503
    assert f"port {port} is taken" in caplog.text


def test_a_sweep_body_is_counted_before_it_is_parsed(db_url) -> None:
    """A body with more JSON objects than a sweep of the cap can hold is refused from a byte
    count; a full sweep at the cap still passes the count and is checked as before."""
    full = RunConfig(strategy="push").to_dict()
    with TestClient(create_app(_settings(db_url, max_sweep_runs=10))) as client:
        assert client.post("/api/sweeps", json={"configs": [full] * 10}).status_code == 202
        over = client.post("/api/sweeps", json={"configs": [full] * 11})
        assert over.status_code == 422 and "limit is 10" in over.json()["detail"][0]["message"]
        braces = client.post("/api/sweeps", json={"configs": [{}] * 5000, "name": "{" * 200})
        assert braces.status_code == 422 and braces.json()["detail"][0]["field"] == "configs"
        streamed = client.post(
            "/api/sweeps",
            content=(b"x" * 65536 for _ in range(20)),  # chunked, over the 1 MiB body limit
            headers={"content-type": "application/json"},
        )
        assert (
            streamed.status_code == 413 and "too large" in streamed.json()["detail"][0]["message"]
        )
        assert client.get("/api/sweeps").json()["count"] == 1


def test_the_openapi_document_states_this_servers_sweep_cap(db_url) -> None:
    with TestClient(create_app(_settings(db_url, max_sweep_runs=10))) as client:
        sweep = client.get("/openapi.json").json()["components"]["schemas"]["SweepCreate"]
        assert sweep["properties"]["configs"]["anyOf"][0]["maxItems"] == 10
        grid = sweep["properties"]["grid"]["anyOf"][0]["additionalProperties"]
        assert grid["maxItems"] == 10
