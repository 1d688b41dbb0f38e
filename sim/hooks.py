"""Callbacks a caller (the CLI, a worker, the viewer) can hand to the run loop."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


class RunCancelled(Exception):
    """Raised out of the run loop when ``RunHooks.cancelled`` returns True."""


@dataclass(frozen=True)
class RunHooks:
    """All optional. The loop calls ``progress`` and polls ``cancelled`` about every 0.1 s of
    simulated time; ``frame`` receives each recorded sample as a dict of scalars and 3-lists
    (the same names as the result series) for live viewing."""

    progress: Callable[[float], None] | None = None  # simulated time reached, s
    cancelled: Callable[[], bool] | None = None
    frame: Callable[[dict[str, Any]], None] | None = None
