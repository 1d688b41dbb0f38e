"""Diff two reproductions' report.json, ignoring what depends on the machine and its load (wall
and solve times, worker count, environment), to show a change left every number as it was.

    python -m sim.reproduce.compare BASELINE/report.json AFTER/report.json [--ulps N]

Numbers compare exactly unless ``--ulps`` allows that many units in the last place. Keys only in
the newer report are listed as additions; the exit status is 1 if anything changed or was
removed (or, with ``--strict``, added).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# Keys whose values are timings or describe the machine, wherever they occur.
TIMING_KEYS = frozenset({"wall_s", "solve_s", "plan_wall_s", "search_s"})
MACHINE_KEYS = frozenset({"workers", "environment"})
IGNORED_KEYS = TIMING_KEYS | MACHINE_KEYS
UNORDERED_KEYS = frozenset({"plots"})  # file names; the order they were drawn in is immaterial


@dataclass(frozen=True)
class Difference:
    path: str  # e.g. results.table4[3].energy.total_mj
    kind: str  # "changed", "removed" (only in the old), "added" (only in the new)
    old: Any = None
    new: Any = None

    def __str__(self) -> str:
        if self.kind == "changed":
            return f"{self.path}: {_short(self.old)} -> {_short(self.new)}"
        return (
            f"{self.path}: {self.kind} {_short(self.old if self.kind == 'removed' else self.new)}"
        )


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def ulps_apart(a: float, b: float) -> float:
    """How many representable doubles lie between ``a`` and ``b`` (inf if either is not
    finite and they differ)."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / math.ulp(max(abs(a), abs(b)))


def diff(
    old: Any,
    new: Any,
    *,
    ulps: float = 0,
    ignored: frozenset[str] = IGNORED_KEYS,
    path: str = "",
) -> Iterator[Difference]:
    """Every difference between two parsed JSON values, depth first."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in old.keys() | new.keys():
            if key in ignored:
                continue
            where = f"{path}.{key}" if path else str(key)
            if key not in new:
                yield Difference(where, "removed", old=old[key])
            elif key not in old:
                yield Difference(where, "added", new=new[key])
            elif key in UNORDERED_KEYS and isinstance(old[key], list):
                if sorted(map(str, old[key])) != sorted(map(str, new[key])):
                    yield Difference(where, "changed", old[key], new[key])
            else:
                yield from diff(old[key], new[key], ulps=ulps, ignored=ignored, path=where)
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            yield Difference(f"{path} (length)", "changed", len(old), len(new))
        for i, (a, b) in enumerate(zip(old, new, strict=False)):
            yield from diff(a, b, ulps=ulps, ignored=ignored, path=f"{path}[{i}]")
    elif _number(old) and _number(new):
        if ulps_apart(float(old), float(new)) > ulps:
            yield Difference(path, "changed", old, new)
    elif old != new or type(old) is not type(new):
        yield Difference(path, "changed", old, new)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def compare_files(old: Path, new: Path, *, ulps: float = 0) -> list[Difference]:
    return list(diff(_load(old), _load(new), ulps=ulps))


def _load(path: Path) -> Any:
    return json.loads((path / "report.json" if path.is_dir() else path).read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.reproduce.compare", description=__doc__)
    parser.add_argument("old", type=Path, help="the baseline report.json (or its folder)")
    parser.add_argument("new", type=Path, help="the report.json to check (or its folder)")
    parser.add_argument("--ulps", type=float, default=0, help="float tolerance, in last places")
    parser.add_argument("--strict", action="store_true", help="additions count as differences")
    args = parser.parse_args(argv)
    found = compare_files(args.old, args.new, ulps=args.ulps)
    added = [d for d in found if d.kind == "added"]
    other = [d for d in found if d.kind != "added"]
    for d in other + added:
        print(d)
    ignored = ", ".join(sorted(IGNORED_KEYS))
    print(
        f"{len(other)} changed or removed, {len(added)} added (ignoring {ignored})",
        file=sys.stderr,
    )
    return 1 if other or (args.strict and added) else 0


if __name__ == "__main__":
    sys.exit(main())
