"""Obstacle avoidance (docs/strategies.md) passes flimsy and stiff beams the same way, without contact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.avoidance import avoidance_plan, roll_floor


def test_avoid_traverses_both_without_contact_at_the_same_cost(avoid_runs):
    flimsy, stiff = avoid_runs["flimsy"], avoid_runs["stiff"]
    for run in (flimsy, stiff):
        assert run.outcome == "traversed"
        assert run.first_contact_s is None
        assert np.max(run.series["contact_force_n"]) == 0.0
        assert np.max(np.abs(run.series["theta1_rad"])) == 0.0
    assert flimsy.energy.total_mj == pytest.approx(stiff.energy.total_mj, rel=1e-9)
    np.testing.assert_allclose(flimsy.series["roll_rad"], stiff.series["roll_rad"], atol=1e-12)


def test_avoid_rolls_past_the_clearance_angle_while_passing_and_back(avoid_runs):
    run = avoid_runs["stiff"]
    plan = avoidance_plan()
    s = run.series
    passing = (s["x_m"] > plan.contact_x[0]) & (s["x_m"] < plan.contact_x[1])
    assert np.all(np.abs(s["roll_rad"][passing]) > plan.clearance_roll)
    assert abs(math.degrees(s["roll_rad"][-1])) < 2.0
    # the roll is paid for: at least the CoM lift of rolling to the clearance angle
    lift_mj = 1e3 * 1.0 * 9.81 * 0.01 * (1 - math.cos(plan.clearance_roll))
    assert run.energy.roll_mj > lift_mj
    assert np.max(np.abs(s["torque_roll_nm"])) <= 0.1 + 1e-9


def test_avoid_spends_little_more_than_the_floor_of_rolling_through(avoid_runs):
    """Its roll (with the reference's acceleration fed forward) tracks without overshoot, so the
    whole run costs within 15% of the CoM lift to the clearance roll plus starting the body."""
    run = avoid_runs["stiff"]
    floor = 1e3 * roll_floor().total
    assert floor < run.energy.total_mj < 1.15 * floor
    plan = avoidance_plan()
    assert np.max(np.abs(run.series["roll_rad"])) < abs(plan.roll) + math.radians(0.5)
