"""The reference's rate bound (planner.reference.rate_limited): never less turned than planned,
rate and acceleration bounded, the peak kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.reference import Reference, rate_limited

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
    assert np.max(np.abs(accel)) <= RATE / BLEND * 1.05
    assert np.min(ref.alpha) == pytest.approx(np.min(raw.alpha), abs=1e-9)
    # never less rolled than the plan, but for the blend's rounding of corners
    grid = np.linspace(raw.t[0], raw.t[-1], 2001)
    assert np.all(np.abs(ref(grid)[:, 1]) >= np.abs(raw(grid)[:, 1]) - 1.1 * RATE * BLEND / 8)
    # the fast fall now takes the turn rate's time, and X is the plan's X
    fall_end = ref.t[np.flatnonzero(np.abs(ref.alpha) > 1e-9)[-1]]
    assert fall_end - (raw.t[2]) == pytest.approx(math.radians(34) / RATE + BLEND / 2, abs=0.02)
    np.testing.assert_allclose(ref(grid)[:, 0], raw(grid)[:, 0], atol=0.05 * 0.005)  # 5 ms samples
    assert ref(ref.t[-1] + 1.0)[1] == pytest.approx(0.0, abs=1e-12)


def test_rate_limited_leaves_a_slow_reference_alone_but_for_corners():
    t = np.linspace(0, 4, 9)
    alpha = np.radians(10.0) * np.sin(np.pi * t / 4)  # peak rate 7 deg/s
    raw = Reference(t=t, x=0.05 * t, alpha=alpha, beta=np.zeros_like(t), speed=0.05)
    ref = rate_limited(raw, RATE, blend_s=BLEND)
    grid = np.linspace(0.5, 3.5, 61)
    np.testing.assert_allclose(ref(grid)[:, 1], raw(grid)[:, 1], atol=math.radians(0.2))


def test_rate_limited_rejects_bad_bounds():
    with pytest.raises(ValueError, match="max_rate"):
        rate_limited(_staircase(), 0.0)
    with pytest.raises(ValueError, match="blend_s"):
        rate_limited(_staircase(), RATE, blend_s=-1.0)
