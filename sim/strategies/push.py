"""Feedforward pushing (paper sections 3.1.1-3.1.2): hold v_X, roll and pitch passive.

``push`` has unbounded force; ``push_limited`` is the same strategy in a world whose X actuator is
clamped to |F_X| <= 1 N (``sim.world.force_limited``), which is why it is stuck in front of stiff
beams."""

from __future__ import annotations

from dataclasses import dataclass

from sim.sensing import Observation
from sim.strategies.base import PUSH, Command, Strategy


@dataclass
class Push(Strategy):
    name: str = "push"
    constant = PUSH  # open loop: the loop skips observing it

    def control(self, obs: Observation) -> Command:
        return PUSH
