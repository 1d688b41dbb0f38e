"""Paper section 3.1.1-3.1.2, qualitatively: pushing traverses both beam types but pays far more on
stiff beams; with the force limit it is stuck in front of stiff ones."""

from __future__ import annotations

import numpy as np


def test_push_traverses_both_and_pays_much_more_on_stiff_beams(baseline_runs):
    flimsy, stiff = baseline_runs["push", "flimsy"], baseline_runs["push", "stiff"]
    assert flimsy.outcome == "traversed" and stiff.outcome == "traversed"
    fs, ss = flimsy.summary(), stiff.summary()
    assert stiff.energy.total_mj > 5 * flimsy.energy.total_mj
    assert ss["peak_contact_force_n"] > 5 * fs["peak_contact_force_n"]
    pitch_range = lambda s: s["pitch_max_deg"] - s["pitch_min_deg"]  # noqa: E731
    assert pitch_range(ss) > 5 * pitch_range(fs)
    assert pitch_range(ss) > 40  # large pitch oscillations on stiff beams
    # Unlimited pushing never reached a pose where X stopped advancing.
    assert stiff.series["x_m"][-1] >= 0.25


def test_push_limited_traverses_flimsy_and_is_stuck_before_stiff(baseline_runs):
    flimsy, stiff = baseline_runs["push_limited", "flimsy"], baseline_runs["push_limited", "stiff"]
    assert flimsy.outcome == "traversed"
    assert stiff.outcome == "stuck"
    x = stiff.series["x_m"]
    assert x[-1] < 0.0  # in front of the beams (hinges at X = 0)
    assert np.max(np.abs(stiff.series["force_x_n"])) <= 1.0 + 1e-9
    # The body pitched up substantially while pushing (beta < 0 is nose up).
    assert stiff.summary()["pitch_min_deg"] < -20
    # On flimsy beams the limit changes little: about the same energy as unlimited pushing.
    unlimited = baseline_runs["push", "flimsy"]
    assert (
        abs(flimsy.energy.total_mj - unlimited.energy.total_mj) < 0.25 * unlimited.energy.total_mj
    )


def test_no_energy_before_contact_beyond_acceleration(baseline_runs):
    """Before first contact only the start-up costs energy: about (1/2) M v^2 (the passive body
    rocks a little as it accelerates), and nothing once it cruises."""
    run = baseline_runs["push", "stiff"]
    s = run.series
    kinetic_mj = 1e3 * 0.5 * 1.0 * 0.05**2
    before = s["t_s"] < run.first_contact_s - 0.01
    assert kinetic_mj <= np.max(s["energy_mj"][before]) <= 1.5 * kinetic_mj
    cruising = before & (s["t_s"] > 1.0)
    assert np.ptp(s["energy_mj"][cruising]) < 0.05 * kinetic_mj
