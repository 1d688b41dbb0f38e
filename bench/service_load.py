"""Service figures, side by side in one bounded run (it stops by itself):

1. submission latency of POST /api/runs at 50 requests/s for 20 s against a real server on
   127.0.0.1 (goal p99 < 50 ms): once with no local workers (the submission path alone) and once
   with two workers simulating what is submitted;
2. queue claim+complete rate with no-op jobs, in-process on a temporary SQLite file (goal >= 500/s);
3. simulation-job throughput with 1 vs 2 local worker processes (goal ratio >= 1.8 on 2 cores).

Usage: .venv/bin/python bench/service_load.py [--seconds 20] [--rate 50]
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import statistics
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests" / "app")]

from live_server import ServerProcess, free_port  # noqa: E402

from app.db import Database  # noqa: E402
from app.executors.local import LocalExecutor  # noqa: E402
from app.jobqueue import Completion, claim, complete, enqueue  # noqa: E402
from app.migrate import upgrade_to_head  # noqa: E402
from app.models import AttemptOutcome, Job, JobStatus  # noqa: E402
from sim.config import RunConfig  # noqa: E402

RUN = {"strategy": "push", "time_limit_s": 2}
CLIENTS = 8  # concurrent keep-alive connections
SIM_JOB = {"strategy": "force_feedback", "time_limit_s": 20}  # a whole run of the paper's strategy


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


def submission_latency(tmp: Path, *, workers: int, rate: float, seconds: float) -> str:
    server = ServerProcess(
        database_url=f"sqlite:///{tmp / f'latency-{workers}.db'}", port=free_port(), workers=workers
    )
    server.start()
    n = int(rate * seconds)
    latencies: list[float] = []
    errors = 0
    lock = threading.Lock()
    clients: queue.SimpleQueue[httpx.Client] = queue.SimpleQueue()
    for _ in range(CLIENTS):  # connected before the clock starts
        client = httpx.Client(base_url=server.url, timeout=10)
        client.get("/api/health")
        clients.put(client)

    def send(i: int, at: float) -> None:
        nonlocal errors
        time.sleep(max(0.0, at - time.perf_counter()))
        client = clients.get()
        start = time.perf_counter()
        try:
            ok = client.post("/api/runs", json={**RUN, "seed": i}).status_code == 202
        except httpx.HTTPError:
            ok = False
        elapsed = time.perf_counter() - start
        clients.put(client)
        with lock:
            latencies.append(elapsed)
            errors += not ok

    try:
        t0 = time.perf_counter() + 0.2
        with ThreadPoolExecutor(max_workers=CLIENTS) as pool:  # open loop: a fixed schedule
            for i in range(n):
                pool.submit(send, i, t0 + i / rate)
        wall = time.perf_counter() - t0
    finally:
        while not clients.empty():
            clients.get().close()
        server.stop()
    ms = [x * 1e3 for x in latencies]
    return (
        f"  workers={workers}: {n} POSTs in {wall:.1f} s ({n / wall:.1f}/s), errors {errors}; "
        f"p50 {percentile(ms, 50):.1f} ms  p99 {percentile(ms, 99):.1f} ms  "
        f"max {max(ms):.1f} ms  mean {statistics.fmean(ms):.1f} ms"
    )


def health_under_oversized_sweeps(tmp: Path, *, bodies: int = 3) -> str:
    """``bodies`` sweeps of 100,000 configs (400 kB each) posted at once while one client asks
    /api/health in a loop: the sweeps' 422 times and health's latency meanwhile."""
    server = ServerProcess(
        database_url=f"sqlite:///{tmp / 'oversized.db'}", port=free_port(), workers=0
    )
    server.start()
    body = json.dumps({"configs": [{}] * 100_000}).encode()
    refused: list[tuple[int, float]] = []

    def submit() -> None:
        with httpx.Client(base_url=server.url, timeout=60) as client:
            start = time.perf_counter()
            r = client.post(
                "/api/sweeps", content=body, headers={"content-type": "application/json"}
            )
            refused.append((r.status_code, time.perf_counter() - start))

    health: list[float] = []
    try:
        with httpx.Client(base_url=server.url, timeout=10) as client:
            client.get("/api/health")
            threads = [threading.Thread(target=submit) for _ in range(bodies)]
            for t in threads:
                t.start()
            while any(t.is_alive() for t in threads):
                start = time.perf_counter()
                client.get("/api/health")
                health.append(1e3 * (time.perf_counter() - start))
            for t in threads:
                t.join()
    finally:
        server.stop()
    statuses = sorted({status for status, _ in refused})
    return (
        f"  {bodies} x 100,000 configs: status {statuses}, answered in "
        f"{max(s for _, s in refused) * 1e3:.0f} ms at most; health meanwhile ({len(health)} "
        f"requests): p50 {percentile(health, 50):.1f} ms  max {max(health):.1f} ms"
    )


def queue_rate(tmp: Path, *, jobs: int = 3000) -> str:
    url = f"sqlite:///{tmp / 'queue.db'}"
    upgrade_to_head(url)
    api = Database.connect(url)
    worker = Database.connect(url, synchronous="NORMAL")  # as the worker processes do
    config = RunConfig().to_dict()
    with api.transaction() as s:
        enqueue(s, [config] * jobs, max_attempts=3)
    done = Completion(
        status=JobStatus.succeeded,
        outcome=AttemptOutcome.succeeded,
        summary={"outcome": "traversed", "energy_mj": 1.0},
        result_gzip=b"\x1f\x8b" + b"0" * 2000,
        result_size=20000,
    )
    start = time.perf_counter()
    count = 0
    while True:
        with worker.transaction() as s:
            c = claim(s, worker="bench", lease_s=30)
        if c is None:
            break
        with worker.transaction() as s:
            complete(s, c, done)
        count += 1
    elapsed = time.perf_counter() - start
    with api.read() as s:
        assert s.query(Job).filter(Job.status == JobStatus.succeeded).count() == jobs
    api.dispose()
    worker.dispose()
    return (
        f"  {count} no-op jobs claimed+completed (2 transactions each) in {elapsed:.2f} s: "
        f"{count / elapsed:.0f} jobs/s"
    )


def throughput(tmp: Path, *, workers: int, jobs: int) -> float:
    url = f"sqlite:///{tmp / f'throughput-{workers}.db'}"
    upgrade_to_head(url)
    db = Database.connect(url)
    executor = LocalExecutor(
        db, url, workers=workers, lease_s=30, heartbeat_s=2, poll_s=0.05, frame_sink=None, nice=0
    )
    executor.start()

    def finished() -> int:
        with db.read() as s:
            return s.query(Job).filter(Job.status == JobStatus.succeeded).count()

    def submit(n: int, offset: int) -> None:
        configs = [RunConfig.from_dict({**SIM_JOB, "seed": offset + i}).to_dict() for i in range(n)]
        with db.transaction() as s:
            enqueue(s, configs, max_attempts=3)
        executor.notify()

    try:
        submit(workers, 10_000)  # warm up: every worker spawned, imported and idle
        while finished() < workers:
            time.sleep(0.05)
        start = time.perf_counter()
        submit(jobs, 0)
        while finished() < workers + jobs:
            time.sleep(0.02)
        return jobs / (time.perf_counter() - start)
    finally:
        executor.stop()
        db.dispose()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rate", type=float, default=50.0)
    parser.add_argument("--sim-jobs", type=int, default=12)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="beamsense-bench-") as name:
        tmp = Path(name)
        print(f"load average before: {load()} (other sessions may share these cores)")
        print(
            f"1. submission latency, POST /api/runs at {args.rate:.0f}/s for {args.seconds:.0f} s"
        )
        print(submission_latency(tmp, workers=0, rate=args.rate, seconds=args.seconds))
        print(submission_latency(tmp, workers=2, rate=args.rate, seconds=args.seconds))
        print("   goal: p99 < 50 ms")
        print("1b. oversized sweeps refused before validation")
        print(health_under_oversized_sweeps(tmp))
        print("   goal: health < 50 ms meanwhile")
        print("2. queue claim+complete rate (SQLite WAL, worker connection synchronous=NORMAL)")
        print(queue_rate(tmp))
        print("   goal: >= 500 jobs/s")
        print(f"3. simulation throughput, {args.sim_jobs} runs of {SIM_JOB} (workers not niced)")
        one = throughput(tmp, workers=1, jobs=args.sim_jobs)
        two = throughput(tmp, workers=2, jobs=args.sim_jobs)
        print(f"  1 worker : {one:.2f} jobs/s")
        print(f"  2 workers: {two:.2f} jobs/s")
        print(f"  ratio    : {two / one:.2f}  (goal >= 1.8)")
        print(f"load average after : {load()}")


if __name__ == "__main__":
    main()
