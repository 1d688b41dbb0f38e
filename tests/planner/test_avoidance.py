"""Avoidance geometry: the least roll that clears the gap and the X range to hold it over."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from planner.avoidance import avoidance_plan, clearance_roll, gap_contact
from planner.geometry import beam_contact_states
from planner.params import BeamParams, Geometry

GEO = Geometry()


def test_clearance_roll_is_the_closed_form():
    b, c, d = GEO.body.b, GEO.body.c, GEO.beams.gap
    expect = math.asin(math.sqrt((b * b - (d / 2) ** 2) / (b * b - c * c)))
    assert clearance_roll() == pytest.approx(expect, abs=1e-8)
    assert gap_contact(alpha=expect - 1e-4) and not gap_contact(alpha=expect + 1e-4)
    assert gap_contact(alpha=-(expect - 1e-4)) and not gap_contact(alpha=-(expect + 1e-4))


def test_plan_rolls_past_the_clearance_and_covers_the_contact_range():
    plan = avoidance_plan(margin=math.radians(2), x_margin=0.005, direction=-1)
    assert plan.roll == pytest.approx(-(plan.clearance_roll + math.radians(2)))
    body, beams = GEO.body, GEO.beams
    half = beams.thickness / 2 + body.a * math.sqrt(1 - (beams.gap / (2 * body.b)) ** 2)
    assert plan.contact_x[0] == pytest.approx(-half, abs=2e-4)
    assert plan.contact_x[1] == pytest.approx(half, abs=2e-4)
    assert plan.x_start == pytest.approx(plan.contact_x[0] - 0.005)
    assert plan.x_end == pytest.approx(plan.contact_x[1] + 0.005)
    # the landscape geometry agrees: held at that roll, no X cuts a plate; just below, some does
    xs = np.linspace(-0.15, 0.15, 601)
    for alpha, touches in ((plan.roll, False), (0.98 * plan.clearance_roll, True)):
        _, cut, reach = beam_contact_states(
            GEO, x=xs, alpha=np.array([alpha]), beta=np.zeros(1), n_directions=256
        )
        assert cut.any() == touches
    # outside the X range the unrolled body touches nothing
    _, cut, _ = beam_contact_states(
        GEO,
        x=np.array([plan.x_start - 1e-3, plan.x_end + 1e-3]),
        alpha=np.zeros(1),
        beta=np.zeros(1),
    )
    assert not cut.any()


def test_gap_wider_or_narrower():
    wide = Geometry(beams=replace(BeamParams(), gap=0.2))  # wider than the body: no roll needed
    assert clearance_roll(geometry=wide) == 0.0
    narrow = Geometry(beams=replace(BeamParams(), gap=0.1))
    assert clearance_roll(geometry=narrow) > clearance_roll()
    with pytest.raises(ValueError, match="direction"):
        avoidance_plan(direction=0)
