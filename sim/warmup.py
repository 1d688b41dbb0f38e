"""``python -m sim.warmup``: build, into the planner's cache directory, what a force-feedback run
reads on first use (:func:`sim.strategies.force_feedback.warm_caches`), and print what it holds.
The service runs it in a child process at start-up (``app.warmup``), so the API stays responsive
while a cold cache is built."""

from __future__ import annotations

import time

from sim.strategies.force_feedback import warm_caches


def main() -> None:
    t0 = time.perf_counter()
    held = warm_caches()
    for item in held:
        print(item)
    print(f"warm in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
