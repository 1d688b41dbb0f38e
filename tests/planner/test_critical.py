"""Critical stiffness: the closed form of section 2.5 and the crossing of the planned mode costs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import planner.critical as critical_module
from planner.astar import plan_path, search
from planner.critical import (
    PAPER_PRINTED_K0,
    PathCost,
    critical_stiffness,
    fixed_path_crossing,
    mode_costs,
    path_cost,
)
from planner.graph import build_problem, start_node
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


def test_a_fixed_paths_cost_is_its_planned_cost_at_every_k(coarse):
    """eq 6 is affine in k per node, so one path's PathCost gives its cost on any landscape."""
    pace = (0.05, math.radians(30.0))
    for mode, p in (("pitch", None), ("roll", pace)):
        problem = build_problem(build_landscape(coarse, k1=0.05, k2=0.05), mode=mode, pace=p)
        cost, path, _ = search(problem, start=start_node(problem, x=-0.12, alpha=0.0, beta=0.0))
        fixed = path_cost(problem, path)
        assert fixed.at(np.array([0.05]))[0] == pytest.approx(cost, abs=1e-15)
        for k in (0.0, 0.003, 0.2, 1.0):
            other = build_problem(build_landscape(coarse, k1=k, k2=k), mode=mode, pace=p)
            expect = float(other.edge_cost(path[:-1], path[1:])[0].sum())
            assert fixed.at(np.array([k]))[0] == pytest.approx(expect, abs=1e-15)


def test_fixed_path_crossing_is_exact_on_piecewise_linear_costs():
    # pitch: max(0, k - 0.1) + max(0, 2 k - 0.1); roll: constant 0.25
    pitch = PathCost(offset=np.array([-0.1, -0.1]), slope=np.array([1.0, 2.0]), fixed=0.0)
    roll = PathCost(offset=np.array([0.0]), slope=np.array([0.0]), fixed=0.25)
    # 3 k - 0.2 = 0.25 at k = 0.15 (both edges rising there)
    for end in (0.0, 1.0):
        got = fixed_path_crossing(pitch, roll, lo=0.0, hi=1.0, upward_from=end)
        assert got == pytest.approx(0.15, abs=1e-15)
    assert fixed_path_crossing(pitch, roll, lo=0.0, hi=0.1, upward_from=0.0) is None


@pytest.mark.parametrize("pace", [None, (0.05, math.radians(30.0))])
def test_path_iteration_finds_the_root_a_fine_root_finder_finds(coarse, pace):
    """The crossing is exact: the planned costs are equal there, and Brent's method on the
    same gap, run to a far finer tolerance, lands on the same k."""
    got = critical_stiffness(coarse, pace=pace)
    assert abs(got.pitch_cost - got.roll_cost) <= 1e-9
    assert got.evaluations < 8

    def gap(k: float) -> float:  # two separate mode-constrained searches
        land = build_landscape(coarse, k1=k, k2=k)
        pitch, roll = (
            plan_path(land, x=-0.12, alpha=0.0, beta=0.0, mode=mode, pace=pace)
            for mode in ("pitch", "roll")
        )
        return pitch.cost - roll.cost

    assert got.numeric == pytest.approx(brentq(gap, 0.002, 0.5, xtol=1e-12), abs=1e-9)


def test_a_bracket_above_the_first_guess_still_finds_the_crossing(coarse, result):
    """The first guess (the closed form) outside the bracket starts at the bracket's nearer end."""
    lo = 0.5 * (result.closed_form + result.numeric)
    assert result.closed_form < lo < result.numeric  # on this grid the closed form is below
    moved = critical_stiffness(coarse, bracket=(lo, 0.5))
    assert moved.numeric == pytest.approx(result.numeric, abs=1e-9)


def test_without_fixed_path_steps_the_search_bisects_to_xtol(coarse, result, monkeypatch):
    """Should the fixed paths give no step inside the bracket, the search still ends: the far
    end of the bracket, then bisection, down to xtol."""
    monkeypatch.setattr(critical_module, "fixed_path_crossing", lambda *a, **k: None)
    slow = critical_stiffness(coarse, xtol=1e-3)
    assert slow.numeric == pytest.approx(result.numeric, abs=1e-3)
    assert slow.evaluations > result.evaluations
