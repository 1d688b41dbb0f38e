"""MuJoCo options against today's 1 ms reference: speed of bare stepping and the results.

For each candidate setting of the collision and solver options (applied to the compiled model's
``opt``) or the timestep, prints bare ``mj_step``'s real-time factor on one core (CPU time of this
process, best of three, interleaved with the reference's, so a shared machine's load does not
decide it) over a stiff-beam push run's forces replayed,
and, beside the reference's, the energy and outcome (and force feedback's mode) of table 4's
eight runs and, with ``--ksweep``, of the k sweep's. A candidate passes when every run's energy
is within 1% of the reference's and every outcome and mode is the same.
Usage: .venv/bin/python bench/physics_options.py [--ksweep] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from collections.abc import Callable

import mujoco

import sim.loop
from sim.config import BeamsConfig, RunConfig
from sim.protocol import CONTROL_DT
from sim.result import RunResult
from sim.run import simulate
from sim.studies import get_study
from sim.world import YZ_KP, YZ_KV, World, build_mjcf, build_world, servo_ctrl

Setting = Callable[[mujoco.MjOption], None]


def _set(**fields: float) -> Setting:
    def apply(opt: mujoco.MjOption) -> None:
        for name, value in fields.items():
            setattr(opt, name, value)

    return apply


def _disable(flag: int) -> Setting:
    def apply(opt: mujoco.MjOption) -> None:
        opt.disableflags |= flag

    return apply


def _both(*settings: Setting) -> Setting:
    def apply(opt: mujoco.MjOption) -> None:
        for s in settings:
            s(opt)

    return apply


def _timestep(dt: float) -> Setting:
    """The physics step ``dt`` (s) with one step per 2 ms control tick fewer or more: the loop's
    substeps follow (CONTROL_DT / dt)."""

    def apply(opt: mujoco.MjOption) -> None:
        opt.timestep = dt

    return apply


D = mujoco.mjtDisableBit
CANDIDATES: dict[str, Setting] = {
    "reference (1 ms, defaults)": _set(),
    "ccd_iterations 10": _set(ccd_iterations=10),
    "ccd_tolerance 1e-4": _set(ccd_tolerance=1e-4),
    "ccd_tolerance 1e-3": _set(ccd_tolerance=1e-3),
    "ccd 10 it, tol 1e-4": _set(ccd_iterations=10, ccd_tolerance=1e-4),
    "libccd (native CCD off)": _disable(D.mjDSBL_NATIVECCD),
    "multi-CCD off": _disable(D.mjDSBL_MULTICCD),
    "midphase off": _disable(D.mjDSBL_MIDPHASE),
    "solver iterations 10": _set(iterations=10),
    "solver tolerance 1e-6": _set(tolerance=1e-6),
    "no warmstart": _disable(D.mjDSBL_WARMSTART),
    "ccd_tol 1e-4 + multi-CCD off + solver 1e-6": _both(
        _set(ccd_tolerance=1e-4, tolerance=1e-6), _disable(D.mjDSBL_MULTICCD)
    ),
    "timestep 2 ms (1 step per tick)": _timestep(0.002),
}


def world_with(config: RunConfig, setting: Setting) -> World:
    """A world of its own (not the process's shared compiled model) with ``setting`` applied."""
    model = mujoco.MjModel.from_xml_string(build_mjcf(config))
    setting(model.opt)
    return dataclasses.replace(build_world(config), model=model)


def substeps(world: World) -> int:
    return round(CONTROL_DT / world.model.opt.timestep)


def bare_realtime(setting: Setting, forces: list[float], sim_time: float) -> float:
    """Real-time factor on one core (CPU time) of bare mj_step(m, d, substeps) per tick,
    replaying ``forces`` on X; best of three."""
    config = RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.2))
    best = math.inf
    for _ in range(3):
        world = world_with(config, setting)
        m, d = world.model, world.new_data()
        d.ctrl[world.act_z] = servo_ctrl(world.body.centre_height, 0, YZ_KP, YZ_KV, 9.81)
        ctrl, act, n = d.ctrl, world.act_x_motor, substeps(world)
        t0 = time.process_time()
        for f in forces:
            ctrl[act] = f
            mujoco.mj_step(m, d, n)
        best = min(best, time.process_time() - t0)
    return sim_time / best


def run(config: RunConfig, setting: Setting) -> RunResult:
    """``config`` on a world with ``setting``; the loop's substeps follow its timestep."""
    world = world_with(config, setting)
    saved = sim.loop.SUBSTEPS
    sim.loop.SUBSTEPS = substeps(world)
    try:
        return simulate(config, world=world)
    finally:
        sim.loop.SUBSTEPS = saved


def row(labels: dict, r: RunResult) -> tuple[str, float, str]:
    name = ", ".join(str(v) for v in labels.values())
    return name, r.energy.total_mj, f"{r.outcome}/{r.mode}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--ksweep", action="store_true", help="also the k sweep's 40 runs")
    parser.add_argument("--only", nargs="*", help="candidate names (default: all)")
    args = parser.parse_args()
    studies = ["table4"] + (["ksweep"] if args.ksweep else [])
    push = RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.2), record_hz=500.0)
    reference = run(push, CANDIDATES["reference (1 ms, defaults)"])
    forces = reference.series["force_x_n"][1:].tolist()
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    names = [n for n in CANDIDATES if not args.only or n in args.only or n.startswith("ref")]
    base = {
        (s, i): row(r.labels, run(r.config, CANDIDATES[names[0]]))
        for s in studies
        for i, r in enumerate(get_study(s).runs)
    }
    base_rtf = bare_realtime(CANDIDATES[names[0]], forces, reference.sim_time_s)
    for name in names:
        setting = CANDIDATES[name]
        rtf_ref = bare_realtime(CANDIDATES[names[0]], forces, reference.sim_time_s)
        rtf = bare_realtime(setting, forces, reference.sim_time_s)
        worst, same = 0.0, True
        lines = []
        for s in studies:
            for i, r in enumerate(get_study(s).runs):
                label, e_ref, o_ref = base[(s, i)]
                _, e, o = row(r.labels, run(r.config, setting))
                rel = abs(e - e_ref) / e_ref if e_ref else abs(e)
                worst, same = max(worst, rel), same and o == o_ref
                flag = "" if rel <= 0.01 and o == o_ref else "  <-- differs"
                lines.append(
                    f"  {s:7} {label:42} {e_ref:9.2f} {e:9.2f} mJ {100 * rel:7.3f}%  "
                    f"{o_ref:22} {o}{flag}"
                )
        verdict = "PASS" if worst <= 0.01 and same else "FAIL"
        print(
            f"\n== {name}: bare mj_step {rtf:.0f}x real time on one core (reference {rtf_ref:.0f}x "
            f"in the same minute, {rtf / rtf_ref:.2f}x; first {base_rtf:.0f}x), worst energy "
            f"{100 * worst:.3f}%, "
            f"outcomes/modes {'same' if same else 'DIFFER'}: {verdict}"
        )
        print(f"  {'study':7} {'run':42} {'ref mJ':>9} {'new mJ':>9}    {'dE':>7}   outcome/mode")
        print("\n".join(lines))


if __name__ == "__main__":
    main()
