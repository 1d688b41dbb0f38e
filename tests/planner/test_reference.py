"""The reference's rate bound (planner.reference.rate_limited): never less turned than planned,
rate and acceleration bounded, the peak kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.reference import Reference, _envelope, rate_limited, running_max

RATE = math.radians(30.0)
BLEND = 0.2


def _staircase() -> Reference:
    """Roll in place to -34 deg at the turn rate, move on holding it, then fall back to level
    within one 2 mm X step (40 ms), as a folded in-place run does."""
    peak = math.radians(-34.0)
    t_up = abs(peak) / RATE
    t = np.array([0.0, t_up, t_up + 1.0, t_up + 1.04, t_up + 2.0])
    x = np.array([-0.044, -0.044, 0.006, 0.008, 0.056])
    alpha = np.array([0.0, peak, peak, 0.0, 0.0])
    return Reference(t=t, x=x, alpha=alpha, beta=np.zeros(5), speed=0.05)


def test_rate_limited_bounds_rate_and_acceleration_and_keeps_the_peak():
    raw = _staircase()
    ref = rate_limited(raw, RATE, blend_s=BLEND)
    dt = np.diff(ref.t)
    rate = np.diff(ref.alpha) / dt
    assert np.max(np.abs(rate)) <= RATE * (1 + 1e-9)
    accel = np.diff(rate) / dt[1:]
    assert np.max(np.abs(accel)) <= 2 * RATE / BLEND * 1.05
    assert np.min(ref.alpha) == pytest.approx(np.min(raw.alpha), abs=1e-9)
    # never less rolled than the plan once the first turn is over; during it (it starts at
    # once at the full rate) the start from rest lags by up to RATE BLEND / 4, and the corner
    # where it ends is rounded below by up to RATE BLEND / 8
    grid = np.linspace(raw.t[0], raw.t[-1], 2001)
    lag = np.abs(raw(grid)[:, 1]) - np.abs(ref(grid)[:, 1])
    first = grid < raw.t[1] + BLEND
    assert np.all(lag[~first] <= 1e-4)
    assert np.all(lag[first] <= 1.05 * RATE * BLEND * (1 / 4 + 1 / 8))
    assert ref.alpha[0] == pytest.approx(0.0, abs=1e-12)
    # the fast fall now takes the turn rate's time (after the blend's half windows), and X is the
    # plan's X
    fall_end = ref.t[np.flatnonzero(np.abs(ref.alpha) > 1e-9)[-1]]
    assert fall_end - (raw.t[2]) == pytest.approx(math.radians(34) / RATE + BLEND, abs=0.02)
    np.testing.assert_allclose(ref(grid)[:, 0], raw(grid)[:, 0], atol=0.05 * 0.005)  # 5 ms samples
    assert ref(ref.t[-1] + 1.0)[1] == pytest.approx(0.0, abs=1e-12)


def test_rate_limited_leaves_a_slow_reference_alone_but_for_rolls_lead():
    """Below the rate bound the shape is kept: pitch to the blend's rounding, roll dilated so it
    is never below the plan, leading a rise and trailing a fall by at most BLEND / 2."""
    t = np.linspace(0, 4, 9)
    wave = np.radians(10.0) * np.sin(np.pi * t / 4)  # peak rate 7.9 deg/s
    raw = Reference(t=t, x=0.05 * t, alpha=wave, beta=wave, speed=0.05)
    ref = rate_limited(raw, RATE, blend_s=BLEND)
    grid = np.linspace(0.5, 3.5, 61)
    got, want = ref(grid), raw(grid)
    np.testing.assert_allclose(got[:, 2], want[:, 2], atol=math.radians(0.2))
    lead = got[:, 1] - want[:, 1]
    assert np.all(lead >= -1e-4)
    assert np.all(lead <= math.radians(10.0) * math.pi / 4 * BLEND / 2 + 1e-3)


def test_rate_limited_starts_where_the_body_is():
    """A rise cannot be anticipated before control starts: however fast the plan turns at
    once (a folded run of in-place steps, here 4 deg in 40 ms), the reference starts at the
    plan's first angle and turns no faster than the rate from there."""
    t = np.array([0.0, 0.04, 1.0])
    raw = Reference(
        t=t,
        x=np.array([-0.07, -0.068, -0.02]),
        alpha=np.zeros(3),
        beta=np.radians([0.0, -4.0, -4.0]),
        speed=0.05,
    )
    ref = rate_limited(raw, RATE, blend_s=BLEND)
    assert ref.beta[0] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.abs(ref.beta) <= RATE * (ref.t - ref.t[0]) + 1e-12)
    assert np.min(ref.beta) == pytest.approx(math.radians(-4.0), abs=1e-9)


def test_rate_limited_accepts_a_reference_that_is_already_at_the_target():
    raw = Reference(
        t=np.array([2.0]), x=np.array([0.1]), alpha=np.zeros(1), beta=np.zeros(1), speed=0.05
    )
    for blend in (0.0, BLEND):
        ref = rate_limited(raw, RATE, blend_s=blend)
        np.testing.assert_allclose(ref(2.0), [0.1, 0.0, 0.0])
        assert ref(3.0)[0] == pytest.approx(0.15)


def test_rate_limited_rejects_bad_bounds():
    with pytest.raises(ValueError, match="max_rate"):
        rate_limited(_staircase(), 0.0)
    with pytest.raises(ValueError, match="blend_s"):
        rate_limited(_staircase(), RATE, blend_s=-1.0)


def test_a_small_turn_that_ends_the_path_is_kept():
    """In-place runs under ``min_turn_in_place`` fold into the next X step; the last one has
    none, and folding it away left the body pitched 2 deg for the rest of the run."""
    from planner.plan import Plan
    from planner.reference import plan_reference

    states = np.array([[0.096, 0.0, -0.035], [0.098, 0.0, -0.035], [0.1, 0.0, -0.035]])
    states = np.vstack([states, [0.1, 0.0, 0.0]])
    plan = Plan(
        states=states,
        engaged=np.zeros((4, 2), bool),
        energy=np.zeros(4),
        cost=0.0,
        mode="pitch",
        peak_roll=0.0,
        roll_threshold=0.5,
        constraint=None,
        k1=0.01,
        k2=0.01,
        expanded=0,
        solve_s=0.0,
        heuristic_s=0.0,
    )
    ref = plan_reference(
        plan, t_start=0.0, x_start=0.096, min_turn_in_place=math.radians(10), max_turn_rate=RATE
    )
    assert ref(ref.t[-1] + 1.0)[2] == pytest.approx(0.0, abs=1e-12)


def test_scalar_evaluation_equals_the_array_one():
    """Reference.at, the controller's per-tick path, against __call__ before, on, between and
    after the samples, on a rate-limited reference."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.002, 0.1, 40))
    raw = Reference(
        t=t,
        x=np.cumsum(rng.uniform(0, 0.01, 40)),
        alpha=rng.normal(size=40),
        beta=rng.normal(size=40),
        speed=0.05,
    )
    ref = rate_limited(raw, math.radians(30.0))
    for r in (raw, ref):
        times = np.concatenate([r.t, rng.uniform(r.t[0] - 1.0, r.t[-1] + 1.0, 500)])
        got = np.array([r.at(float(tt)) for tt in times])
        np.testing.assert_array_equal(got, r(times))


def test_envelope_is_the_upper_envelope_of_the_given_slope():
    """_envelope's two passes give max over j of (m[j] - step |i - j|) (to the rounding of
    subtracting the step once per sample), never less than m, on a signal with plateaus and
    isolated peaks."""
    rng = np.random.default_rng(4)
    m = np.abs(rng.normal(size=300))
    m[::9] = 0.0
    m[100:130] = 2.5
    step = 0.01
    got = _envelope(m, step)
    i = np.arange(len(m))
    direct = np.max(m[None, :] - step * np.abs(i[:, None] - i[None, :]), axis=1)
    np.testing.assert_allclose(got, direct, rtol=0, atol=1e-12)
    assert np.all(got >= m)


def test_running_max_is_scipys_maximum_filter():
    from scipy.ndimage import maximum_filter1d

    rng = np.random.default_rng(0)
    for n in (1, 2, 5, 57, 200):
        for width in (2, 3, 4, 9, 64, 300):
            values = rng.random(n)
            expect = maximum_filter1d(values, size=width, mode="nearest")
            assert np.array_equal(running_max(values, width), expect), (n, width)
