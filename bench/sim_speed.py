"""Simulation speed: each strategy's full run loop against bare mj_step on the same trajectory.

For push, avoid and force feedback (the paper's eq 7 tracker) on stiff beams (k = 0.2), prints one
run's time (median of ``--repeats``), bare ``mj_step`` replaying that run's actuator forces and
torques tick by tick on the same model (the same contacts, so the same physics cost), and their
ratio (goal: every strategy's loop within 2x of bare stepping). Times are this process's CPU
time, i.e. on one core, so a shared machine's load does not decide them; the run's wall time is
printed beside. Force feedback's time includes its planning at control start; the ratio without
it is printed too (its share of the wall time). "loop floor" is the loop's own cost: the same
efforts replayed through a strategy that observes every tick and computes nothing
(:class:`Replay`), against bare; no strategy that observes can run below it. Then push's
real-time factor on one core (goal: >= 200x).
Usage: .venv/bin/python bench/sim_speed.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.config import BeamsConfig, ControlConfig, RunConfig
from sim.loop import SUBSTEPS
from sim.result import RunResult
from sim.run import simulate
from sim.sensing import Observation
from sim.strategies.base import Command, Strategy
from sim.world import YZ_KP, YZ_KV, build_world, servo_ctrl

STRATEGIES = ("push", "avoid", "force_feedback")


def config_of(strategy: str) -> RunConfig:
    control = ControlConfig(tracker="eq7") if strategy == "force_feedback" else ControlConfig()
    return RunConfig(strategy=strategy, beams=BeamsConfig(k1=0.2, k2=0.2), control=control)


def bare(config: RunConfig, result: RunResult) -> float:
    """Seconds for bare mj_step(m, d, SUBSTEPS) per tick on the same model, replaying the run's
    actuator efforts (recorded at 500 Hz: the value at tick i acted during tick i - 1)."""
    world = build_world(config)
    m, d = world.model, world.new_data()
    d.ctrl[world.act_z] = servo_ctrl(world.body.centre_height, 0, YZ_KP, YZ_KV, 9.81)
    s = result.series
    efforts = np.stack([s["force_x_n"], s["torque_roll_nm"], s["torque_pitch_nm"]], -1)[1:]
    rows = efforts.tolist()
    ctrl = d.ctrl
    ax, ar, ap = world.act_x_motor, world.act_roll, world.act_pitch
    t0 = time.process_time()
    for fx, tr, tp in rows:
        ctrl[ax], ctrl[ar], ctrl[ap] = fx, tr, tp
        mujoco.mj_step(m, d, SUBSTEPS)
    return time.process_time() - t0


@dataclass
class Replay(Strategy):
    """Plays back a run's recorded efforts as its commands, one per tick, observing each tick
    and computing nothing: the run loop's own cost for a strategy that observes."""

    commands: list[Command]
    name: str = "replay"
    tick: int = 0

    def control(self, obs: Observation) -> Command:
        cmd = self.commands[min(self.tick, len(self.commands) - 1)]
        self.tick += 1
        return cmd


def loop_floor(config: RunConfig, result: RunResult) -> float:
    """CPU seconds of the run loop replaying ``result``'s efforts (recorded at 500 Hz) through
    :class:`Replay`, on the same trajectory as :func:`bare`."""
    s = result.series
    efforts = np.stack([s["force_x_n"], s["torque_roll_nm"], s["torque_pitch_nm"]], -1)[1:]
    commands = [Command(None, fx, tr, tp) for fx, tr, tp in efforts.tolist()]
    t0 = time.process_time()
    simulate(config, strategy=Replay(commands))
    return time.process_time() - t0


def timed(config: RunConfig) -> tuple[float, RunResult]:
    """(CPU s, result) of one run."""
    t0 = time.process_time()
    result = simulate(config)
    return time.process_time() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(
        f"{'strategy':16}{'sim s':>7}{'wall s':>8}{'run cpu s':>11}{'bare s':>9}{'ratio':>8}"
        f"{'plan s':>8}{'w/o plan':>10}{'real-time x':>13}{'loop floor':>12}"
    )
    for strategy in STRATEGIES:
        config = config_of(strategy)
        simulate(config)  # warm up imports and caches
        timings = [timed(config) for _ in range(args.repeats)]
        runs = [r for _, r in timings]
        wall = statistics.median(cpu for cpu, _ in timings)
        wall_clock = statistics.median(r.wall_s for r in runs)
        # planning's share of the run's wall time, applied to its CPU time
        plan = wall * statistics.median(
            float(r.extras.get("plan_wall_s") or 0.0) / r.wall_s for r in runs
        )
        replay = simulate(config.replace(record_hz=500.0))
        bare_s = statistics.median(bare(config, replay) for _ in range(args.repeats))
        floor = statistics.median(loop_floor(config, replay) for _ in range(args.repeats))
        sim_time = runs[0].sim_time_s
        print(
            f"{strategy:16}{sim_time:>7.2f}{wall_clock:>8.3f}{wall:>11.4f}{bare_s:>9.4f}"
            f"{wall / bare_s:>7.2f}x{plan:>8.4f}{(wall - plan) / bare_s:>9.2f}x"
            f"{sim_time / wall:>12.0f}x{floor / bare_s:>11.2f}x"
        )
        if strategy == "push":
            push_rtf, bare_rtf = sim_time / wall, sim_time / bare_s
    print("goal: run / bare <= 2x for every strategy")
    print(
        "loop floor: the loop replaying the run's efforts through a strategy that observes and "
        "computes nothing, against bare"
    )
    print(
        f"push real-time factor on one core: {push_rtf:.0f}x (goal >= 200x); "
        f"bare mj_step on the same trajectory: {bare_rtf:.0f}x"
    )
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
