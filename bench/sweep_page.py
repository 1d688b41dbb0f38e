"""What one poll of a large sweep costs the service: ``GET /api/sweeps/{id}`` (its table of every
run), its CSV, its progress alone (what the page and the Python client poll while it runs), and the
listing's summary, through a real service (``python -m app.serve``, no workers) on a real SQLite file.

The sweeps are a grid over three parameters with every run finished: each run's summary is the
summary of one real push run, written into its row as a worker would. Prints wall ms per GET
(median of 7) and the server's CPU ms per GET, for each size ("listing" is the listing's first
page of one, the newest sweep). To compare trees, copy this script into the other tree's
``bench/`` and run it there (it measures the tree it sits in; it calls only APIs older than
itself, and says so where a tree lacks ``/progress``).

Usage: .venv/bin/python bench/sweep_page.py [--runs 100 1000 5000]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx
from sqlalchemy import update

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests" / "app")]

from live_server import ServerProcess, free_port  # noqa: E402

from app.db import Database  # noqa: E402
from app.migrate import upgrade_to_head  # noqa: E402
from app.models import Job, JobStatus  # noqa: E402
from app.repository import sweeps as sweeps_repo  # noqa: E402
from app.schemas.sweeps import SweepCreate  # noqa: E402
from app.sweep_spec import expand  # noqa: E402
from sim.config import RunConfig  # noqa: E402
from sim.run import simulate  # noqa: E402


def fill(url: str, sizes: list[int]) -> dict[int, str]:
    """A finished sweep of each size; its id by size."""
    summary = json.dumps(simulate(RunConfig(strategy="push")).summary())
    db = Database.connect(url)
    out = {}
    for n in sizes:
        side = round(n ** (1 / 3))
        rest = n // (side * side)
        spec = {
            "base": {"strategy": "push"},
            "grid": {
                "beams.k1": [0.01 + 0.001 * i for i in range(side)],
                "beams.k2": [0.01 + 0.001 * i for i in range(side)],
                "seed": list(range(rest)),
            },
        }
        expanded = expand(SweepCreate.model_validate(spec), max_runs=10**6)
        with db.transaction() as s:
            sweep, _ = sweeps_repo.create(
                s, name=f"{n}", kind="grid", spec=spec, expanded=expanded, max_attempts=1
            )
            s.execute(
                update(Job)
                .where(Job.sweep_id == sweep.id)
                .values(status=JobStatus.succeeded, summary_json=summary, finished_at=time.time())
            )
            out[len(expanded.configs)] = sweep.id
    db.dispose()
    return out


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def timed(client: httpx.Client, pid: int, url: str, **kwargs: object) -> tuple[float, float, int]:
    """Median wall ms, the server's CPU ms per GET, and the body's bytes, over 7 GETs."""
    client.get(url, **kwargs).raise_for_status()  # type: ignore[arg-type]
    walls = []
    c0 = cpu_s(pid)
    for _ in range(7):
        t0 = time.perf_counter()
        r = client.get(url, **kwargs)  # type: ignore[arg-type]
        r.raise_for_status()
        walls.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(walls), 1e3 * (cpu_s(pid) - c0) / 7, len(r.content)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, nargs="+", default=[100, 1000, 5000])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="beamsense-bench-") as folder:
        url = f"sqlite:///{Path(folder) / 'sweeps.db'}"
        upgrade_to_head(url)
        ids = fill(url, args.runs)
        server = ServerProcess(database_url=url, port=free_port(), workers=0)
        server.start()
        try:
            pid = server.proc.pid
            print(f"one GET of a finished sweep's page, tree {REPO}, load {os.getloadavg()[0]:.2f}")
            print(f"{'runs':>6} {'what':<18} {'wall ms':>8} {'server CPU ms':>14} {'kB':>8}")
            with server.client() as client:
                for n, sweep_id in ids.items():
                    for what, path, params in (
                        ("page (JSON)", f"/api/sweeps/{sweep_id}", {}),
                        ("table (CSV)", f"/api/sweeps/{sweep_id}", {"format": "csv"}),
                        ("progress", f"/api/sweeps/{sweep_id}/progress", {}),
                        ("listing", "/api/sweeps", {"limit": 1}),
                    ):
                        if client.get(path, params=params).status_code == 404:
                            print(f"{n:6d} {what:<18} {'(none in this tree)':>24}")
                            continue
                        wall, cpu, size = timed(client, pid, path, params=params)
                        print(f"{n:6d} {what:<18} {wall:8.1f} {cpu:14.1f} {size / 1e3:8.1f}")
        finally:
            server.stop()


if __name__ == "__main__":
    main()
