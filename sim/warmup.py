"""``python -m sim.warmup``: build, into the planner's cache directory, what a force-feedback run
reads on first use (:func:`sim.strategies.force_feedback.warm_caches`), and print what it holds.
The service runs it in a child process at start-up (``app.warmup``), so the API stays responsive
while a cold cache is built.

After the geometry grid, the two critical stiffnesses (quasi-static and damping-aware) are
independent searches on it, so they run in two processes at once."""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from planner.cache import (
    cached_critical_stiffness,
    cached_geometry_grid,
    critical_stiffness_path,
)
from sim.config import ControlConfig
from sim.strategies.force_feedback import plan_pace, warm_caches


def _critical(pace: tuple[float, float] | None) -> float:
    return cached_critical_stiffness(pace=pace).numeric


def main() -> None:
    t0 = time.perf_counter()
    cached_geometry_grid()
    paces = [None, plan_pace(ControlConfig())]
    missing = [pace for pace in paces if not critical_stiffness_path(pace=pace).exists()]
    if len(missing) > 1:  # a cold cache: both searches at once (a warm one is only read)
        with ProcessPoolExecutor(len(missing), mp_context=get_context("spawn")) as pool:
            list(pool.map(_critical, missing))
    for item in warm_caches():  # all read from the cache now
        print(item)
    print(f"warm in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
