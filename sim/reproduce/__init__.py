"""``beamsense reproduce``: rerun the paper's studies (:mod:`sim.studies`) in parallel and write a
report beside the paper's values: report.md (tables and a computed verdict per claim of the
paper's section 3), report.json, PNG plots. docs/results.md is the same report, rendered from a
run's report.json by :mod:`sim.reproduce.publish`.

The modules, each with one job: :mod:`~sim.reproduce.running` (the process pool),
:mod:`~sim.reproduce.records` (typed records), :mod:`~sim.reproduce.computed` (the studies
that are computations, k0), :mod:`~sim.reproduce.analysis` (tables from
records; :mod:`~sim.reproduce.optima` and :mod:`~sim.reproduce.fields` those of the optimal and
field studies), :mod:`~sim.reproduce.verdicts` (the claims), :mod:`~sim.reproduce.plots` (PNGs),
:mod:`~sim.reproduce.sections` (what the report says per study, in order) and
:mod:`~sim.reproduce.report` (markdown and JSON). See docs/architecture.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from sim.studies import COMPUTED_STUDIES, get_study, study_names

if TYPE_CHECKING:
    from sim.reproduce.report import Environment

# Every worker of the pool imports this package first (its run_one is sim.reproduce.running's),
# so what only the report needs (the analysis, matplotlib) is imported where a reproduction runs.

KEEP_SERIES = frozenset({"table4"})  # the studies whose time series are plotted


def expand(names: list[str]) -> list[str]:
    """Study names with ``all`` expanded, in the order given, each once; raises on an unknown
    name, listing the valid ones."""
    valid = study_names() + list(COMPUTED_STUDIES)
    out: list[str] = []
    for name in names or ["all"]:
        for n in valid if name == "all" else [name]:
            if n not in valid:
                raise ValueError(f"unknown study {n!r}; valid: {valid + ['all']}")
            if n not in out:
                out.append(n)
    return out


def environment() -> Environment:
    """This machine, now."""
    from sim.reproduce.report import Environment
    from sim.versions import versions

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    processor = platform.processor() or platform.machine()
    return Environment(processor, os.cpu_count(), versions(), load_average=load)


def reproduce(studies: list[str], *, out: Path, workers: int | None, trials: int | None) -> int:
    """Run ``studies`` (names, or ``all``) on ``workers`` processes (default: one per core),
    ``trials`` per condition (default: the studies' own), and write the report into ``out``.
    Returns the exit status."""
    from planner.avoidance import roll_floor
    from sim.reproduce.computed import COMPUTED
    from sim.reproduce.paper import paper_values
    from sim.reproduce.records import Measurements
    from sim.reproduce.report import Reproduction, decide, write_report
    from sim.reproduce.running import run_studies

    names = expand(studies)
    workers = workers or os.cpu_count() or 1
    here = environment()
    t0 = time.perf_counter()
    print(f"reproducing {', '.join(names)} on {workers} worker processes", file=sys.stderr)
    chosen = [
        get_study(n, **({} if trials is None else {"trials": trials}))
        for n in names
        if n not in COMPUTED_STUDIES
    ]
    results = run_studies(chosen, workers=workers, keep_series=KEEP_SERIES)
    computed = {study.name: study.compute() for study in COMPUTED if study.name in names}
    measurements = Measurements(results=results, roll_floor=roll_floor(), computed=computed)
    claims = decide(measurements)
    wall = time.perf_counter() - t0
    rep = Reproduction(
        measurements=measurements,
        claims=claims,
        wall_s=wall,
        workers=workers,
        environment=here,
        paper=paper_values(),
    )
    path = write_report(rep, Path(out))
    verdict = (
        f"{rep.held}/{len(claims)} claims hold" if claims else "no paper claims in these studies"
    )
    print(f"{verdict}; report: {path} ({wall:.1f} s wall)", file=sys.stderr)
    return 0


def main(args: argparse.Namespace) -> int:
    """``beamsense reproduce``'s arguments (sim.cli) to :func:`reproduce`."""
    return reproduce(args.studies, out=args.out, workers=args.workers, trials=args.trials)
