"""The trajectory optimiser and the strategies built on it (docs/optimal.md): the optimum is
feasible, never costs more than a strategy in the same conditions, replays through the normal run
loop with its own energy, is the same for the same config, and is kept on disk."""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from functools import partial
from multiprocessing import get_context

import numpy as np
import pytest

from planner.avoidance import clearance_roll, slice_clearance_roll
from planner.params import Geometry
from sim.config import RunConfig
from sim.loop import LoopStart, run_strategy
from sim.optimal.families import FAMILIES, FamilySpec, profile_from_motion
from sim.optimal.search import _clearance_profile, family_controller, optimise
from sim.optimal.store import load_optimum, optimum_path, store_optimum
from sim.protocol import FORCE_LIMIT, STUCK_WINDOW, TORQUE_LIMIT
from sim.run import simulate
from sim.sensing import Observation
from sim.strategies.base import Command, Strategy
from sim.strategies.refinement import sensed_start
from sim.strategies.registry import make_strategy
from sim.world import beam_params, build_world

BUDGET = 20  # candidates per optimisation: enough to move off the strategies, cheap to run
REFINE = 6  # force feedback's refinement budget inside these tests


def _config(k: float, problem: str, *, gap: float = 0.138) -> RunConfig:
    return RunConfig.from_dict(
        {
            "strategy": "optimal",
            "beams": {"k1": k, "k2": k, "gap": gap},
            "control": {"refine_budget": REFINE},
            "optimal": {"problem": problem, "budget": BUDGET},
        }
    )


CONDITIONS = [(k, problem) for k in (0.01, 0.2) for problem in ("free", "after_sensing")]


@pytest.fixture(scope="module")
def optima():
    """Two at a time, each in its own process (the determinism test computes one again here)."""
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        found = pool.map(
            partial(optimise, make_strategy=make_strategy), [_config(*c) for c in CONDITIONS]
        )
        return dict(zip(CONDITIONS, found, strict=True))


@pytest.mark.slow
@pytest.mark.parametrize("condition", CONDITIONS, ids=lambda c: f"k={c[0]}-{c[1]}")
def test_the_optimum_costs_no_more_than_the_strategies(optima, condition):
    """Each strategy is run here on its own (not read from the optimiser's incumbents): the free
    optimum beats push (limited), avoid and force feedback with either tracker; the
    after-sensing optimum beats force feedback."""
    k, problem = condition
    optimum = optima[condition]
    assert optimum.best.feasible and optimum.best.outcome == "traversed"
    base = _config(k, problem)
    rivals = ["force_feedback"] + (["push_limited", "avoid"] if problem == "free" else [])
    for name in rivals:
        trackers = ("eq7", "refined") if name == "force_feedback" else ("eq7",)
        for tracker in trackers:
            run = simulate(base.replace(**{"strategy": name, "control.tracker": tracker}))
            if run.outcome == "traversed":
                assert optimum.energy_mj <= run.energy.total_mj + 1e-9, (name, tracker)


@pytest.mark.slow
@pytest.mark.parametrize("condition", CONDITIONS, ids=lambda c: f"k={c[0]}-{c[1]}")
def test_the_optimum_replays_with_its_energy_within_the_limits(optima, condition):
    config = _config(*condition).replace(record_hz=500.0)

    store_optimum(config, optima[condition])
    run = simulate(config)
    assert run.outcome == "traversed"
    assert run.energy.total_mj == pytest.approx(optima[condition].energy_mj, rel=0.01)
    s = run.series
    assert np.max(np.abs(s["force_x_n"])) <= FORCE_LIMIT + 1e-12
    assert np.max(np.abs(s["torque_roll_nm"])) <= TORQUE_LIMIT + 1e-12
    assert np.max(np.abs(s["torque_pitch_nm"])) <= TORQUE_LIMIT + 1e-12
    assert run.extras["optimal"]["energy_mj"] == optima[condition].energy_mj


@pytest.mark.slow
def test_the_same_config_gives_the_same_answer(optima):
    again = optimise(_config(0.2, "free"), make_strategy=make_strategy)
    first = optima[(0.2, "free")]
    assert again.best == first.best
    assert again.convergence == first.convergence


@pytest.mark.slow
def test_the_optimum_is_kept_on_disk():
    config = _config(0.2, "free").replace(**{"optimal.budget": 16, "seed": 7})
    assert load_optimum(config) is None
    first = simulate(config)
    path = optimum_path(config)
    written = path.stat().st_mtime_ns
    second = simulate(config)
    assert path.stat().st_mtime_ns == written  # read, not computed again
    assert second.energy.total_mj == first.energy.total_mj
    assert load_optimum(config.replace(**{"beams.k1": 0.3})) is None  # another config, another key


def test_refined_force_feedback_saves_on_flimsy_beams_and_keeps_what_it_predicts():
    """The refinement (a search in a model with k-hat from control start) is taken only when it
    predicts a saving, and on flimsy beams it finds one: a slower push than eq 7's."""
    base = RunConfig.from_dict({"beams": {"k1": 0.01, "k2": 0.01}})
    eq7 = simulate(base.replace(**{"control.tracker": "eq7"}))
    refined = simulate(base.replace(**{"control.refine_budget": 12}))
    info = refined.extras["refinement"]
    assert info["predicted_mj"] <= info["eq7_predicted_mj"]
    assert refined.outcome == eq7.outcome == "traversed"
    assert refined.energy.total_mj < eq7.energy.total_mj
    spent = refined.energy.by_phase_mj["traversal"]
    assert spent == pytest.approx(info["predicted_mj"], rel=0.1)  # the model's k is an estimate
    assert info["k_model"][0] == pytest.approx(refined.estimate["k1"])


@dataclass
class _Snapshot(Strategy):
    """Runs ``inner`` and keeps the sensed state at ``at`` and the body's track until then."""

    inner: Strategy
    at: float
    start: LoopStart | None = None
    track: list[tuple[float, float]] = field(default_factory=list)

    def control(self, obs: Observation) -> Command:
        if self.start is None:
            self.track.append((obs.t, obs.x))
            if obs.t >= self.at:
                self.start = sensed_start(obs, tuple(self.track))
        return self.inner.control(obs)


def test_a_loop_started_mid_run_with_its_track_is_stuck_when_the_run_is():
    """The internal model judges being stuck on the same window as the run it started from: a
    limited push into stiff beams, restarted one second after contact with the body's track,
    stalls at the same time as the whole run; without the track, only a window later."""
    config = RunConfig.from_dict({"strategy": "push_limited", "beams": {"k1": 1.0, "k2": 1.0}})
    world = build_world(config)
    snapshot = _Snapshot(make_strategy(config, world), 2.5)
    whole = run_strategy(config, snapshot, world=world)
    assert whole.outcome == "stuck" and snapshot.start is not None
    tracked = run_strategy(config, make_strategy(config, world), world=world, start=snapshot.start)
    blind = run_strategy(
        config,
        make_strategy(config, world),
        world=world,
        start=replace(snapshot.start, x_history=()),
    )
    assert tracked.outcome == blind.outcome == "stuck"
    assert tracked.sim_time_s == pytest.approx(whole.sim_time_s, abs=0.01)
    assert blind.sim_time_s >= snapshot.start.t + STUCK_WINDOW - 0.01 > whole.sim_time_s


@pytest.mark.slow
def test_refined_force_feedback_traverses_very_stiff_beams_for_no_more_than_eq7():
    """On k = 1 (at the budget where it was seen) the refinement once chose a roll in place that passed in its model and stalled on
    the real body, whose stuck window began while it sensed; with the track it must not."""
    base = RunConfig.from_dict({"beams": {"k1": 1.0, "k2": 1.0}, "control": {"refine_budget": 24}})
    eq7 = simulate(base.replace(**{"control.tracker": "eq7"}))
    refined = simulate(base)
    assert refined.outcome == eq7.outcome == "traversed", refined.reason
    assert refined.energy.total_mj <= eq7.energy.total_mj


def test_family_parameters_round_trip_and_stay_in_bounds():
    rng = np.random.default_rng(0)
    for family in FAMILIES:
        for clock in ("x", "time"):
            spec = FamilySpec(family, clock)
            theta = rng.uniform(-1, 1, spec.dim)
            np.testing.assert_allclose(spec.encode(spec.decode(theta)), theta, atol=1e-12)
            wild = spec.decode(5.0 * theta)
            assert np.all(np.abs(wild.roll) <= math.radians(60) + 1e-12)
            assert np.all((wild.speeds >= 0) & (wild.speeds <= 0.15 + 1e-12))
        with pytest.raises(ValueError, match="theta must have shape"):
            FamilySpec(family).decode(np.zeros(spec.dim + 1))


def test_a_fitted_motion_replays_close_to_the_strategy():
    """Avoid's motion fitted into the roll family: the warm start sits near avoid's energy."""
    config = RunConfig(strategy="avoid", record_hz=500.0)
    avoid = simulate(config)
    spec = FamilySpec("roll")
    profile = profile_from_motion(spec, avoid.series, t0=0.0)
    world = build_world(config.replace(strategy="optimal"))
    fitted = simulate(
        config.replace(strategy="optimal"),
        strategy=family_controller(config, world, "roll", spec.encode(profile), "free"),
        world=world,
    )
    assert fitted.outcome == "traversed"
    assert fitted.energy.total_mj == pytest.approx(avoid.energy.total_mj, rel=0.03)


def test_slice_clearance_is_the_clearance_roll_at_the_hinges_and_zero_beyond_reach():
    geometry = Geometry()
    at_hinge = float(slice_clearance_roll(np.zeros(1), geometry=geometry)[0])
    assert at_hinge == pytest.approx(clearance_roll(geometry=geometry), abs=1e-6)
    x = np.linspace(-0.2, 0.2, 81)
    roll = slice_clearance_roll(x, geometry=geometry)
    np.testing.assert_allclose(roll, roll[::-1], atol=1e-12)  # symmetric about the hinges
    assert np.all(np.diff(roll[x <= 0]) >= -1e-12)  # rises to the hinges
    reach = geometry.body.a + geometry.beams.thickness / 2
    assert np.all(roll[np.abs(x) >= reach] == 0.0)


def test_a_settled_candidate_costs_what_its_full_run_costs():
    """The search ends a candidate once it coasts clear of the beams with nothing left to pay;
    the full run of the same candidate spends the same energy and traverses."""
    config = RunConfig.from_dict({"strategy": "optimal", "beams": {"k1": 0.2, "k2": 0.2}})
    world = build_world(config)
    spec = FamilySpec("roll")
    geometry = Geometry(beams=beam_params(config))
    theta = spec.encode(_clearance_profile(spec, geometry, speed=0.035, x_start=-0.13))
    runs = {
        settle: run_strategy(
            config,
            family_controller(config, world, "roll", theta, "free"),
            world=world,
            settle=settle,
        )
        for settle in (True, False)
    }
    settled, full = runs[True], runs[False]
    assert settled.outcome == full.outcome == "traversed"
    assert "settled" in settled.reason and "settled" not in full.reason
    assert settled.sim_time_s < full.sim_time_s
    assert settled.energy.total_mj == full.energy.total_mj
