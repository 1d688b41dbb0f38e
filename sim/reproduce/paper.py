"""The paper's printed values (``sim/data/paper_values.json``), for display beside ours only:
no verdict or figure of ours is computed from them."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any


@dataclass(frozen=True)
class PaperEstimationRow:
    """One column of the paper's tables 1-3: k-hat (N m/rad) and relative error (%) per beam,
    None where the printed table is illegible."""

    k1: float | None
    e1_pct: float | None
    k2: float | None
    e2_pct: float | None


@dataclass(frozen=True)
class PaperFigure:
    """A figure printed in the text: a value (or a [low, high] range) and a bound such as "<"."""

    value: float | tuple[float, float] | None
    bound: str = ""

    def text(self, unit: str) -> str:
        """The bound, the value (a range as "low to high") and ``unit``; a dash where the paper
        gives none."""
        if self.value is None:
            return "—"
        value = self.value
        shown = f"{value[0]:g} to {value[1]:g}" if isinstance(value, tuple) else f"{value:g}"
        return f"{self.bound} {shown} {unit}" if self.bound else f"{shown} {unit}"


@dataclass(frozen=True)
class PaperValues:
    """Typed access to the JSON; ``raw`` is the file as read, stored again in report.json."""

    raw: Mapping[str, Any]

    def estimation_row(self, table: str, key: str, value: float) -> PaperEstimationRow | None:
        """The row of ``table`` (table1..table3) whose ``key`` equals ``value``, if printed."""
        for row in self.raw.get(table, {}).get("rows", []):
            if row[key] == value:
                return PaperEstimationRow(row["k1"], row["e1_pct"], row["k2"], row["e2_pct"])
        return None

    def table4(self, strategy: str, beams: str) -> float | None:
        """Table 4's energy (mJ) for ``strategy`` on ``beams``; None where the paper reports a
        failure (or does not list the strategy)."""
        for row in self.raw.get("table4", {}).get("rows", []):
            if row["strategy"] == strategy:
                value = row.get(beams)
                return None if value is None else float(value)
        return None

    def section_3_1(self, name: str) -> PaperFigure:
        """A figure of section 3.1, e.g. ``push_stiff_energy_mj``."""
        entry = self.raw.get("section_3_1", {}).get(name, {})
        value = entry.get("value")
        if isinstance(value, list):
            low, high = value
            value = (float(low), float(high))
        return PaperFigure(value, entry.get("bound", ""))

    @property
    def k0(self) -> float | None:
        """The printed critical stiffness, N m/rad."""
        value = self.raw.get("k0", {}).get("value")
        return None if value is None else float(value)

    @property
    def fig6_bound_pct(self) -> float | None:
        """The bound the paper states for figure 6's mean error, %."""
        value = self.raw.get("fig6", {}).get("bound_pct")
        return None if value is None else float(value)


def paper_values() -> PaperValues:
    text = resources.files("sim").joinpath("data/paper_values.json").read_text()
    return PaperValues(json.loads(text))
