"""The Python client (beamsense.Client) and the API's data-out routes against a real server with
two real workers: submit, wait, download and export; the sweep list; conditional GETs; the
result's schema in the OpenAPI document; the token."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
import zipfile

import httpx
import mujoco
import numpy as np
import pytest
from live_server import REPO, ServerProcess, free_port

from app.schemas.results import ResultFile
from beamsense import ApiError, Client, ConfigError, RunConfig, RunResult
from sim.loop import traversal_fraction
from sim.result import series_unit

SHORT = RunConfig(strategy="push", time_limit_s=3.0)


@pytest.fixture(scope="module")
def client(server):
    with Client(server.url) as c:
        yield c


@pytest.fixture(scope="module")
def finished(client) -> tuple[str, RunResult, str]:
    """One run through the client: its id, typed result and the progress bar it drew."""
    bar = io.StringIO()
    run_id = client.submit(SHORT, beams={"k1": 0.1})
    run = client.wait(run_id, timeout_s=120, progress=bar, poll_s=0.2)
    assert run.status == "succeeded", run.error
    return run_id, client.result(run_id), bar.getvalue()


def test_the_client_submits_waits_and_fetches_a_typed_result(finished, server) -> None:
    run_id, result, bar = finished
    assert isinstance(result, RunResult)
    assert result.run_id == run_id and result.created_at is not None
    assert result.config["beams"]["k1"] == 0.1 and result.config["beams"]["k2"] == 0.2
    assert result.outcome == "stuck" and result.series["t_s"][-1] == pytest.approx(3.0, abs=0.02)
    assert "100%" in bar and bar.startswith(f"run {run_id[:8]} [")
    created = httpx.get(f"{server.url}/api/runs/{run_id}").json()["created_at"]
    assert result.created_at.replace("+00:00", "Z")[:19] == created.replace("+00:00", "Z")[:19]
    assert result.versions["source"] and result.versions["scipy"]


def test_csv_and_npz_downloads_are_the_json_series(finished, client, tmp_path) -> None:
    run_id, result, _ = finished
    columns = result.columns()
    rows = list(csv.reader(io.StringIO(client.export(run_id, tmp_path / "s.csv").read_text())))
    assert rows[0] == list(columns)
    table = np.array([[float(v) if v else np.nan for v in r] for r in rows[1:]])
    for j, values in enumerate(columns.values()):
        np.testing.assert_allclose(table[:, j], values, rtol=1e-8, atol=1e-12)
    npz = np.load(client.export(run_id, tmp_path / "s.npz", format="npz"))
    meta = json.loads(str(npz["meta"]))
    assert meta["run_id"] == run_id
    for name, values in result.series.items():
        np.testing.assert_array_equal(npz[name], values)
        assert meta["units"][name] == series_unit(name)


def test_the_mjcf_download_loads_in_mujoco_and_replays_the_run(finished, client, tmp_path) -> None:
    run_id, result, _ = finished
    bundle = zipfile.ZipFile(client.export(run_id, tmp_path / "m.zip", format="mjcf"))
    model = mujoco.MjModel.from_xml_string(bundle.read("model.xml").decode())
    data = mujoco.MjData(model)
    qpos = np.load(io.BytesIO(bundle.read("trajectory.npz")))["qpos"]
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "body")
    s = result.series
    for i in range(0, len(qpos), 10):
        data.qpos[:] = qpos[i]
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(
            data.geom_xpos[body], (s["x_m"][i], s["y_m"][i], s["z_m"][i]), atol=1e-9
        )


def test_a_repeated_conditional_get_is_304(finished, server) -> None:
    run_id = finished[0]
    with server.client() as http:
        for path in ("result", "series.csv", "series.npz", "mjcf.zip"):
            first = http.get(f"/api/runs/{run_id}/{path}")
            assert first.status_code == 200 and "immutable" in first.headers["cache-control"]
            etag = first.headers["etag"]
            again = http.get(f"/api/runs/{run_id}/{path}", headers={"If-None-Match": etag})
            assert again.status_code == 304 and again.content == b""
            assert again.headers["etag"] == etag
            other = http.get(f"/api/runs/{run_id}/{path}", headers={"If-None-Match": 'W/"x"'})
            assert other.status_code == 200
        gz = http.get(f"/api/runs/{run_id}/result", headers={"Accept-Encoding": "gzip"})
        plain = http.get(f"/api/runs/{run_id}/result", headers={"Accept-Encoding": "identity"})
        assert gz.headers["etag"] == plain.headers["etag"] and gz.json() == plain.json()


def test_the_result_file_matches_its_openapi_schema(finished, server) -> None:
    run_id = finished[0]
    with server.client() as http:
        doc = http.get("/openapi.json").json()
        result = http.get(f"/api/runs/{run_id}/result").json()
    content = doc["paths"]["/api/runs/{run_id}/result"]["get"]["responses"]["200"]["content"]
    assert content["application/json"]["schema"] == {"$ref": "#/components/schemas/ResultFile"}
    series = doc["components"]["schemas"]["Series"]
    assert set(series["required"]) == set(result["series"])
    ResultFile.model_validate(result)  # raises on any field the schema does not describe
    # a server without a token declares no credentials (its writes take none)
    assert "securitySchemes" not in doc["components"]
    assert "security" not in doc["paths"]["/api/runs"]["post"]


def test_sweeps_are_listed_newest_first_and_paged(client) -> None:
    ids = [
        client.submit_sweep(configs=[SHORT.replace(time_limit_s=1.0)], name=f"list {i}")
        for i in range(3)
    ]
    first = client.sweeps(limit=2)
    assert first["count"] >= 3 and [s["id"] for s in first["data"]] == ids[::-1][:2]
    assert first["links"]["prev"] is None and first["links"]["next"].startswith("/api/sweeps?")
    second = client.http.get(first["links"]["next"]).json()
    assert second["data"][0]["id"] == ids[0] and second["links"]["prev"].startswith("/api/")
    done = client.wait_sweep(ids[0], timeout_s=120, progress=False, poll_s=0.2)
    assert done["progress"]["done"] == 1 and done["table"][0]["outcome"] == "stuck"
    assert done["progress"]["eta_s"] is None  # every run has ended
    listed = {s["id"]: s for s in client.sweeps(limit=50)["data"]}
    assert listed[ids[0]]["progress"]["counts"]["succeeded"] == 1
    assert listed[ids[0]]["name"] == "list 0" and "table" not in listed[ids[0]]
    progress = client.sweep_progress(ids[0])
    assert progress == listed[ids[0]] and progress["links"]["progress"] == (
        f"/api/sweeps/{ids[0]}/progress"
    )
    with pytest.raises(ApiError) as missing:
        client.sweep_progress("no-such-sweep")
    assert missing.value.status == 404


def test_progress_is_measured_along_the_traversal(client) -> None:
    run_id = client.submit(strategy="push", pace="realtime", time_limit_s=4.0)
    seen = []
    while (run := client.get(run_id)).status != "succeeded":
        assert run.status in ("queued", "running"), run.error
        if run.status == "running":
            seen.append((run.data["progress"]["sim_time_s"], run.fraction))
    running = [f for _, f in seen if f > 0]
    assert running and all(0 < f < 1 for f in running)
    assert [f for _, f in seen] == sorted(f for _, f in seen)  # never goes back
    assert client.get(run_id).fraction == 1.0
    # each reading is where the body was at that time, from its start (0) to past the beams (1)
    series = client.result(run_id).series
    for t, f in seen:
        x = np.interp(t, series["t_s"], series["x_m"])
        assert f == pytest.approx(traversal_fraction(x), abs=1e-3)
    assert len({f for _, f in seen}) > 3


def test_errors_carry_the_apis_message(client) -> None:
    with pytest.raises(ApiError) as missing:
        client.result("nosuchrun")
    assert missing.value.status == 404 and "no run with id 'nosuchrun'" in missing.value.message
    with pytest.raises(ApiError) as bad:  # the server's own check, past the client's
        client._json("POST", "/api/runs", json={"beams": {"k1": 9}})
    assert bad.value.status == 422 and bad.value.message.startswith("beams.k1: ")
    with pytest.raises(ConfigError, match="beams.k1"):  # refused before any request
        client.submit(beams={"k1": 9})


def test_the_token_is_sent_as_a_bearer(tmp_path) -> None:
    server = ServerProcess(
        database_url=f"sqlite:///{tmp_path / 'token.db'}",
        port=free_port(),
        workers=0,
        api_token="s3cret-token-of-16+",
    )
    server.start()
    try:
        doc = httpx.get(f"{server.url}/openapi.json").json()
        assert doc["components"]["securitySchemes"]["HTTPBearer"]["scheme"] == "bearer"
        assert doc["paths"]["/api/runs"]["post"]["security"] == [{"HTTPBearer": []}]
        assert "security" not in doc["paths"]["/api/runs"]["get"]  # reads stay open
        with Client(server.url) as anonymous, pytest.raises(ApiError) as refused:
            anonymous.submit(SHORT)
        assert refused.value.status == 401 and "Bearer" in refused.value.message
        with Client(server.url, token="s3cret-token-of-16+") as trusted:
            run_id = trusted.submit(SHORT)
            assert trusted.get(run_id).status == "queued"
            assert trusted.cancel(run_id).status == "cancelled"
            with Client(server.url) as anonymous, pytest.raises(ApiError) as no_delete:
                anonymous.delete(run_id)
            assert no_delete.value.status == 401
            trusted.delete(run_id)
            with pytest.raises(ApiError, match="404"):
                trusted.get(run_id)
    finally:
        server.stop()


def test_the_docs_example_runs_and_plots(server, tmp_path) -> None:
    """docs/examples/notebook.py as a user runs it, against this module's server."""
    example = REPO / "docs" / "examples" / "notebook.py"
    proc = subprocess.run(
        [sys.executable, str(example), "--out", str(tmp_path), "--server", server.url],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    png = tmp_path / "energy.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert "served push: " in proc.stdout
    assert (tmp_path / "served.npz").stat().st_size > 0
    assert zipfile.is_zipfile(tmp_path / "served-mjcf.zip")
