"""The moments of a run the viewer marks on its time slider and plots: first contact, the
stiffness estimate and control start, read from the stored result (docs/strategies.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Moment:
    """A named instant of a run, simulated seconds."""

    label: str
    t_s: float


def run_moments(result: dict[str, Any] | None) -> tuple[Moment, ...]:
    """First contact (``summary.first_contact_s``), the estimate (``estimate.estimated_at_s``)
    and control start (``extras.control_start_s``), in time order; a moment the run did not
    reach (no contact, no estimate, a strategy without a control phase) is left out."""
    if not result:
        return ()
    found = (
        ("first contact", (result.get("summary") or {}).get("first_contact_s")),
        ("estimate", (result.get("estimate") or {}).get("estimated_at_s")),
        ("control start", (result.get("extras") or {}).get("control_start_s")),
    )
    moments = [
        Moment(label, float(t))
        for label, t in found
        if isinstance(t, int | float) and math.isfinite(t)
    ]
    return tuple(sorted(moments, key=lambda m: m.t_s))
