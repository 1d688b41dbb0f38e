from __future__ import annotations

import pytest

from sim.config import BeamsConfig, RunConfig
from sim.run import simulate

FLIMSY, STIFF = 0.01, 0.2


def beams(k: float) -> BeamsConfig:
    return BeamsConfig(k1=k, k2=k)


@pytest.fixture(scope="session")
def baseline_runs():
    """The four baseline runs of paper section 3.1.1-3.1.2, simulated once per session."""
    runs = {}
    for strategy in ("push", "push_limited"):
        for name, k in (("flimsy", FLIMSY), ("stiff", STIFF)):
            runs[strategy, name] = simulate(RunConfig(strategy=strategy, beams=beams(k)))
    return runs


@pytest.fixture(scope="session")
def avoid_runs():
    """Obstacle avoidance on flimsy and stiff beams, simulated once per session."""
    return {
        name: simulate(RunConfig(strategy="avoid", beams=beams(k)))
        for name, k in (("flimsy", FLIMSY), ("stiff", STIFF))
    }
