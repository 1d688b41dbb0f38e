"""``python -m sim.warmup``: build, into the planner's cache directory, what a force-feedback run
reads on first use (:func:`sim.strategies.force_feedback.warm_caches`), and print what it holds.
The service runs it in a child process at start-up (``app.warmup``), so the API stays responsive
while a cold cache is built.

The geometry grid comes first; the two critical stiffnesses (quasi-static and damping-aware) are
then independent searches on it, so the damping-aware one runs in a second process, started at
once so that its start-up overlaps the grid's build (it waits on the grid's build lock, then
reads it). The module imports only the planner's cache and the run config: the strategy module
pulls in MuJoCo and the trajectory optimiser, whose import would cost more than the searches,
in this process and again in the one it starts. So :func:`default_paces` states
``plan_pace``'s rule for the default control config (a test holds it to ``plan_pace``).
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from planner.cache import (
    cached_critical_stiffness,
    cached_geometry_grid,
    critical_stiffness_path,
)
from planner.params import FORWARD_SPEED
from sim.config import ControlConfig


def default_paces() -> list[tuple[float, float] | None]:
    """The costs a default force-feedback run plans on and classifies against: the paper's
    quasi-static one (None, what ``GET /api/landscape`` reports) and, with ``plan_damping``,
    the reference's pace (v_X m/s, turn rate rad/s), as
    :func:`sim.strategies.force_feedback.plan_pace` gives it."""
    control = ControlConfig()
    paced = (FORWARD_SPEED, math.radians(control.turn_rate_deg_s)) if control.plan_damping else None
    return [None, paced]


def _critical(pace: tuple[float, float] | None) -> float:
    return cached_critical_stiffness(pace=pace).numeric


def main() -> None:
    t0 = time.perf_counter()
    paces = list(dict.fromkeys(default_paces()))  # None twice when the default is quasi-static
    missing = [pace for pace in paces if not critical_stiffness_path(pace=pace).exists()]
    held = ["geometry grid"]
    if len(missing) > 1:  # a cold cache: the second search in another process, started now
        with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
            other = pool.submit(_critical, missing[1])
            cached_geometry_grid()
            _critical(missing[0])
            other.result()
    else:
        cached_geometry_grid()
    for pace in default_paces():  # all read from the cache now (or built, if one is missing)
        k0 = cached_critical_stiffness(pace=pace)
        held.append(f"k0 = {k0.numeric:.4f} N m/rad (pace {pace})")
    for item in held:
        print(item)
    print(f"warm in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
