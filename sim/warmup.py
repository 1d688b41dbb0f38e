"""``python -m sim.warmup``: build, into the planner's cache directory, what a force-feedback run
reads on first use (:func:`warm_caches`, here with a second process to share the work), and print
what it holds.
The service runs it in a child process at start-up (``app.warmup``), so the API stays responsive
while a cold cache is built.

On a cold cache the work is shared with a second process, started at once: the geometry grid's
chunks of orientations are independent, so both processes build them (this one from the end,
taking back what the other has not started: :func:`shared_map`), and then the two critical
stiffnesses (quasi-static and damping-aware), independent searches on the grid, run one in each.
The module imports only the planner's cache and the run config: the strategy module
pulls in MuJoCo and the trajectory optimiser, whose import would cost more than the searches,
in this process and again in the one it starts; ``plan_pace`` lives beside the config for it.
A run that needs a file meanwhile waits for it, and its progress names the builder: this process
and the one it starts sign their build locks ``$BEAMSENSE_CACHE_BUILDER`` (the service sets it).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import TypeVar

from planner.cache import (
    BUILDER_ENV,
    cached_critical_stiffness,
    cached_geometry_grid,
    critical_stiffness_path,
    geometry_grid_path,
)
from sim.config import ControlConfig, plan_pace

T = TypeVar("T")
R = TypeVar("R")


def default_paces() -> list[tuple[float, float] | None]:
    """The costs a default force-feedback run plans on and classifies against: the paper's
    quasi-static one (None, what ``GET /api/landscape`` reports) and, with ``plan_damping``,
    the reference's pace (v_X m/s, turn rate rad/s): :func:`sim.config.plan_pace`."""
    return [None, plan_pace(ControlConfig())]


def cache_files() -> list[Path]:
    """The files :func:`warm_caches` (and ``main``) build in the planner's cache directory."""
    paces = dict.fromkeys(default_paces())
    return [geometry_grid_path(), *(critical_stiffness_path(pace=pace) for pace in paces)]


def warm_caches() -> list[str]:
    """Build, into the planner's cache directory, what a force-feedback run with the default
    geometry reads on first use (in this process alone): the geometry grid and the critical
    stiffness on both costs (:func:`default_paces`). Returns what it holds."""
    cached_geometry_grid()
    held = ["geometry grid"]
    for pace in default_paces():
        k0 = cached_critical_stiffness(pace=pace)
        held.append(f"k0 = {k0.numeric:.4f} N m/rad (pace {pace})")
    return held


def _critical(pace: tuple[float, float] | None) -> float:
    return cached_critical_stiffness(pace=pace).numeric


def shared_map(pool: Executor) -> Callable[[Callable[[T], R], Sequence[T]], list[R]]:
    """A ``map`` whose items both ``pool`` and the calling process work on: all are submitted,
    and the caller computes from the last one back each item the pool has not started, until
    it meets the ones the pool took. Results in order, as ``map``'s."""

    def run(fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        futures = [pool.submit(fn, item) for item in items]
        local: dict[int, R] = {}
        for i in reversed(range(len(items))):
            if not futures[i].cancel():  # running or done in the pool: the rest are too
                break
            local[i] = fn(items[i])
        return [local[i] if i in local else f.result() for i, f in enumerate(futures)]

    return run


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m sim.warmup [--nice N]``: ``--nice`` lowers the priority of this process and
    so of the one it starts (the service passes its workers' niceness: a worker that claims a
    run meanwhile must not starve behind the warm-up, or its run stands still at 0% for as
    long as the warm-up lasts rather than going on and saying that it waits)."""
    parser = argparse.ArgumentParser(
        prog="python -m sim.warmup", description="build the planner cache force feedback reads"
    )
    parser.add_argument("--nice", type=int, default=0, help="niceness to add, 0 to 19")
    args = parser.parse_args(argv)
    if args.nice:
        with contextlib.suppress(OSError):
            os.nice(args.nice)
    t0 = time.perf_counter()
    os.environ.setdefault(BUILDER_ENV, "python -m sim.warmup")  # and its pool's
    paces = list(dict.fromkeys(default_paces()))  # None twice when the default is quasi-static
    missing = [pace for pace in paces if not critical_stiffness_path(pace=pace).exists()]
    grid_missing = not geometry_grid_path().exists()
    if len(missing) > 1 or (missing and grid_missing):  # a second process to share the work
        with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
            cached_geometry_grid(map_chunks=shared_map(pool))
            other = pool.submit(_critical, missing[1]) if len(missing) > 1 else None
            _critical(missing[0])
            if other is not None:
                other.result()
    held = warm_caches()  # what is left to build, in this process; the rest is read
    for item in held:
        print(item)
    print(f"warm in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
