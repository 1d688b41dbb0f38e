"""The ``optimal`` strategy (docs/optimal.md): the trajectory optimiser's best traversal of the
run's own config, run through the normal loop like any strategy, so its result JSON, energy by
actuator and phase, viewer replay and sweeps work alike. The optimum is computed once per config
and kept on disk (:mod:`sim.optimal.store`); the run then replays it, with the same energy."""

from __future__ import annotations

from dataclasses import dataclass

from sim.optimal.search import Optimum
from sim.sensing import Observation
from sim.strategies.base import Command, Strategy, StrategyReport


@dataclass
class Optimal(Strategy):
    """Plays ``inner``, the best candidate of ``optimum`` (a family controller, or a strategy
    of the registry when none of the families beat it)."""

    optimum: Optimum
    inner: Strategy
    name: str = "optimal"

    def control(self, obs: Observation) -> Command:
        return self.inner.control(obs)

    def control_start(self) -> float | None:
        return self.inner.control_start()

    def deliberate_pause(self, t: float) -> bool:
        return self.inner.deliberate_pause(t)

    def report(self) -> StrategyReport:
        inner = self.inner.report()
        return StrategyReport(
            mode=inner.mode,
            estimate=inner.estimate,
            classification=inner.classification,
            plan=inner.plan,
            extras={**inner.extras, "optimal": self.optimum.to_dict()},
        )
