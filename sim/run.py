"""``simulate``: one traversal of a run config, the entry point of the CLI, the workers and the
studies. It builds the world, makes the config's strategy from the registry and runs the one loop
(:mod:`sim.loop`; docs/architecture.md)."""

from __future__ import annotations

import time

from sim.config import RunConfig, validate
from sim.hooks import RunHooks, reporting_cache_phases
from sim.loop import run_strategy
from sim.result import RunResult
from sim.strategies.base import Strategy
from sim.strategies.registry import make_strategy
from sim.world import World, build_world


def simulate(
    config: RunConfig,
    *,
    hooks: RunHooks | None = None,
    strategy: Strategy | None = None,
    world: World | None = None,
) -> RunResult:
    """Run one traversal (the protocol of docs/model.md) and return its result.

    ``strategy`` overrides the one named in the config (for tests and experiments); ``world``
    reuses a world built from ``config`` (:func:`sim.world.build_world`) instead of compiling
    it again. Raises :class:`sim.hooks.RunCancelled` when ``hooks.cancelled()`` turns true; a
    diverging simulation does not raise but ends with outcome ``failed`` and the reason.
    A wait for (or build of) the planner cache reaches ``hooks.phase``.
    """
    wall_start = time.perf_counter()
    validate(config)
    with reporting_cache_phases(hooks):
        world = world or build_world(config)
        strategy = strategy or make_strategy(config, world)
        return run_strategy(config, strategy, world=world, hooks=hooks, wall_start=wall_start)
