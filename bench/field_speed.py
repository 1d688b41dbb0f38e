"""Field speed: a 5-row force-feedback run against one-row runs of the same rows (issue goal: the
field's run under 5x a one-row run).

For each seed, draws a 5-row field (the field study's: k log-uniform in [0.005, 1] N m/rad) and
prints, side by side, the CPU time of the field's force-feedback run, the mean CPU time of the
five one-row runs of its rows (each row's config on its own, from rest), their ratio, the ratio
to the field's row count, and the field's simulated time. CPU time of this process (one core),
so a shared machine's load does not decide it; the caches are warmed first, and each run's
world compiles once beforehand, as a worker that has seen the config would have it.
Usage: .venv/bin/python bench/field_speed.py [--seeds 3] [--rows 5] [--tracker refined|eq7]
"""

from __future__ import annotations

import argparse
import statistics
import time

from sim.config import RunConfig
from sim.field import field_rows, row_config
from sim.result import RunResult
from sim.run import simulate
from sim.warmup import warm_caches


def cpu(config: RunConfig) -> tuple[float, RunResult]:
    """(CPU seconds, result) of one run of ``config``."""
    t0 = time.process_time()
    result = simulate(config)
    return time.process_time() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rows", type=int, default=5)
    parser.add_argument("--tracker", default="refined", choices=("refined", "eq7"))
    args = parser.parse_args()
    warm_caches()
    print(f"{args.rows}-row force feedback ({args.tracker} tracker) against its rows run alone")
    print(f"{'seed':>4} {'field s':>8} {'row s':>7} {'ratio':>6} {'/rows':>6} {'sim s':>6}  modes")
    ratios = []
    for seed in range(args.seeds):
        base = RunConfig(strategy="force_feedback").replace(
            control={"tracker": args.tracker}, field={"count": args.rows, "seed": seed}
        )
        alone = [row_config(base, row) for row in field_rows(base)]
        for config in (base, *alone):  # compile each world once, as a warm worker has them
            simulate(config.replace(time_limit_s=1.0, strategy="push"))
        field_s, field = cpu(base)
        row_s = statistics.mean(cpu(c)[0] for c in alone)
        modes = ",".join(str(r["mode"]) for r in field.rows or [])
        sim_s = field.sim_time_s
        ratio = field_s / row_s
        ratios.append(ratio)
        print(
            f"{seed:>4} {field_s:8.2f} {row_s:7.2f} {ratio:6.2f} {ratio / args.rows:6.2f}"
            f" {sim_s:6.1f}  {modes}"
        )
    print(f"median ratio {statistics.median(ratios):.2f} (goal < 5)")


if __name__ == "__main__":
    main()
