"""Registry of strategies by name; each factory takes (config, world)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sim.config import RunConfig
from sim.strategies.base import Command, Strategy
from sim.strategies.push import Push


def _push(config: RunConfig, world: Any) -> Strategy:
    return Push(name=config.strategy)


FACTORIES: dict[str, Callable[[RunConfig, Any], Strategy]] = {
    "push": _push,
    "push_limited": _push,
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
