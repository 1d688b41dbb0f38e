"""The reproduction's wall time, study by study, beside the floor its physics alone sets.

Each study runs through ``sim.reproduce.running.run_studies`` on ``--workers`` processes (the
planner cache as it is: warm once any run has used it), and the whole selection then through
``sim.reproduce.reproduce`` (runs, analysis, plots, report) into a temporary directory. Per study
it prints: runs, wall s, the runs' own wall seconds summed, their simulated seconds, and the
physics floor: those simulated seconds at bare ``mj_step``'s speed on this model in contact (a
stiff-beam push replayed, as in ``bench/sim_speed.py``), spread over the workers. No
reproduction of a study can be faster than its floor without changing its physics or its runs.

Searching runs simulate far more than the traversal they play: the optimiser's candidates and
refined force feedback's internal model. Their simulated seconds are counted too, with
``--count-searches`` (every study then runs in this process, one run at a time, so its wall
time is not the parallel one; the floor is still per worker).

Default: the paper's studies and the two quick ones beyond it (every study but ``optimal`` and
``field``, which take tens of minutes); ``--studies`` picks others.
Usage: .venv/bin/python bench/reproduce_speed.py [--studies NAME ...] [--workers 2]
       [--count-searches]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.sim_speed import bare, config_of
from sim.loop import Loop
from sim.reproduce import reproduce
from sim.reproduce.running import run_one, run_studies
from sim.run import simulate
from sim.studies import get_study, study_names

SLOW_STUDIES = ("optimal", "field")


def bare_realtime_factor(repeats: int = 3) -> float:
    """Simulated seconds per CPU second of bare mj_step on a stiff-beam push's trajectory (its
    actuator efforts replayed tick by tick, so the same contacts)."""
    config = config_of("push")
    replay = simulate(config.replace(record_hz=500.0))
    return replay.sim_time_s / statistics.median(bare(config, replay) for _ in range(repeats))


class SimulatedSeconds:
    """Counts the simulated seconds of every loop run in this process (searches' included), by
    wrapping ``Loop.run`` while active."""

    def __init__(self) -> None:
        self.total = 0.0
        self._run = Loop.run

    def __enter__(self) -> SimulatedSeconds:
        original = self._run

        def counted(loop: Loop) -> tuple[str, str]:
            t0 = float(loop.data.time)
            try:
                return original(loop)
            finally:
                self.total += float(loop.data.time) - t0

        Loop.run = counted  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        Loop.run = self._run  # type: ignore[method-assign]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--studies", nargs="+", default=None)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--count-searches", action="store_true")
    args = parser.parse_args()
    names = args.studies or [n for n in study_names() if n not in SLOW_STUDIES]
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rtf = bare_realtime_factor()
    print(f"bare mj_step in contact: {rtf:.0f}x real time on one core")
    head = f"{'study':10}{'runs':>6}{'wall s':>9}{'runs s':>9}{'sim s':>9}{'floor s':>9}{'wall/floor':>12}"
    print(head)
    totals = [0.0, 0.0, 0.0, 0.0]
    for name in names:
        study = get_study(name)
        t0 = time.perf_counter()
        if args.count_searches:
            with SimulatedSeconds() as counter:
                records = [run_one(run, False) for run in study.runs]
            sim_s = counter.total
        else:
            records = list(run_studies([study], workers=args.workers)[name])
            sim_s = sum(r.summary.sim_time_s for r in records if r.summary)
        wall = time.perf_counter() - t0
        runs_s = sum(r.wall_s or 0.0 for r in records)
        floor = sim_s / rtf / args.workers
        for i, v in enumerate((wall, runs_s, sim_s, floor)):
            totals[i] += v
        print(
            f"{name:10}{len(records):>6}{wall:>9.1f}{runs_s:>9.1f}{sim_s:>9.0f}{floor:>9.1f}"
            f"{wall / floor:>11.1f}x"
        )
    wall, runs_s, sim_s, floor = totals
    print(
        f"{'sum':10}{'':>6}{wall:>9.1f}{runs_s:>9.1f}{sim_s:>9.0f}{floor:>9.1f}{wall / floor:>11.1f}x"
    )
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        devnull = open(os.devnull, "w")  # noqa: SIM115 - the reproduction's own progress
        stderr, sys.stderr = sys.stderr, devnull
        try:
            reproduce(names, out=Path(out), workers=args.workers, trials=None)
        finally:
            sys.stderr = stderr
            devnull.close()
        whole = time.perf_counter() - t0
    print(
        f"beamsense reproduce {' '.join(names)} --workers {args.workers}: {whole:.1f} s wall "
        f"(goal for all studies: under 25 s)"
    )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
