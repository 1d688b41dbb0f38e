"""Callbacks a caller (the CLI, a worker, the viewer) can hand to the run loop."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Literal, get_args

from planner.cache import reporting

Phase = Literal["simulating", "waiting_for_cache", "building_cache"]
SIMULATING: Phase = "simulating"
WAITING_FOR_CACHE: Phase = "waiting_for_cache"
BUILDING_CACHE: Phase = "building_cache"
PHASES: tuple[Phase, ...] = get_args(Phase)


class RunCancelled(Exception):
    """Raised out of the run loop when ``RunHooks.cancelled`` returns True."""


@dataclass(frozen=True)
class RunHooks:
    """All optional. The loop calls ``progress(t, fraction)`` and polls ``cancelled`` about
    every 0.1 s of simulated time: ``t`` the simulated time reached (s), ``fraction`` how far
    the body is along the traversal, from its start (0) to past the beams (1), which says how
    much is left far better than ``t`` against the time limit. ``frame`` receives each recorded
    sample as a dict of scalars and 3-lists (the same names as the result series) for live
    viewing.

    ``phase(name, message)`` is called when the run stops simulating for the planner cache
    (a force-feedback run's geometry grid and critical stiffness, seconds each when missing):
    ``WAITING_FOR_CACHE`` while another process builds what it needs (the message names it
    and who builds it), ``BUILDING_CACHE`` while it builds it itself, then ``SIMULATING`` with
    no message when it goes on. On a warm cache it is never called. Without it such a wait
    looks like a hung run: the progress stands still.
    """

    progress: Callable[[float, float], None] | None = None
    cancelled: Callable[[], bool] | None = None
    frame: Callable[[dict[str, Any]], None] | None = None
    phase: Callable[[Phase, str | None], None] | None = None


def cache_message(activity: str, what: str, builder: str | None) -> str:
    """What a run's progress says while it waits for (or builds) the planner cache."""
    if activity == "waiting":
        return f"waiting for the planner cache ({what}, built by {builder or 'another process'})"
    return f"building the planner cache: {what}"


@contextlib.contextmanager
def reporting_cache_phases(hooks: RunHooks | None) -> Iterator[None]:
    """Within the block, the planner cache's waits and builds reach ``hooks.phase``."""
    phase = None if hooks is None else hooks.phase
    if phase is None:
        yield
        return

    def report(activity: str | None, what: str, builder: str | None) -> None:
        if activity is None:
            phase(SIMULATING, None)
        else:
            name = WAITING_FOR_CACHE if activity == "waiting" else BUILDING_CACHE
            phase(name, cache_message(activity, what, builder))

    with reporting(report):
        yield
