"""Force feedback's refined control (docs/strategies.md, docs/optimal.md): a dynamics-aware
refinement of the plan at control start.

The robot builds an internal model: the run's world with the *estimated* stiffness, started from
the state it senses (pose, rates, beam angles and rates; the true k is not used). In it, it
predicts what tracking the A* plan with eq 7 would spend from now on, and searches the trajectory
optimiser's controller families (``sim.optimal``) for a cheaper way through, warm-started from
that prediction and from the shapes the optimum takes, for ``control.refine_budget`` simulated
traversals. It then does the cheapest predicted: the eq 7 tracking, or the family controller, the
latter still closing its loops on the real body (the X servo and the attitude PD), since the
model's k is only an estimate.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.params import BeamParams, BodyParams, Geometry
from sim.config import BOUNDS, RunConfig
from sim.loop import LoopStart, run_strategy
from sim.optimal.search import (
    Candidate,
    Evaluator,
    Motion,
    best_confirmed,
    cost_of,
    family_controller,
    search_families,
)
from sim.sensing import Observation
from sim.strategies.base import Command, Strategy, StrategyReport
from sim.strategies.plan_tracking import PlanTracker

PREDICTION_RECORD_HZ = 500.0  # the eq 7 prediction's series seed the families' fit


@dataclass
class TrackerStrategy(Strategy):
    """A plan tracker as a strategy of the loop (for the internal model and for execution)."""

    tracker: PlanTracker
    name: str = "eq7"

    def control(self, obs: Observation) -> Command:
        return self.tracker.command(obs)

    def deliberate_pause(self, t: float) -> bool:
        return self.tracker.turning_in_place(t)


@dataclass(frozen=True)
class Refinement:
    """What the refinement predicted and chose; energies in mJ from control start."""

    chosen: str  # "eq 7 plan", or the family candidate's source
    predicted_mj: float  # of the chosen
    eq7_predicted_mj: float  # of tracking the plan with eq 7
    eq7_outcome: str  # predicted outcome of tracking the plan
    evaluations: int
    wall_s: float
    k_model: tuple[float, float]  # the stiffness of the internal model

    def to_dict(self) -> dict[str, Any]:
        return {
            "chosen": self.chosen,
            "predicted_mj": self.predicted_mj,
            "eq7_predicted_mj": self.eq7_predicted_mj,
            "eq7_outcome": self.eq7_outcome,
            "evaluations": self.evaluations,
            "wall_s": self.wall_s,
            "k_model": list(self.k_model),
        }


def sensed_start(obs: Observation, track: tuple[tuple[float, float], ...] = ()) -> LoopStart:
    """The internal model's start: the state the robot senses at control start, and its recent
    X ``track`` (a candidate that would stall on the real body must stall in the model too)."""
    return LoopStart(
        t=obs.t,
        qpos=np.concatenate([obs.q, obs.theta]),
        qvel=np.concatenate([obs.qd, obs.omega]),
        first_contact_t=obs.first_contact_t,
        x_history=track,
    )


def model_config(config: RunConfig, k_hat: tuple[float, float]) -> RunConfig:
    """``config`` with the estimated stiffness (within the config's bounds) for the internal
    model; the candidates' world is the optimiser's (limits as ``control.limits`` says)."""
    low, high = BOUNDS["beams.k1"]
    k1, k2 = (min(max(k, low), high) for k in k_hat)
    return config.replace(**{"strategy": "optimal", "beams.k1": k1, "beams.k2": k2})


def refine(
    obs: Observation,
    *,
    config: RunConfig,
    body: BodyParams,
    beams: BeamParams,
    k_hat: tuple[float, float],
    make_tracker: Callable[[], PlanTracker],
    budget: int,
    track: tuple[tuple[float, float], ...] = (),
) -> tuple[Refinement, Strategy]:
    """The refinement at control start (module docstring): what it predicted, and the controller
    to run from now on. ``make_tracker`` gives a fresh eq 7 tracker of the plan; ``track`` is the
    body's recent (t, X), for the model's stuck criterion. Every family is searched, whatever
    the plan's mode: the plan weighed the modes quasi-statically, and on flimsy beams at a wide
    gap a lean through costs less than the slow push of the pitch mode."""
    t0 = time.perf_counter()
    hat = model_config(config, k_hat)
    start = sensed_start(obs, track)
    evaluate = Evaluator(hat, "after_sensing", start=start)
    assert evaluate.context is not None  # a start state: evaluated in this process
    world = evaluate.context.world
    prediction = run_strategy(
        hat.replace(record_hz=PREDICTION_RECORD_HZ),
        TrackerStrategy(make_tracker()),
        world=world,
        start=start,
    )
    eq7_cost = cost_of(prediction)
    found, _ = search_families(
        evaluate,
        problem="after_sensing",
        motions=[Motion("the eq 7 plan", prediction, obs.t)],
        geometry=Geometry(body=body, beams=beams),
        budget=budget,
        rng=np.random.default_rng(config.seed),
        random_starts=0,
    )
    feasible = [c for c in found if c.feasible]
    best: Candidate | None = best_confirmed(feasible, evaluate.context) if feasible else None
    use_family = best is not None and (prediction.outcome != "traversed" or best.cost_mj < eq7_cost)
    if use_family:
        assert best is not None and best.family is not None
        controller: Strategy = family_controller(
            config, world, best.family, best.theta, "after_sensing"
        )
        chosen, predicted = best.source, best.energy_mj
    else:
        controller = TrackerStrategy(make_tracker())
        chosen, predicted = "eq 7 plan", prediction.energy.total_mj
    refinement = Refinement(
        chosen=chosen,
        predicted_mj=predicted,
        eq7_predicted_mj=prediction.energy.total_mj,
        eq7_outcome=prediction.outcome,
        evaluations=1 + evaluate.count,
        wall_s=time.perf_counter() - t0,
        k_model=(hat.beams.k1, hat.beams.k2),
    )
    return refinement, controller


def executed_mode(controller: Strategy, plan_mode: str | None) -> str | None:
    """The locomotor mode of what was run: the plan's for eq 7 tracking, else the family
    controller's own (by the peak roll it reached)."""
    if isinstance(controller, TrackerStrategy):
        return plan_mode
    report: StrategyReport = controller.report()
    return report.mode
