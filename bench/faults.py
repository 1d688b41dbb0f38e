"""The fault campaign: a sweep through the real service while its processes are stopped and
killed at random points, then what became of every job. Bounded (it stops by itself), loopback
only. Two phases per backend:

- graceful: SIGTERM and SIGINT to the whole process group and SIGTERM to the main process, each
  followed by a restart. Goal: 0 lost, 0 run twice, 0 attempts wasted (a handed-back job's
  attempt does not count).
- hard: SIGKILL to one worker, and SIGKILL to the whole group followed by a restart. Goal: 0 lost,
  0 run twice with a result; the leases that expired cost attempts, which it reports.

Backends: SQLite (one API process) and PostgreSQL (two API processes on one database, a throwaway
server as in the tests; faults hit either). Figures per phase: faults injected, jobs submitted,
lost (never ended), capped (failed at the attempt cap, as every
attempt lost its worker), run twice (more than one succeeded attempt), attempts wasted
(counted beyond the first), stale attempts (finished after losing their lease, discarded),
recovery time (restart to healthy, mean and max), and the database's integrity check.

Usage: .venv/bin/python bench/faults.py [--runs 40] [--faults 6] [--backend both] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
from sqlalchemy import create_engine, text

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO)]

from tests.live_service import LiveService, free_port, wait_for  # noqa: E402
from tests.postgres_server import PostgresServer  # noqa: E402

JOB = {"strategy": "push", "time_limit_s": 1.5, "pace": "realtime"}  # 1.5 s of wall time each
GRACEFUL = ("SIGTERM group", "SIGINT group", "SIGTERM main")
HARD = ("SIGKILL worker", "SIGKILL group")
QUEUE = {"lease_s": 2, "heartbeat_s": 0.25}


@dataclass
class Phase:
    backend: str
    kind: str
    faults: list[str] = field(default_factory=list)
    recoveries_s: list[float] = field(default_factory=list)
    figures: dict[str, object] = field(default_factory=dict)


class Fleet:
    """The API processes of one phase, each its own process group, restartable."""

    def __init__(self, url: str, n: int, tmp: Path):
        self.url, self.tmp = url, tmp
        self.ports = [free_port() for _ in range(n)]
        self.generation = 0  # numbers each start's log
        self.services = [self._make(i) for i in range(n)]

    def _make(self, i: int) -> LiveService:
        self.generation += 1
        log = self.tmp / f"api{i}-{self.generation}.log"
        return LiveService(
            database_url=self.url,
            port=self.ports[i],
            log_path=log,
            workers=2,
            new_session=True,
            **QUEUE,
        )

    def start(self) -> None:
        for s in self.services:
            s.start()

    def restart(self, i: int) -> float:
        t0 = time.monotonic()
        self.services[i] = self._make(i)
        self.services[i].start()
        return time.monotonic() - t0

    def stop(self) -> None:
        for s in self.services:
            s.stop()


def inject(fleet: Fleet, fault: str, rng: random.Random) -> float | None:
    """Apply ``fault`` to a random API process; the recovery time if it had to restart."""
    i = rng.randrange(len(fleet.services))
    service = fleet.services[i]
    assert service.proc is not None
    if fault == "SIGKILL worker":
        workers = httpx.get(f"{service.url}/api/health", timeout=5).json()["executor"]["workers"]
        os.kill(rng.choice(workers)["pid"], signal.SIGKILL)  # its supervisor restarts it
        return None
    sig = {"SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT, "SIGKILL": signal.SIGKILL}[
        fault.split()[0]
    ]
    if fault.endswith("group"):
        os.killpg(service.proc.pid, sig)
    else:
        service.proc.send_signal(sig)
    service.proc.wait(60)
    if sig == signal.SIGKILL:  # the group is gone, but make sure no worker lingers
        time.sleep(0.2)
    return fleet.restart(i)


def run_phase(backend: str, kind: str, url: str, n_api: int, args, tmp: Path) -> Phase:
    rng = random.Random(f"{args.seed}-{backend}-{kind}")
    phase = Phase(backend, kind)
    fleet = Fleet(url, n_api, tmp)
    fleet.start()
    deadline = time.monotonic() + args.timeout_s
    try:
        api = fleet.services[0].url
        sweep = httpx.post(f"{api}/api/sweeps", json={"configs": [JOB] * args.runs}, timeout=30)
        sweep.raise_for_status()
        sweep_id = sweep.json()["id"]
        faults = GRACEFUL if kind == "graceful" else HARD
        for _ in range(args.faults):
            time.sleep(rng.uniform(1.0, 3.0))  # lands mid-run: each run takes 1.5 s
            fault = rng.choice(faults)
            phase.faults.append(fault)
            recovered = inject(fleet, fault, rng)
            if recovered is not None:
                phase.recoveries_s.append(recovered)

        def finished() -> bool:
            url0 = fleet.services[0].url
            p = httpx.get(f"{url0}/api/sweeps/{sweep_id}", timeout=10).json()["progress"]
            return p["done"] >= p["total"]

        wait_for(finished, max(10.0, deadline - time.monotonic()), what="the sweep to end")
    finally:
        fleet.stop()
    phase.figures = tally(url, args.runs)
    return phase


def tally(url: str, submitted: int) -> dict[str, object]:
    engine = create_engine(url)
    with engine.connect() as conn:
        q = lambda sql: conn.execute(text(sql)).all()  # noqa: E731
        jobs = q("SELECT id, status, attempts, error FROM jobs")
        succeeded = q(
            "SELECT job_id, count(*) FROM attempts WHERE outcome = 'succeeded' GROUP BY job_id"
        )
        stale = q("SELECT count(*) FROM attempts WHERE outcome = 'stale'")[0][0]
        released = q("SELECT count(*) FROM attempts WHERE outcome = 'released'")[0][0]
        missing = q(
            "SELECT count(*) FROM jobs WHERE status = 'succeeded' AND id NOT IN "
            "(SELECT job_id FROM results)"
        )[0][0]
        if engine.dialect.name == "sqlite":
            integrity = q("PRAGMA integrity_check")[0][0]
        else:
            integrity = "ok" if not q("SELECT 1 FROM jobs WHERE status = 'running'") else "running"
    engine.dispose()
    integrity = integrity if not missing else f"{missing} succeeded without a result"
    return {
        "submitted": submitted,
        # lost: accepted, then never ended (or gone); capped: failed at the attempt cap, each
        # attempt having lost its worker, which the job records (docs/queue.md)
        "lost": submitted - len(jobs) + sum(1 for j in jobs if j[1] in ("queued", "running")),
        "capped": sum(1 for j in jobs if j[1] == "failed" and (j[3] or "").startswith("gave up")),
        "twice": sum(1 for _, n in succeeded if n > 1),
        "wasted": sum(j[2] - 1 for j in jobs if j[2] > 1),
        "stale": stale,
        "released": released,
        "integrity": integrity,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--faults", type=int, default=6)
    parser.add_argument("--backend", choices=("sqlite", "postgres", "both"), default="both")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout-s", type=float, default=300.0)
    args = parser.parse_args()
    phases: list[Phase] = []
    with tempfile.TemporaryDirectory(prefix="beamsense-faults-") as d:
        tmp = Path(d)
        if args.backend in ("sqlite", "both"):
            for kind in ("graceful", "hard"):
                url = f"sqlite:///{tmp / f'{kind}.db'}"
                phases.append(run_phase("sqlite", kind, url, 1, args, tmp))
        if args.backend in ("postgres", "both"):
            pg = PostgresServer()
            pg.start()
            try:
                for kind in ("graceful", "hard"):
                    phases.append(run_phase("postgres x2", kind, pg.new_database(), 2, args, tmp))
            finally:
                pg.stop()
    print(
        f"\nfault campaign: {args.runs} runs of {JOB} per phase, {args.faults} faults, seed {args.seed}"
    )
    cols = (
        "backend      phase     faults submitted lost capped twice wasted stale released "
        "recovery(mean/max s) integrity"
    )
    print(cols)
    for p in phases:
        f = p.figures
        rec = p.recoveries_s
        recovery = f"{sum(rec) / len(rec):.1f}/{max(rec):.1f}" if rec else "-"
        print(
            f"{p.backend:12s} {p.kind:9s} {len(p.faults):6d} {f['submitted']:9d} {f['lost']:4d} "
            f"{f['capped']:6d} "
            f"{f['twice']:5d} {f['wasted']:6d} {f['stale']:5d} {f['released']:8d} "
            f"{recovery:>20s} {f['integrity']}"
        )
        print(f"{'':22s}faults: {', '.join(p.faults)}")


if __name__ == "__main__":
    main()
