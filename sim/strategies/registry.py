"""The registry of strategies by name (docs/strategies.md); each factory takes (config, world)."""

from __future__ import annotations

from collections.abc import Callable

from planner.avoidance import avoidance_plan
from planner.params import Geometry
from sim.config import STRATEGIES, FieldConfig, RunConfig
from sim.field import field_rows, row_config
from sim.optimal.search import Optimum, family_controller, optimise
from sim.optimal.store import load_optimum, store_optimum
from sim.strategies.avoid import Avoid
from sim.strategies.base import Strategy
from sim.strategies.field import RowByRow
from sim.strategies.force_feedback import ForceFeedback
from sim.strategies.optimal import Optimal
from sim.strategies.push import Push
from sim.world import World, build_world


def _push(config: RunConfig, world: World) -> Strategy:
    return Push(name=config.strategy)


def _avoid(config: RunConfig, world: World) -> Strategy:
    plan = avoidance_plan(geometry=Geometry(body=world.body, beams=world.beams))
    return Avoid(plan=plan, body=world.body, kp=config.control.kp)


def _force_feedback(config: RunConfig, world: World) -> Strategy:
    return ForceFeedback(config=config, body=world.body, beams=world.beams)


def _optimal(config: RunConfig, world: World) -> Strategy:
    """The optimum of ``config`` (computed on first use, then read from disk) and its player."""
    optimum = load_optimum(config)
    if optimum is None:
        optimum = optimise(config, make_strategy=make_strategy)
        store_optimum(config, optimum)
    return optimal_player(config, world, optimum)


def optimal_player(config: RunConfig, world: World, optimum: Optimum) -> Strategy:
    """The ``optimal`` strategy playing ``optimum``: its winning controller or strategy."""
    best = optimum.best
    if best.strategy is not None:
        settings = {} if best.tracker is None else {"control.tracker": best.tracker}
        inner = make_strategy(config.replace(strategy=best.strategy, **settings), world)
    else:
        assert best.family is not None
        inner = family_controller(config, world, best.family, best.theta, optimum.problem)
    return Optimal(optimum=optimum, inner=inner)


FACTORIES: dict[str, Callable[[RunConfig, World], Strategy]] = {
    "push": _push,
    "push_limited": _push,
    "avoid": _avoid,
    "force_feedback": _force_feedback,
    "optimal": _optimal,
}
if set(FACTORIES) != set(STRATEGIES):
    raise RuntimeError(f"strategies {sorted(STRATEGIES)} and factories {sorted(FACTORIES)} differ")


def make_strategy(config: RunConfig, world: World) -> Strategy:
    """The config's strategy on ``world``; on a field of several rows, row by row
    (:class:`sim.strategies.field.RowByRow`), each row's made from its one-row config."""
    try:
        factory = FACTORIES[config.strategy]
    except KeyError:
        raise ValueError(
            f"unknown strategy {config.strategy!r}; valid: {sorted(FACTORIES)}"
        ) from None
    rows = field_rows(config)
    if world.n_rows == 1:  # a one-row field is the paper's run of that row
        return factory(
            config if config.field == FieldConfig() else row_config(config, rows[0]), world
        )

    def make_row(r: int) -> Strategy:
        one_row = row_config(config, rows[r])
        return factory(one_row, build_world(one_row, world.body))

    return RowByRow(make_row=make_row, name=config.strategy)
