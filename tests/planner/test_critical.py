"""Critical stiffness: the closed form of section 2.5 and the crossing of the planned mode costs."""

from __future__ import annotations

import math

import pytest

import planner.critical as critical_module
from planner.astar import plan_path
from planner.critical import PAPER_PRINTED_K0, critical_stiffness, mode_costs
from planner.landscape import build_landscape
from planner.params import GRAVITY, critical_stiffness_closed_form
from tests.planner.grids import GEO


@pytest.fixture(scope="module")
def result(coarse):
    return critical_stiffness(coarse, xtol=1e-5)


def test_closed_form_uses_the_level_body_bottom(result):
    body, beams = GEO.body, GEO.beams
    h = body.centre_height - body.c
    assert result.closed_form_height == pytest.approx(h)
    expect = body.mass * GRAVITY * body.com_offset * (1 - beams.gap / (2 * body.b))
    expect /= math.acos(h / beams.length) ** 2
    assert result.closed_form == pytest.approx(expect)
    assert result.closed_form == pytest.approx(critical_stiffness_closed_form(height=h))


def test_numeric_crossing_equalises_the_mode_costs(coarse, result):
    assert result.bracket[0] < result.numeric < result.bracket[1]
    assert result.pitch_cost == pytest.approx(result.roll_cost, abs=1e-5)
    below = mode_costs(coarse, k=0.8 * result.numeric)
    above = mode_costs(coarse, k=1.25 * result.numeric)
    assert below.pitch_cost < below.roll_cost and above.pitch_cost > above.roll_cost
    # the free planner switches mode across k0
    for k, mode in ((0.8 * result.numeric, "pitch"), (1.25 * result.numeric, "roll")):
        plan = plan_path(build_landscape(coarse, k1=k, k2=k), x=-0.12, alpha=0.0, beta=0.0)
        assert plan.mode == mode


def test_paper_value_is_only_a_comparison(coarse, result, monkeypatch):
    assert result.paper_printed == PAPER_PRINTED_K0
    monkeypatch.setattr(critical_module, "PAPER_PRINTED_K0", 123.0)
    again = critical_stiffness(coarse, xtol=1e-5)
    assert again.numeric == result.numeric and again.closed_form == result.closed_form
    assert result.to_dict()["paper_printed_n_m_per_rad"] == PAPER_PRINTED_K0


def test_bad_brackets_are_refused(coarse):
    with pytest.raises(ValueError, match="does not straddle"):
        critical_stiffness(coarse, bracket=(0.3, 0.5))
    with pytest.raises(ValueError, match="bracket"):
        critical_stiffness(coarse, bracket=(0.5, 0.3))


def test_damping_aware_crossing_is_lower_and_equalises_its_own_costs(coarse, result):
    """Pushing the beams over pays their damping, rolling through does not: on the paced cost
    the crossing comes lower, and there the paced mode costs are equal."""
    pace = (0.05, math.radians(30.0))
    paced = critical_stiffness(coarse, xtol=1e-5, pace=pace)
    assert paced.numeric < result.numeric
    assert paced.pitch_cost == pytest.approx(paced.roll_cost, abs=1e-5)
    assert paced.to_dict()["pace"] == list(pace) and result.to_dict()["pace"] is None
    at = mode_costs(coarse, k=paced.numeric, pace=pace)
    assert at.pitch_cost == pytest.approx(at.roll_cost, abs=2e-5)
