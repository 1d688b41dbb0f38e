"""Command line: ``beamsense run`` simulates one traversal; ``beamsense reproduce`` the paper."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sim.config import BOUNDS, CHOICES, UNITS, ConfigError, RunConfig

# flag -> config field path; help text is built from the bounds table.
RUN_FLAGS: dict[str, str] = {
    "--k1": "beams.k1",
    "--k2": "beams.k2",
    "--damping": "beams.damping",
    "--gap": "beams.gap",
    "--amplitude-mm": "oscillation.lateral_amplitude_mm",
    "--frequency-hz": "oscillation.frequency_hz",
    "--sensing-time": "sensing.sensing_time_s",
    "--rate-hz": "sensing.rate_hz",
    "--delay": "control.sensorimotor_delay_s",
    "--kp": "control.kp",
    "--turn-rate": "control.turn_rate_deg_s",
    "--contact-stiffness": "contact.stiffness_n_per_m",
    "--time-limit": "time_limit_s",
    "--record-hz": "record_hz",
    "--seed": "seed",
}
CHOICE_FLAGS = {
    "--strategy": "strategy",
    "--estimator": "estimator",
    "--position-error": "sensing.position_error",
    "--pace": "pace",
}


def _bounds_help(path: str) -> str:
    low, high = BOUNDS[path]
    unit = UNITS.get(path, "")
    return f"{path}, {unit} in [{low:g}, {high:g}]".replace(",  in", " in")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="beamsense", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate one traversal and print a summary")
    run.add_argument("--config", type=Path, help="a RunConfig JSON file; flags override it")
    for flag, path in CHOICE_FLAGS.items():
        run.add_argument(flag, dest=path, choices=CHOICES[path], help=path)
    run.add_argument(
        "--k",
        dest="k",
        type=float,
        metavar="X",
        help="both beams' stiffness, " + _bounds_help("beams.k1"),
    )
    for flag, path in RUN_FLAGS.items():
        kind = int if path == "seed" else float
        run.add_argument(flag, dest=path, type=kind, metavar="X", help=_bounds_help(path))
    run.add_argument(
        "--vertical",
        dest="oscillation.vertical",
        action="store_const",
        const=True,
        help="add the vertical sum-of-30-sines oscillation",
    )
    run.add_argument(
        "--fixed-window",
        dest="sensing.adaptive",
        action="store_const",
        const=False,
        help="estimate from exactly floor(T_s rate) + 1 samples (the paper's protocol)",
    )
    run.add_argument(
        "--quasi-static-plan",
        dest="control.plan_damping",
        action="store_const",
        const=False,
        help="plan on the rise in potential energy alone (the paper's cost), without the beams' "
        "damping",
    )
    run.add_argument(
        "--no-limits",
        dest="control.limits",
        action="store_const",
        const=False,
        help="lift the force/torque limits (avoid and force_feedback)",
    )
    run.add_argument("--json", type=Path, help="write the full result JSON here")

    rep = sub.add_parser("reproduce", help="rerun the paper's studies and write a report")
    rep.add_argument("studies", nargs="*", default=["all"], help="study names, or all")
    rep.add_argument("--out", type=Path, default=Path("reports/latest"))
    rep.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    rep.add_argument("--trials", type=int, default=None, help="override trials per condition")
    return parser


def config_from_args(args: argparse.Namespace) -> RunConfig:
    data: dict[str, Any] = json.loads(args.config.read_text()) if args.config else {}
    # Every flag that sets a config field has the field's path as its dest (BOUNDS, CHOICES).
    overrides = {
        p: v
        for p, v in vars(args).items()
        if v is not None and ("." in p or p in CHOICES or p == "seed")
    }
    if args.k is not None:
        overrides.setdefault("beams.k1", args.k)
        overrides.setdefault("beams.k2", args.k)
    base = RunConfig.from_dict(data)
    return base.replace(**overrides) if overrides else base


def _print_summary(result) -> None:
    s = result.summary()
    e = result.energy
    lines = [
        f"strategy      {result.config['strategy']}  (k1 = {result.config['beams']['k1']:g}, "
        f"k2 = {result.config['beams']['k2']:g} N m/rad)",
        f"outcome       {result.outcome}: {result.reason}",
        f"energy        {e.total_mj:.1f} mJ  (X {e.x_mj:.1f}, roll {e.roll_mj:.1f}, "
        f"pitch {e.pitch_mj:.1f})",
        "  by phase    "
        + ", ".join(f"{k.replace('_', ' ')} {v:.1f}" for k, v in (e.by_phase_mj or {}).items()),
        f"peak force    {s['peak_contact_force_n']:.3f} N "
        f"(resistive, against X: {s['peak_resistive_force_n']:.3f} N)",
        f"pitch range   {s['pitch_min_deg']:.1f} .. {s['pitch_max_deg']:.1f} deg",
        f"roll range    {s['roll_min_deg']:.1f} .. {s['roll_max_deg']:.1f} deg",
    ]
    if result.estimate:
        est = result.estimate
        lines.append(f"estimate      k1 = {est['k1']:.4f}, k2 = {est['k2']:.4f} ({est['method']})")
    if result.mode:
        line = f"mode          {result.mode}"
        if result.plan:
            line += (
                f"  (planned {result.plan['predicted_cost_mj']:.1f} mJ from control start, of "
                f"which beam damping {result.plan.get('predicted_dissipation_mj', 0.0):.1f})"
            )
        lines.append(line)
    lines.append(
        f"time          {result.sim_time_s:.2f} s simulated in {result.wall_s:.3f} s "
        f"({result.sim_time_s / max(result.wall_s, 1e-9):.0f}x real time)"
    )
    print("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "run":
        from sim.run import simulate

        try:
            config = config_from_args(args)
        except ConfigError as e:
            print(f"beamsense: {e}", file=sys.stderr)
            return 2
        result = simulate(config)
        _print_summary(result)
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(result.to_json()))
            print(f"wrote {args.json}")
        return 0 if result.outcome != "failed" else 1
    if args.command == "reproduce":
        from sim.reproduce import main as reproduce_main

        return reproduce_main(args)
    return 2


if __name__ == "__main__":
    sys.exit(main())
