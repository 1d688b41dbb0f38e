"""Registry of strategies by name; each factory takes (config, world)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sim.config import RunConfig
from sim.strategies.base import Command, Strategy
from sim.strategies.push import Push


def _push(config: RunConfig, world: Any) -> Strategy:
    return Push(name=config.strategy)


def _force_feedback(config: RunConfig, world: Any) -> Strategy:
    from sim.strategies.force_feedback import ForceFeedback

    return ForceFeedback(config=config, body=world.body, beams=world.beams)


def _avoid(config: RunConfig, world: Any) -> Strategy:
    from planner.avoidance import avoidance_plan
    from planner.params import Geometry
    from sim.strategies.avoid import Avoid

    plan = avoidance_plan(geometry=Geometry(body=world.body, beams=world.beams))
    return Avoid(plan=plan, body=world.body, kp=config.control.kp)


FACTORIES: dict[str, Callable[[RunConfig, Any], Strategy]] = {
    "push": _push,
    "push_limited": _push,
    "avoid": _avoid,
    "force_feedback": _force_feedback,
}


def make_strategy(config: RunConfig, world: Any) -> Strategy:
    try:
        factory = FACTORIES[config.strategy]
    except KeyError:
        raise ValueError(
            f"unknown strategy {config.strategy!r}; valid: {sorted(FACTORIES)}"
        ) from None
    return factory(config, world)


__all__ = ["Command", "Strategy", "make_strategy", "FACTORIES"]
