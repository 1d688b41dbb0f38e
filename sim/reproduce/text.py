"""How the report and the claims' evidence print numbers: a missing or NaN value as a dash (in
tables) or "n/a" (in sentences), never as "nan"."""

from __future__ import annotations

import math
from collections.abc import Sequence


def missing(value: object) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def fmt(value: object, digits: int = 3) -> str:
    """A table cell: floats to ``digits`` decimals, anything else as it prints."""
    if missing(value):
        return "—"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def mj(value: float | None) -> str:
    """An energy in a sentence: one decimal and the unit."""
    return "n/a" if missing(value) else f"{value:.1f} mJ"


def and_list(items: Sequence[object]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    words = [str(i) for i in items]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
