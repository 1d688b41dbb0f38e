"""Callbacks a caller (the CLI, a worker, the viewer) can hand to the run loop."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


class RunCancelled(Exception):
    """Raised out of the run loop when ``RunHooks.cancelled`` returns True."""


@dataclass(frozen=True)
class RunHooks:
    """All optional. The loop calls ``progress(t, fraction)`` and polls ``cancelled`` about
    every 0.1 s of simulated time: ``t`` the simulated time reached (s), ``fraction`` how far
    the body is along the traversal, from its start (0) to past the beams (1), which says how
    much is left far better than ``t`` against the time limit. ``frame`` receives each recorded
    sample as a dict of scalars and 3-lists (the same names as the result series) for live
    viewing."""

    progress: Callable[[float, float], None] | None = None
    cancelled: Callable[[], bool] | None = None
    frame: Callable[[dict[str, Any]], None] | None = None
