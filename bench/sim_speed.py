"""Simulation speed: the full run loop vs bare mj_step on the same model, side by side.

Prints physics steps/s of both (and their ratio; goal: the loop costs at most 2x bare stepping),
the wall time of one stiff-beam push run and its real-time factor (goal: >= 200x on one core).
Usage: .venv/bin/python bench/sim_speed.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from sim.config import BeamsConfig, RunConfig
from sim.loop import SUBSTEPS
from sim.run import simulate
from sim.world import YZ_KP, YZ_KV, build_world, servo_ctrl


def bare(config: RunConfig, forces: np.ndarray) -> float:
    """Seconds for bare mj_step(m, d, SUBSTEPS) per tick on the same model, replaying the run's
    propulsive force so the body meets the beams the same way (same contacts, same cost)."""
    world = build_world(config)
    m, d = world.model, world.new_data()
    d.ctrl[world.act_z] = servo_ctrl(world.body.centre_height, 0, YZ_KP, YZ_KV, 9.81)
    ctrl, act = d.ctrl, world.act_x_motor
    t0 = time.perf_counter()
    for f in forces:
        ctrl[act] = f
        mujoco.mj_step(m, d, SUBSTEPS)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    config = RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.2))
    simulate(config)  # warm up imports and caches
    loop_s, sims = [], []
    for _ in range(args.repeats):
        result = simulate(config)
        loop_s.append(result.wall_s)
        sims.append(result.sim_time_s)
    sim_time = sims[0]
    ticks = round(sim_time / 0.002)
    # force_x_n at tick i is the force applied during tick i - 1 (500 Hz recording).
    forces = simulate(config.replace(record_hz=500.0)).series["force_x_n"][1:].tolist()
    bare_s = [bare(config, forces) for _ in range(args.repeats)]
    steps = ticks * SUBSTEPS
    lw, bw = statistics.median(loop_s), statistics.median(bare_s)
    print(
        f"stiff-beam push run: {sim_time:.2f} s simulated, {steps} physics steps "
        f"(median of {args.repeats})"
    )
    print(f"{'':24}{'wall s':>10}{'steps/s':>12}{'real-time x':>14}")
    print(f"{'bare mj_step loop':24}{bw:>10.4f}{steps / bw:>12.0f}{sim_time / bw:>14.0f}")
    print(f"{'full run loop':24}{lw:>10.4f}{steps / lw:>12.0f}{sim_time / lw:>14.0f}")
    print(f"loop / bare cost ratio: {lw / bw:.2f}x (goal <= 2x)")
    print(f"real-time factor of the run: {sim_time / lw:.0f}x (goal >= 200x on one core)")


if __name__ == "__main__":
    main()
