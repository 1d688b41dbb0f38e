"""Force feedback (paper sections 2.4-2.7; docs/strategies.md): sense, estimate, plan, then track.

Phases, measured from the first contact t_c:

1. until t_c: feedforward pushing (v_X held, roll and pitch passive);
2. sensing (``sim.strategies.stiffness_sensing``): the total contact force at ``sensing.rate_hz``
   for T_s, or, with the adaptive window, until each beam has been pushed; then eq 5 gives k-hat;
3. until t_s = t_c + Delta_t (the sensorimotor delay): still pushing, as the paper's robot does;
4. at t_s, planning (:func:`plan_traversal`): the PE landscape with k-hat, A* from the current
   state and engagement (``planner.astar``), the reference q_d(t) timed by arc length at v_X with
   in-place turns at ``control.turn_rate_deg_s`` (``planner.reference``). With
   ``control.plan_damping`` the edge costs add the beams' damping at the reference's pace and a
   price on backing off (``planner.graph.build_problem``);
5. control: with ``control.tracker = "eq7"``, the paper's tracking of the plan with eq 7
   (``sim.strategies.plan_tracking``; after the path's end the reference holds level and v_X);
   with ``"refined"`` (default), first a dynamics-aware refinement in a model with k-hat
   (``sim.strategies.refinement``), which keeps eq 7 tracking unless it finds a cheaper way.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.astar import plan_path
from planner.cache import cached_critical_stiffness, cached_geometry_grid
from planner.landscape import build_landscape
from planner.params import FORWARD_SPEED, BeamParams, BodyParams, Geometry
from planner.plan import Plan
from planner.reference import Reference, plan_reference
from sim.config import ControlConfig, RunConfig, plan_pace
from sim.protocol import STUCK_WINDOW
from sim.sensing import Observation
from sim.strategies.base import PUSH, Command, Strategy, StrategyReport
from sim.strategies.plan_tracking import PlanTracker
from sim.strategies.refinement import Refinement, TrackerStrategy, executed_mode, refine
from sim.strategies.stiffness_sensing import StiffnessSensing

ENGAGED_THETA = math.radians(1.0)  # a beam deflected more than this counts as engaged at t_s
MIN_TURN_IN_PLACE = math.radians(10.0)  # shorter in-place turns are taken while moving on


def plan_traversal(
    obs: Observation,
    *,
    k_hat: tuple[float, float],
    body: BodyParams,
    beams: BeamParams,
    control: ControlConfig,
) -> tuple[Plan, Reference]:
    """Phase 4: A* on the landscape of ``k_hat`` from the observed state, and its reference.

    A stiffness never sensed (NaN) plans as no spring at all: nothing to plan around, so the
    body keeps moving forward."""
    k1, k2 = k_hat
    if math.isnan(k1):
        k1 = k2 = 0.0
    grid = cached_geometry_grid(Geometry(body=body, beams=beams))
    landscape = build_landscape(grid, k1=max(k1, 0.0), k2=max(k2, 0.0))
    engaged = (bool(obs.theta[0] > ENGAGED_THETA), bool(obs.theta[1] > ENGAGED_THETA))
    x = float(np.clip(obs.x, grid.grid.x[0], grid.grid.x[-1]))
    plan = plan_path(
        landscape,
        x=x,
        alpha=obs.roll,
        beta=obs.pitch,
        engaged=engaged,
        pace=plan_pace(control),
    )
    turn_rate = math.radians(control.turn_rate_deg_s)
    reference = plan_reference(
        plan,
        t_start=obs.t,
        x_start=obs.x,
        length_per_radian=FORWARD_SPEED / turn_rate,
        min_turn_in_place=MIN_TURN_IN_PLACE,
        max_turn_rate=turn_rate,
    )
    return plan, reference


@dataclass
class ForceFeedback(Strategy):
    config: RunConfig
    body: BodyParams
    beams: BeamParams
    name: str = "force_feedback"
    sensing: StiffnessSensing = field(init=False)
    plan: Plan | None = None
    plan_wall_s: float | None = None
    executor: Strategy | None = None  # what runs from control start: eq 7 tracking or refined
    refinement: Refinement | None = None
    control_start_t: float | None = None
    track: deque[tuple[float, float]] = field(default_factory=deque)  # (t, X) to control start
    # k0 of the cost the plan is made on (N m/rad), for the classification; None: no crossing
    critical_k0: float | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.sensing = StiffnessSensing(config=self.config, body=self.body, beams=self.beams)
        # What the run reads from the planner cache, read now (or waited for, or built): on a
        # cold cache the wait is then at the run's start, not a stall in its middle that a
        # realtime run would fall behind the clock for.
        geometry = Geometry(body=self.body, beams=self.beams)
        cached_geometry_grid(geometry)
        with contextlib.suppress(ValueError):  # no crossing for these beams: the report says so
            pace = plan_pace(self.config.control)
            self.critical_k0 = cached_critical_stiffness(geometry, pace=pace).numeric

    def control(self, obs: Observation) -> Command:
        executor = self.executor
        if executor is not None and self.sensing.estimate is not None:
            return executor.control(obs)  # control has started and nothing is left to sense
        if executor is None:
            self._remember(obs)
        t_c = obs.first_contact_t
        if t_c is None:
            return PUSH
        self.sensing.update(obs.sensor, obs.t, final=False)
        if obs.t < t_c + self.config.control.sensorimotor_delay_s - 1e-9:
            return PUSH
        if self.executor is None:
            self.sensing.update(obs.sensor, obs.t, final=True)
            self._start_control(obs)
        assert self.executor is not None
        return self.executor.control(obs)

    def _remember(self, obs: Observation) -> None:
        """The body's X over the last stuck window: the internal model's run judges being
        stuck on the same window as the real run does."""
        self.track.append((obs.t, obs.x))
        while self.track[0][0] < obs.t - STUCK_WINDOW - 1e-9:
            self.track.popleft()

    def _start_control(self, obs: Observation) -> None:
        t0 = time.perf_counter()
        k_hat = self.sensing.stiffness_hat()
        self.plan, reference = plan_traversal(
            obs, k_hat=k_hat, body=self.body, beams=self.beams, control=self.config.control
        )
        self.plan_wall_s = time.perf_counter() - t0

        def make_tracker() -> PlanTracker:
            return PlanTracker(
                reference=reference,
                model=self.sensing.sample_contact,
                k_hat=k_hat,
                body=self.body,
                kp=self.config.control.kp,
            )

        control = self.config.control
        if control.tracker == "refined" and control.refine_budget > 0 and not math.isnan(k_hat[0]):
            self.refinement, self.executor = refine(
                obs,
                config=self.config,
                body=self.body,
                beams=self.beams,
                k_hat=k_hat,
                make_tracker=make_tracker,
                budget=control.refine_budget,
                track=tuple(self.track),
            )
        else:
            self.executor = TrackerStrategy(make_tracker())
        self.control_start_t = obs.t

    @property
    def tracker(self) -> PlanTracker | None:
        """The eq 7 tracker, where eq 7 tracking is what runs."""
        return self.executor.tracker if isinstance(self.executor, TrackerStrategy) else None

    def control_start(self) -> float | None:
        return self.control_start_t

    def deliberate_pause(self, t: float) -> bool:
        """True during the reference's in-place turns (X_d holds)."""
        return self.executor is not None and self.executor.deliberate_pause(t)

    # -- result --------------------------------------------------------------------------------
    def report(self) -> StrategyReport:
        sensing = self.sensing
        est: dict[str, Any] | None = None
        classification: dict[str, Any] | None = None
        if sensing.estimate is not None:
            rel = sensing.estimate.relative_error((self.beams.k1, self.beams.k2))
            est = {
                **sensing.estimate.as_dict(),
                "sensing_time_used_s": sensing.used_s,
                "estimated_at_s": sensing.estimated_at,
                "relative_error": [None if math.isnan(e) else float(e) for e in rel],
            }
            k_crit = self.critical_k0
            if k_crit is not None:
                khat = sensing.stiffness_hat()
                classification = {
                    f"beam{i + 1}": ("stiff" if khat[i] > k_crit else "flimsy")
                    for i in range(2)
                    if not math.isnan(khat[i])
                }
                classification["critical_stiffness"] = k_crit
        extras: dict[str, Any] = {
            "control_start_s": self.control_start_t,
            "plan_wall_s": self.plan_wall_s,
        }
        error = None if self.tracker is None else self.tracker.tracking_error()
        if error is not None:
            extras["tracking_error"] = error
        if self.refinement is not None:
            extras["refinement"] = self.refinement.to_dict()
        plan_mode = None if self.plan is None else self.plan.mode
        return StrategyReport(
            mode=plan_mode if self.executor is None else executed_mode(self.executor, plan_mode),
            estimate=est,
            classification=classification,
            plan=None if self.plan is None else self.plan.to_dict(),
            extras=extras,
        )
