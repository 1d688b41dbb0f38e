"""The service against `beamsense reproduce`, side by side in one bounded run:

1. cold start: a real service (``python -m app.serve``, 2 local workers) on an empty planner cache.
   From the moment it answers, the seconds until ``GET /api/health`` says ``warm`` (goal: under
   10 s), then the seconds from submitting a force-feedback run (the paper's eq 7 tracker) to its
   result (goal: under 5 s once warm); and the same for a force-feedback run submitted at once on
   another empty cache, before the warm-up ends;
2. throughput: a sweep of ``--runs`` push runs (stiff beams, seeds 0..n-1) through the service with
   2 local workers, against the same configs through the reproduction's process pool with 2
   workers (``sim.reproduce.running.run_studies``): runs/s of each and their ratio (goal >= 0.9).

The service's workers run at niceness 0 here (``BEAMSENSE_WORKER_NICE=0``), as the reproduction's
do: on a machine shared with other work, niced workers would measure the others' load instead.

Usage: .venv/bin/python bench/service_sweep.py [--runs 100]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests" / "app")]

from live_server import ServerProcess, free_port, wait_for  # noqa: E402

from planner.cache import CACHE_ENV  # noqa: E402
from sim.config import BeamsConfig, RunConfig  # noqa: E402
from sim.reproduce.running import run_studies  # noqa: E402
from sim.studies import Study, StudyRun  # noqa: E402

FF_EQ7 = {"strategy": "force_feedback", "control": {"tracker": "eq7"}}


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def serve(tmp: Path, name: str, cache: Path, **settings: object) -> ServerProcess:
    server = ServerProcess(
        database_url=f"sqlite:///{tmp / f'{name}.db'}",
        port=free_port(),
        workers=2,
        worker_nice=0,
        **settings,
    )
    server.env["BEAMSENSE_CACHE_DIR"] = str(cache)
    return server


def run_to_result(client: httpx.Client, body: dict, timeout_s: float = 300) -> tuple[float, str]:
    """(seconds from POST to a finished job, its status)."""
    t0 = time.perf_counter()
    run_id = client.post("/api/runs", json=body).json()["id"]
    run = wait_for(
        lambda: (
            (r := client.get(f"/api/runs/{run_id}").json())["status"]
            in ("succeeded", "failed", "cancelled")
            and r
        ),
        timeout_s,
        interval_s=0.05,
    )
    return time.perf_counter() - t0, run["status"]


def cold_start(tmp: Path) -> None:
    server = serve(tmp, "cold", tmp / "cache-cold")
    server.start()
    t_up = time.perf_counter()
    with server.client() as client:
        if "warm" in client.get("/api/health").json():
            health = wait_for(
                lambda: (h := client.get("/api/health").json())["warm"] and h, 300, interval_s=0.05
            )
            warm_s = time.perf_counter() - t_up
            eq7_s, eq7 = run_to_result(client, FF_EQ7)
        else:  # a service without the start-up warm-up
            health = None
    server.stop()
    print(f"cold start (empty planner cache), load {load()}:")
    if health is None:
        print("  this service does not warm its cache at start-up (no 'warm' in /api/health)")
    else:
        print(f"  service answering -> health says warm: {warm_s:6.1f} s (goal < 10 s)")
        print(f"    warm-up child's own time: {health['planner_cache']['wall_s']:.1f} s")
        print(
            f"  then an eq 7 force-feedback run, POST -> result: {eq7_s:6.1f} s ({eq7}; goal < 5 s)"
        )

    server = serve(tmp, "cold-at-once", tmp / "cache-at-once")
    server.start()
    t_up = time.perf_counter()
    with server.client() as client:
        at_once_s, status = run_to_result(client, FF_EQ7)
        warm = client.get("/api/health").json().get("warm")
    server.stop()
    print(
        f"  an eq 7 force-feedback run submitted as soon as it answers (another empty cache):"
        f" {at_once_s:.1f} s to its result ({status}; warm afterwards: {warm})"
    )


def timed_get(client: httpx.Client, url: str, **kwargs: object) -> float:
    """Median wall seconds of five GETs of ``url``."""
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        client.get(url, **kwargs).raise_for_status()  # type: ignore[arg-type]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def throughput(tmp: Path, runs: int, cache: Path) -> None:
    configs = [
        RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.2), seed=i) for i in range(runs)
    ]
    server = serve(tmp, "sweep", cache)
    server.start()
    with server.client() as client:
        wait_for(lambda: client.get("/api/health").json().get("warm", True), 300)
        t0 = time.perf_counter()
        sweep = client.post("/api/sweeps", json={"configs": [c.to_dict() for c in configs]})
        sweep_id = sweep.json()["id"]
        # Polled through the listing's summary (counts only): the sweep's own page builds its
        # table of every run on each request, which at 20 polls a second takes CPU from the
        # workers and so slows what it measures.
        done = wait_for(
            lambda: (
                (s := client.get("/api/sweeps", params={"limit": 1}).json()["data"][0])["id"]
                == sweep_id
                and s["progress"]["done"] == runs
                and s
            ),
            600,
            interval_s=0.05,
        )
        service_s = time.perf_counter() - t0
        table_s = timed_get(client, f"/api/sweeps/{sweep_id}")
        listing_s = timed_get(client, "/api/sweeps", params={"limit": 1})
    server.stop()
    study = Study(
        name="bench",
        title="push runs",
        paper_ref="",
        runs=tuple(StudyRun({"seed": i}, c) for i, c in enumerate(configs)),
    )
    t0 = time.perf_counter()
    records = run_studies([study], workers=2)["bench"]
    pool_s = time.perf_counter() - t0
    ok = sum(r.outcome != "failed" for r in records)
    counts = done["progress"]["counts"]
    print(f"throughput, {runs} push runs, 2 workers each, load {load()}:")
    print(f"  service sweep (POST -> all done): {service_s:6.2f} s, {runs / service_s:5.2f} runs/s")
    print(f"    statuses: {counts}")
    print(f"  reproduce's pool (run_studies):   {pool_s:6.2f} s, {runs / pool_s:5.2f} runs/s")
    print(f"    {ok} of {runs} not failed")
    print(f"  service / reproduce: {pool_s / service_s:.2f}x (goal >= 0.9x)")
    print(
        f"  one poll: the sweep's page {1e3 * table_s:.1f} ms, the listing's summary "
        f"{1e3 * listing_s:.1f} ms (wall, median of 5)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--skip-cold", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="beamsense-bench-") as folder:
        tmp = Path(folder)
        if not args.skip_cold:
            cold_start(tmp)
        cache = tmp / "cache-cold" if not args.skip_cold else Path(os.environ.get(CACHE_ENV, tmp))
        throughput(tmp, args.runs, cache)


if __name__ == "__main__":
    main()
