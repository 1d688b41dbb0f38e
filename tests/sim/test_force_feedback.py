"""The force-feedback strategy (docs/strategies.md) in MuJoCo, and the estimator on MuJoCo's sensed data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.avoidance import roll_floor
from planner.contact import contact_model
from planner.estimation import estimate
from sim.config import BeamsConfig, ControlConfig, RunConfig
from sim.probe import sensed_window
from sim.run import simulate
from tests.sim.conftest import FLIMSY, STIFF, beams

EQ7 = ControlConfig(tracker="eq7")  # these tests are of the paper's controller (eq 7)


@pytest.fixture(scope="module")
def ff_runs():
    return {
        name: simulate(RunConfig(strategy="force_feedback", beams=beams(k), control=EQ7))
        for name, k in (("flimsy", FLIMSY), ("stiff", STIFF))
    }


@pytest.fixture(scope="module")
def sensed_k05():
    """Forces sensed by pushing k = 0.5 beams, no oscillation, T_s = 100 ms (5 samples)."""
    w = sensed_window(RunConfig(strategy="push", beams=BeamsConfig(k1=0.5, k2=0.5)))
    model = contact_model(w["pose"], w["theta"], w["omega"])
    return model, w["force"]


def test_estimate_from_mujoco_forces_is_within_5_percent(sensed_k05):
    model, force = sensed_k05
    est = estimate(model.A, model.b, force, method="direct")
    assert est.samples == 5
    assert np.all(est.relative_error((0.5, 0.5)) < 0.05)


def test_both_estimators_agree_on_mujoco_data(sensed_k05):
    model, force = sensed_k05
    direct = estimate(model.A, model.b, force, method="direct")
    nm = estimate(model.A, model.b, force, method="nelder_mead", rng=np.random.default_rng(0))
    assert direct.k1 == pytest.approx(nm.k1, abs=1e-4) and direct.k2 == pytest.approx(
        nm.k2, abs=1e-4
    )
    assert direct.residual <= nm.residual * (1 + 1e-9)
    assert direct.solve_s < nm.solve_s


def test_flimsy_beams_are_pushed_over_by_pitching(ff_runs):
    run = ff_runs["flimsy"]
    assert run.outcome == "traversed"
    assert run.mode == "pitch"
    assert run.classification["beam1"] == "flimsy" == run.classification["beam2"]
    assert max(abs(run.summary()["roll_min_deg"]), run.summary()["roll_max_deg"]) < 5
    assert np.max(np.degrees(run.series["theta1_rad"])) > 45  # pushed over
    assert np.all(np.array(run.estimate["relative_error"]) < 0.1)


def test_stiff_beams_are_passed_by_rolling_within_the_limits(ff_runs):
    run = ff_runs["stiff"]
    assert run.outcome == "traversed"
    assert run.mode == "roll"
    assert run.classification["beam1"] == "stiff" == run.classification["beam2"]
    s = run.series
    assert np.max(np.abs(np.degrees(s["roll_rad"]))) > 25
    assert np.max(np.abs(s["force_x_n"])) <= 1.0 + 1e-9
    assert np.max(np.abs(s["torque_roll_nm"])) <= 0.1 + 1e-9
    assert np.max(np.abs(s["torque_pitch_nm"])) <= 0.1 + 1e-9
    assert run.plan["predicted_cost_mj"] > 0 and run.plan["path"]["x_m"][-1] == pytest.approx(0.1)
    assert run.extras["tracking_error"]["roll_max_deg"] < 10


def test_force_feedback_beats_pushing_on_stiff_and_matches_it_on_flimsy(ff_runs, baseline_runs):
    push_stiff = baseline_runs["push", "stiff"].energy.total_mj
    push_flimsy = baseline_runs["push", "flimsy"].energy.total_mj
    assert ff_runs["stiff"].energy.total_mj < 0.5 * push_stiff
    assert abs(ff_runs["flimsy"].energy.total_mj - push_flimsy) < 0.25 * push_flimsy


def test_force_feedback_costs_less_than_avoidance_on_flimsy_beams(ff_runs, avoid_runs):
    assert ff_runs["flimsy"].energy.total_mj < avoid_runs["flimsy"].energy.total_mj


def test_on_stiff_beams_the_beams_help_the_roll(ff_runs, avoid_runs):
    """The paper's reason for force feedback beating avoidance (section 3.3): the robot leans on
    the beams and their springs help it roll. Here its roll costs less than avoidance's and,
    apart from the pushing before control starts, the whole traversal does too. With that
    pushing it does not (see the report's stiff-beam budget): no roll through the gap costs less
    than the CoM lift to the clearance roll, and our avoidance sits near that floor."""
    ff, avoid = ff_runs["stiff"], avoid_runs["stiff"]
    assert ff.energy.roll_mj < 0.8 * avoid.energy.roll_mj
    phases = ff.energy.by_phase_mj
    assert ff.energy.total_mj - phases["sensing_and_delay"] < avoid.energy.total_mj
    floor = 1e3 * roll_floor().total
    assert ff.energy.total_mj > floor and avoid.energy.total_mj > floor


def test_energy_by_phase_adds_up_at_the_protocol_marks(ff_runs, avoid_runs):
    ff = ff_runs["stiff"]
    phases = ff.energy.by_phase_mj
    assert list(phases) == ["approach", "sensing_and_delay", "traversal"]
    assert sum(phases.values()) == pytest.approx(ff.energy.total_mj, rel=1e-12)
    # the recorded cumulative energy at first contact and at control start agrees (100 Hz series)
    s = ff.series
    at = np.interp([ff.first_contact_s, ff.extras["control_start_s"]], s["t_s"], s["energy_mj"])
    assert at[0] == pytest.approx(phases["approach"], abs=0.05)
    assert at[1] - at[0] == pytest.approx(phases["sensing_and_delay"], abs=0.1)
    # without contact the whole run is approach
    assert avoid_runs["stiff"].energy.by_phase_mj["traversal"] == 0.0


def test_near_the_critical_stiffness_force_feedback_still_takes_the_cheap_way():
    """At k = 0.02, just above the landscape's crossing, the quasi-static cost ties rolling in
    place with pushing the beams half over while rolling (and with backing off): same peak. The
    damping-aware plan rolls in place and costs about what it costs on stiff beams, far below
    pushing; the quasi-static plan pays for its tie-break."""
    runs = {
        damping: simulate(
            RunConfig(
                strategy="force_feedback",
                beams=beams(0.02),
                control=ControlConfig(plan_damping=damping, tracker="eq7"),
            )
        )
        for damping in (True, False)
    }
    paced, quasi = runs[True], runs[False]
    assert paced.outcome == "traversed" and paced.mode == "roll"
    assert min(paced.plan["path"]["x_m"]) >= paced.plan["path"]["x_m"][0] - 1e-9  # no back-off
    push = simulate(RunConfig(strategy="push_limited", beams=beams(0.02)))
    assert paced.energy.total_mj < 0.85 * push.energy.total_mj
    assert paced.energy.total_mj < 0.85 * quasi.energy.total_mj
    assert quasi.plan["predicted_dissipation_mj"] == 0.0
    # each classifies against the crossing of its own plan's cost, so label and mode agree
    assert paced.classification["beam1"] == "stiff"
    assert paced.classification["critical_stiffness"] < quasi.classification["critical_stiffness"]


def test_energy_rises_with_sensorimotor_delay():
    energies = []
    for delay in (0.32, 0.48, 0.64):
        run = simulate(
            RunConfig(
                strategy="force_feedback",
                beams=beams(STIFF),
                control=ControlConfig(sensorimotor_delay_s=delay, tracker="eq7"),
            )
        )
        assert run.outcome == "traversed"
        assert run.extras["control_start_s"] == pytest.approx(
            run.first_contact_s + delay, abs=0.003
        )
        energies.append(run.energy.total_mj)
    assert energies[0] < energies[1] < energies[2]


def test_result_json_records_estimate_plan_and_energy_split(ff_runs):
    data = ff_runs["stiff"].to_json()
    est = data["estimate"]
    assert est["method"] == "direct" and est["samples"] >= 5
    assert est["k1"] == pytest.approx(STIFF, rel=0.1)
    assert set(data["energy"]["by_actuator_mj"]) == {"x", "roll", "pitch"}
    assert data["mode"] == "roll" and data["plan"]["mode"] == "roll"
    assert len(data["plan"]["path"]["alpha_deg"]) == len(data["plan"]["path"]["x_m"])
    assert math.isfinite(data["extras"]["tracking_error"]["roll_rms_deg"])


def test_warm_caches_holds_what_a_run_reads(planner_cache):
    """The image build and the test session call it, so that no first run stalls on a cold cache:
    into an empty cache directory it writes the geometry grid and both critical stiffnesses
    (quasi-static and damping-aware), and a run then reads them instead of building them."""
    from planner.cache import cached_critical_stiffness, critical_stiffness_path
    from sim.config import plan_pace

    assert planner_cache.before == []
    assert planner_cache.held[0] == "geometry grid" and len(planner_cache.held) == 3
    assert sum(f.startswith("critical-") for f in planner_cache.after) == 2
    assert sum(f.startswith("geometry-") and f.endswith(".npz") for f in planner_cache.after) == 1
    path = critical_stiffness_path(pace=plan_pace(ControlConfig()))
    written = path.stat().st_mtime_ns
    assert cached_critical_stiffness(pace=plan_pace(ControlConfig())).numeric > 0
    assert path.stat().st_mtime_ns == written  # read, not rebuilt
