"""Trajectory optimiser speed: one optimisation's wall time (goal: under 60 s for one condition
on 2 cores), and its candidates per second against bare mj_step on the same model, side by side.

Each candidate is one traversal through the run loop; "bare" steps the same model for the same
number of ticks with the best candidate's forces replayed, so the ratio is the loop's and the
controller's cost over the physics.
Usage: .venv/bin/python bench/optimal_speed.py [--k 0.2] [--gap 0.138] [--problem free]
       [--budget N] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco

from sim.config import RunConfig
from sim.loop import SUBSTEPS
from sim.optimal.search import optimise
from sim.run import simulate
from sim.strategies.registry import make_strategy, optimal_player
from sim.world import YZ_KP, YZ_KV, build_world, servo_ctrl


def bare_seconds(config: RunConfig, forces: list[tuple[float, float, float]]) -> float:
    """Seconds for bare mj_step(m, d, SUBSTEPS) per tick, replaying (F_X, tau_roll, tau_pitch)."""
    world = build_world(config)
    m, d = world.model, world.new_data()
    d.ctrl[world.act_z] = servo_ctrl(world.body.centre_height, 0, YZ_KP, YZ_KV, 9.81)
    ctrl = d.ctrl
    t0 = time.perf_counter()
    for fx, tr, tp in forces:
        ctrl[world.act_x_motor], ctrl[world.act_roll], ctrl[world.act_pitch] = fx, tr, tp
        mujoco.mj_step(m, d, SUBSTEPS)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--k", type=float, default=0.2)
    parser.add_argument("--gap", type=float, default=0.138)
    parser.add_argument("--problem", choices=("free", "after_sensing"), default="free")
    parser.add_argument("--budget", type=int, default=None)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args()
    config = RunConfig.from_dict(
        {
            "strategy": "optimal",
            "beams": {"k1": args.k, "k2": args.k, "gap": args.gap},
            "optimal": {
                "problem": args.problem,
                **({"budget": args.budget} if args.budget else {}),
            },
        }
    )
    t0 = time.perf_counter()
    optimum = optimise(config, make_strategy=make_strategy, workers=args.workers)
    wall = time.perf_counter() - t0
    replayed = config.replace(record_hz=500.0)
    world = build_world(replayed)
    replay = simulate(replayed, strategy=optimal_player(replayed, world, optimum), world=world)
    s = replay.series
    forces = list(
        zip(s["force_x_n"][1:], s["torque_roll_nm"][1:], s["torque_pitch_nm"][1:], strict=True)
    )
    ticks = len(forces)
    bare = bare_seconds(config, forces)
    per_candidate = wall / optimum.evaluations
    loop_one = replay.wall_s
    print(
        f"optimise k = {args.k:g}, gap = {args.gap:g} m, {args.problem}: "
        f"{optimum.evaluations} candidates on {args.workers} workers"
    )
    print(f"{'':34}{'value':>12}{'goal':>10}")
    print(f"{'wall time of one optimisation, s':34}{wall:>12.1f}{'< 60':>10}")
    print(f"{'candidates per second':34}{1 / per_candidate:>12.2f}")
    print(f"{'best energy, mJ':34}{optimum.energy_mj:>12.3f}")
    print(f"{'replay through the loop, mJ':34}{replay.energy.total_mj:>12.3f}{'= best':>10}")
    print()
    print(f"one traversal of the best ({ticks} ticks): loop vs bare mj_step on the same model")
    print(f"{'':24}{'wall s':>10}{'traversals/s':>14}")
    print(f"{'bare mj_step':24}{bare:>10.4f}{1 / bare:>14.1f}")
    print(f"{'run loop + controller':24}{loop_one:>10.4f}{1 / loop_one:>14.1f}")
    print(f"{'ratio loop / bare':24}{loop_one / bare:>10.2f}")
    print()
    floor = optimum.evaluations * bare / args.workers
    print(f"the same {optimum.evaluations} candidates as full traversals of bare physics alone:")
    print(f"{'':34}{'wall s':>12}{'goal':>10}")
    print(f"{'bare mj_step, ' + str(args.workers) + ' workers':34}{floor:>12.1f}{'< 60':>10}")


if __name__ == "__main__":
    main()
