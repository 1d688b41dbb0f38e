"""Command line: ``beamsense run`` simulates one traversal; ``beamsense reproduce`` the paper."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from sim.config import ConfigError, ConfigField, RunConfig, config_fields
from sim.hooks import Phase, RunHooks
from sim.versions import package_version, source_revision

if TYPE_CHECKING:
    from sim.result import RunResult

STDOUT = Path("-")
EXPORT_FLAGS = {
    "csv": "write the time series as CSV here (docs/api.md#exports)",
    "npz": "write the time series as NumPy .npz here",
    "mjcf": "write the MJCF model and trajectory (a zip) here, for MuJoCo's viewer",
}


def _field_help(f: ConfigField) -> str:
    where = f.path
    if isinstance(f.default, bool):
        where = f"sets {f.path} to {str(not f.default).lower()}"
    else:
        if f.bounds is not None:
            low, high = f.bounds
            where += f", {f.unit} in [{low:g}, {high:g}]".replace(",  in", " in")
        where += (
            f"; default {f.default:g}" if isinstance(f.default, float) else f"; default {f.default}"
        )
    return f"{f.help} ({where})"


def _json_list(text: str) -> list[Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"not JSON: {e}") from None
    if not isinstance(value, list):
        raise argparse.ArgumentTypeError(f"expected a JSON list, got {type(value).__name__}")
    return value


def add_config_flags(parser: argparse.ArgumentParser) -> None:
    """One flag per config field (``sim.config.config_fields``), its dest the field's path: a
    value for numbers and strings (bounds and units in the help, checked by the config), a
    switch to the other value for booleans; plus ``--k`` for both beams' stiffness."""
    for f in config_fields():
        flag = f"--{f.flag}"
        if isinstance(f.default, bool):
            parser.add_argument(
                flag, dest=f.path, action="store_const", const=not f.default, help=_field_help(f)
            )
        elif f.choices is not None:
            parser.add_argument(flag, dest=f.path, choices=f.choices, help=_field_help(f))
        elif isinstance(f.default, tuple):
            parser.add_argument(
                flag,
                dest=f.path,
                type=_json_list,
                metavar="JSON",
                help=f"{f.help} ({f.path}; default [])",
            )
        else:
            kind = int if isinstance(f.default, int) else float if f.bounds else str
            parser.add_argument(flag, dest=f.path, type=kind, metavar="X", help=_field_help(f))
    k1 = next(f for f in config_fields() if f.path == "beams.k1")
    parser.add_argument(
        "--k", dest="k", type=float, metavar="X", help="both beams' stiffness, " + _field_help(k1)
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="beamsense", description=__doc__)
    parser.add_argument(
        "--version",
        action="version",
        version=f"beamsense {package_version('beamsense')} ({source_revision()})",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate one traversal and print a summary")
    run.add_argument("--config", type=Path, help="a RunConfig JSON file; flags override it")
    add_config_flags(run)
    run.add_argument(
        "--json", type=Path, metavar="FILE", help="write the full result JSON here (- for stdout)"
    )
    for fmt, what in EXPORT_FLAGS.items():
        run.add_argument(f"--{fmt}", type=Path, metavar="FILE", help=what)

    rep = sub.add_parser("reproduce", help="rerun the paper's studies and write a report")
    rep.add_argument("studies", nargs="*", default=["all"], help="study names, or all")
    rep.add_argument("--out", type=Path, default=Path("reports/latest"))
    rep.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    rep.add_argument("--trials", type=int, default=None, help="override trials per condition")
    return parser


def config_from_args(args: argparse.Namespace) -> RunConfig:
    data: dict[str, Any] = json.loads(args.config.read_text()) if args.config else {}
    paths = {f.path for f in config_fields()}
    overrides = {p: v for p, v in vars(args).items() if v is not None and p in paths}
    if args.k is not None:
        overrides.setdefault("beams.k1", args.k)
        overrides.setdefault("beams.k2", args.k)
    base = RunConfig.from_dict(data)
    return base.replace(**overrides) if overrides else base


def _beams_text(result: RunResult) -> str:
    rows = result.rows or []
    if len(rows) > 1:
        return f"({len(rows)} rows of beams)"
    beams = result.config["beams"]
    return f"(k1 = {beams['k1']:g}, k2 = {beams['k2']:g} N m/rad)"


def _print_summary(result: RunResult, stream: TextIO) -> None:
    s = result.summary()
    e = result.energy
    lines = [
        f"strategy      {result.config['strategy']}  " + _beams_text(result),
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
    for row in result.rows if result.rows and len(result.rows) > 1 else []:
        est = row["estimate"]
        sensed = "" if not est else f", sensed {est['k1']:.4f}, {est['k2']:.4f}"
        lines.append(
            f"row {row['index']:<9} k {row['k1']:.4f}, {row['k2']:.4f}{sensed}: "
            f"{row['energy_mj']:.1f} mJ, mode {row['mode']}"
            + ("" if row["reached"] else " (not reached)")
        )
    lines.append(
        f"time          {result.sim_time_s:.2f} s simulated in {result.wall_s:.3f} s "
        f"({result.sim_time_s / max(result.wall_s, 1e-9):.0f}x real time)"
    )
    print("\n".join(lines), file=stream)


def _write_outputs(args: argparse.Namespace, result: RunResult, stream: TextIO) -> None:
    """``--json``, ``--csv``, ``--npz``, ``--mjcf``: each a file (``--json -``: stdout)."""
    from sim import export

    if args.json == STDOUT:
        sys.stdout.write(json.dumps(result.to_json()) + "\n")
    outputs: dict[str, tuple[Path | None, Callable[[], str | bytes]]] = {
        "json": (None if args.json == STDOUT else args.json, lambda: json.dumps(result.to_json())),
        "csv": (args.csv, lambda: export.series_csv(result)),
        "npz": (args.npz, lambda: export.series_npz(result)),
        "mjcf": (args.mjcf, lambda: export.mjcf_bundle(result)),
    }
    for path, content in outputs.values():
        if path is None:
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        data = content()
        if isinstance(data, str):
            path.write_text(data)
        else:
            path.write_bytes(data)
        print(f"wrote {path}", file=stream)


def _say_phase(name: Phase, message: str | None) -> None:
    """A wait for the planner cache on stderr (a cold cache costs seconds before the summary)."""
    if message is not None:
        print(f"beamsense: {message}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "run":
        from sim.run import simulate

        try:
            config = config_from_args(args)
        except ConfigError as e:
            print(f"beamsense: {e}", file=sys.stderr)
            return 2
        result = simulate(config, hooks=RunHooks(phase=_say_phase))
        # With the result JSON on stdout, the summary goes to stderr.
        stream = sys.stderr if args.json == STDOUT else sys.stdout
        _print_summary(result, stream)
        _write_outputs(args, result, stream)
        return 0 if result.outcome != "failed" else 1
    if args.command == "reproduce":
        from sim.reproduce import expand, reproduce

        try:
            expand(args.studies)
        except ValueError as e:
            print(f"beamsense: {e}", file=sys.stderr)
            return 2
        return reproduce(args.studies, out=args.out, workers=args.workers, trials=args.trials)
    return 2


if __name__ == "__main__":
    sys.exit(main())
