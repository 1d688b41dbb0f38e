"""The optimal study's analysis and claims on synthetic, typed records, against verdicts and
numbers stated by hand (boundaries included), and its sections rendered from them. No
simulation runs here."""

from __future__ import annotations

import dataclasses

import pytest

from sim.reproduce.optima import OptimalRow, avoidance_is_best, optimal_rows, row_for
from sim.reproduce.paper import paper_values
from sim.reproduce.records import (
    CandidateRecord,
    LabelValue,
    Measurements,
    OptimumRecord,
    RefinementRecord,
    RunRecord,
)
from sim.reproduce.sections.optimal import (
    FORCE_FEEDBACK_VS_AVOIDANCE,
    OPTIMAL,
    optimal_claims,
    versus_avoidance_claims,
)
from sim.reproduce.verdicts import (
    Verdict,
    after_sensing_optimum_bounds_force_feedback,
    force_feedback_beats_avoidance,
    force_feedback_near_optimum,
    free_optimum_is_least,
    protocol_allows_beating_avoidance,
    sensing_price_is_never_negative,
)
from sim.result import Energy
from sim.studies import OPTIMAL_STRATEGIES, OptimalCondition, get_study
from tests.sim.test_reproduce_verdicts import FLOOR

HOLDS, FAILS, UNDECIDED = Verdict.HOLDS, Verdict.DOES_NOT_HOLD, Verdict.UNDECIDED
STIFF = OptimalCondition("stiffness", 0.2, 0.2, 0.138, 0.32)
FLIMSY = OptimalCondition("stiffness", 0.01, 0.01, 0.138, 0.32)
CONFIGS = {  # (condition's labels, study label) -> the study's own config
    (
        tuple(run.labels[k] for k in ("condition", "k1", "k2", "gap_m", "delay_ms")),
        run.labels["strategy"],
    ): run.config
    for run in get_study("optimal").runs
}
SHORT = {  # the keyword of optimal_record's energies -> the study's label
    "push": "push",
    "push_limited": "push_limited",
    "avoid": "avoid",
    "eq7": "force_feedback (eq7)",
    "refined": "force_feedback (refined)",
    "free": "optimal (free)",
    "after_sensing": "optimal (after_sensing)",
}


def optimum(problem: str, energy: float, *, family: str | None = "roll") -> OptimumRecord:
    """An optimum whose best candidate is of ``family`` (None: the avoid strategy)."""
    best = CandidateRecord(
        source=f"{family}: cma" if family else "avoid",
        family=family,
        strategy=None if family else "avoid",
        tracker=None,
        energy_mj=energy,
        cost_mj=energy,
        outcome="traversed",
    )
    stuck = dataclasses.replace(
        best,
        source="push_limited",
        family=None,
        strategy="push_limited",
        energy_mj=60.0,
        cost_mj=400.0,
        outcome="stuck",
    )
    return OptimumRecord(
        problem=problem,
        energy_mj=energy,
        best=best,
        incumbents=(stuck, dataclasses.replace(best, source="avoid", energy_mj=energy + 3.0)),
        convergence={
            "push": ((1, 900.0), (2, 900.0), (3, 600.0)),
            "roll": ((1, energy + 5.0), (2, energy + 1.0), (3, energy + 1.0), (4, energy)),
        },
        evaluations=7,
        wall_s=100.0,
    )


def condition_record(
    condition: OptimalCondition, label: str, energy: float | None, *, outcome: str = "traversed"
) -> RunRecord:
    """One run of the study on ``condition``, with the study's labels and config."""
    labels: dict[str, LabelValue] = {**condition.labels(), "strategy": label}
    key = (tuple(labels[k] for k in ("condition", "k1", "k2", "gap_m", "delay_ms")), label)
    config = CONFIGS[key]
    problem = config.optimal.problem if config.strategy == "optimal" else None
    refined = config.strategy == "force_feedback" and config.control.tracker == "refined"
    return RunRecord(
        labels=labels,
        config=config,
        outcome=outcome,
        reason="",
        energy=None if energy is None else Energy(energy, 0.0, 0.0),
        mode="roll" if config.strategy == "force_feedback" else None,
        optimum=None if problem is None or energy is None else optimum(problem, energy),
        refinement=RefinementRecord("eq 7 plan", 14.0, 14.0, "traversed", 24, 20.0)
        if refined
        else None,
    )


def condition_records(condition: OptimalCondition, **energies: float | str) -> list[RunRecord]:
    """``push=207.5, push_limited="stuck", eq7=21.5, ...``: a number is a traversal costing that
    many mJ, "stuck" a stuck run (at 60 mJ)."""
    return [
        condition_record(
            condition,
            SHORT[key],
            60.0 if v == "stuck" else float(v),
            outcome="stuck" if v == "stuck" else "traversed",
        )
        for key, v in energies.items()
    ]


def row(condition: OptimalCondition = STIFF, **energies: float | str) -> OptimalRow:
    (only,) = optimal_rows(condition_records(condition, **energies))
    return only


# The baseline shape on stiff beams: avoidance best fixed, the protocol's pushing too dear.
STIFF_RUNS = dict(
    push=207.5,
    push_limited="stuck",
    avoid=19.1,
    eq7=21.5,
    refined=21.4,
    free=16.3,
    after_sensing=20.0,
)
FLIMSY_RUNS = dict(
    push=18.0, push_limited=17.7, avoid=19.1, eq7=17.6, refined=12.5, free=11.2, after_sensing=12.0
)


# -- the analysis ------------------------------------------------------------------------------
def test_a_row_reads_its_savings_price_and_ratios_by_hand():
    r = row(**STIFF_RUNS)
    fixed = r.best_fixed
    assert fixed is not None and (fixed.strategy, fixed.energy_mj) == ("avoid", 19.1)
    assert r.force_feedback_saving("eq7") == pytest.approx((19.1 - 21.5) / 19.1)  # negative
    assert r.optimal_saving == pytest.approx((19.1 - 16.3) / 19.1)
    assert r.sensing_price_mj == pytest.approx(3.7)
    assert r.force_feedback_over_optimum("refined") == pytest.approx(21.4 / 20.0)
    assert r.energy("push_limited") is None  # stuck: no energy of a traversal
    assert r.winner("free") is not None and r.winner("free").family == "roll"


def test_the_best_fixed_choice_is_the_cheaper_of_push_and_avoid_that_traverses():
    assert row(push=18.0, avoid=19.1).best_fixed.strategy == "push"
    # push_limited is cheaper still, but a robot without sensing picks push or avoid
    assert row(push=18.0, push_limited=10.0, avoid=19.1).best_fixed.energy_mj == 18.0
    assert row(push="stuck", avoid=19.1).best_fixed.strategy == "avoid"
    assert row(push="stuck").best_fixed is None
    assert row(push="stuck", eq7=20.0).force_feedback_saving("eq7") is None


def test_a_delay_condition_borrows_the_free_optimum_of_the_same_beams():
    delay = OptimalCondition("delay", 0.2, 0.2, 0.138, 0.64)
    other_gap = OptimalCondition("gap", 0.2, 0.2, 0.15, 0.32)
    records = [
        *condition_records(STIFF, **STIFF_RUNS),
        *condition_records(other_gap, free=14.0, after_sensing=18.0),
        *condition_records(delay, avoid=19.1, after_sensing=23.0),
    ]
    stiff, gap, late = optimal_rows(records)
    assert (stiff.condition, gap.condition, late.condition) == (STIFF, other_gap, delay)
    assert late.free_shared and not stiff.free_shared
    assert late.optimum_mj("free") == 16.3  # the same beams and gap, not 14.0
    assert late.sensing_price_mj == pytest.approx(23.0 - 16.3)
    assert row_for([stiff, gap, late], late.runs["avoid"].config) is late
    assert row_for([stiff], late.runs["avoid"].config) is None


def test_avoidance_is_best_where_it_undercuts_push():
    rows = [row(STIFF, **STIFF_RUNS), row(FLIMSY, **FLIMSY_RUNS)]
    assert [r.condition for r in avoidance_is_best(rows)] == [STIFF]


# -- the claims --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("free", "verdict"),
    [
        (16.3, HOLDS),
        (19.1, HOLDS),  # a tie with avoidance: the optimum replays it
        (19.1 * 1.001, HOLDS),  # within 0.1%
        (19.1 * 1.002, FAILS),
    ],
)
def test_the_free_optimum_costs_no_more_than_any_limited_strategy(free, verdict):
    # push_limited's 60 mJ is cheaper than nothing: it is stuck
    runs = dict(push=50.0, push_limited="stuck", avoid=19.1, eq7=21.5, refined=21.4, free=free)
    claim = free_optimum_is_least([row(**runs)])
    assert claim.verdict == verdict
    if verdict == FAILS:
        assert claim.evidence.startswith("k = 0.2, gap 0.138 m, Delta_t 320 ms: avoid 19.1 mJ")


def test_the_free_optimum_ignores_unlimited_push_and_needs_its_own_run():
    assert free_optimum_is_least([row(push=10.0, avoid=19.1, free=16.3)]).verdict == HOLDS
    assert free_optimum_is_least([row(avoid=19.1)]).verdict == UNDECIDED
    assert free_optimum_is_least([row(avoid=19.1, free="stuck")]).verdict == FAILS


@pytest.mark.parametrize(
    ("free", "after", "verdict"), [(16.3, 20.0, HOLDS), (16.3, 16.3, HOLDS), (16.3, 16.2, FAILS)]
)
def test_sensing_is_never_free(free, after, verdict):
    claim = sensing_price_is_never_negative([row(free=free, after_sensing=after)])
    assert claim.verdict == verdict
    assert sensing_price_is_never_negative([row(free=free)]).verdict == UNDECIDED


@pytest.mark.parametrize(
    ("eq7", "refined", "verdict"),
    [
        (21.5, 20.0, HOLDS),  # refined equal to the optimum: it is an incumbent
        (21.5, 19.9, FAILS),  # force feedback below the least the search found
        (21.5, "stuck", HOLDS),  # a run that does not traverse bounds nothing
    ],
)
def test_the_after_sensing_optimum_bounds_force_feedback(eq7, refined, verdict):
    claim = after_sensing_optimum_bounds_force_feedback(
        [row(eq7=eq7, refined=refined, after_sensing=20.0)]
    )
    assert claim.verdict == verdict


@pytest.mark.parametrize(
    ("refined", "verdict"),
    [(20.0, HOLDS), (21.0, HOLDS), (21.1, FAILS), ("stuck", FAILS)],  # 1.05 x 20 = 21
)
def test_force_feedback_within_five_percent_of_the_optimum(refined, verdict):
    rows = [row(refined=refined, after_sensing=20.0), row(FLIMSY, refined=30.0, after_sensing=12.0)]
    claim = force_feedback_near_optimum(rows[:1], tracker="refined", kind="stiffness")
    assert claim.verdict == verdict
    assert claim.claim.endswith("on every stiffness condition")
    # the flimsy row's 2.5x counts when every condition is asked for
    assert force_feedback_near_optimum(rows, tracker="refined").verdict == FAILS
    assert force_feedback_near_optimum(rows, tracker="refined", kind="gap").verdict == UNDECIDED


@pytest.mark.parametrize(
    ("eq7", "after", "beats", "could"),
    [
        (21.5, 20.0, FAILS, FAILS),  # the baseline shape: the protocol alone costs more
        (21.5, 18.0, FAILS, HOLDS),  # possible, not reached
        (18.0, 17.0, HOLDS, HOLDS),
        (19.1, 19.1, FAILS, FAILS),  # a tie is not less
    ],
)
def test_force_feedback_against_avoidance_where_avoidance_is_best(eq7, after, beats, could):
    rows = [
        row(STIFF, push=207.5, avoid=19.1, eq7=eq7, after_sensing=after),
        row(FLIMSY, push=18.0, avoid=19.1, eq7=30.0, after_sensing=25.0),  # push best: not asked
    ]
    assert force_feedback_beats_avoidance(rows, tracker="eq7").verdict == beats
    assert protocol_allows_beating_avoidance(rows).verdict == could
    only_push = rows[1:]
    assert force_feedback_beats_avoidance(only_push, tracker="eq7").verdict == UNDECIDED


# -- the sections ------------------------------------------------------------------------------
def _measurements(records: list[RunRecord]) -> Measurements:
    return Measurements(results={"optimal": tuple(records)}, roll_floor=FLOOR)


def test_the_sections_render_every_condition_from_typed_records(tmp_path):
    delay = OptimalCondition("delay", 0.2, 0.2, 0.138, 0.64)
    later = {k: v for k, v in STIFF_RUNS.items() if k != "free"}  # the study runs no free one
    m = _measurements(
        [
            *condition_records(STIFF, **STIFF_RUNS),
            *condition_records(FLIMSY, **FLIMSY_RUNS),
            *condition_records(delay, **{**later, "after_sensing": 22.0}),
        ]
    )
    md = "\n".join(OPTIMAL.markdown(m, paper_values(), "fig/"))
    assert "## Beyond the paper: every strategy against the optimum" in md
    assert (
        "| k = 0.2, gap 0.138 m, Delta_t 320 ms | 207.5 | 19.1 | 21.5 | 21.4 | 16.3 | 20.0 "
        "| avoid 19.1 | -13% / -12% | +15% | 3.7 | 1.075 / 1.070 | roll family / roll family |"
        in md
    )
    assert "| 16.3 ¹ | 22.0 |" in md  # the delay row borrows the free optimum
    assert "#### k = 0.01, gap 0.138 m, Delta_t 320 ms (stiffness)" in md
    assert "refinement chose eq 7 plan" in md and "best: roll family (roll: cma)" in md
    assert md.count("](fig/optimal_") == 4
    made = OPTIMAL.plots(m, paper_values(), tmp_path)
    assert sorted(made) == sorted(
        [
            "optimal_energy_vs_k.png",
            "optimal_map.png",
            "optimal_convergence.png",
            "optimal_sensing_price.png",
        ]
    )
    for name in made:
        assert (tmp_path / name).stat().st_size > 5000
    versus = "\n".join(FORCE_FEEDBACK_VS_AVOIDANCE.markdown(m, paper_values(), ""))
    # stiff and the later delay: avoidance best; the protocol leaves no room on either
    assert "where it is (2 of 3)" in versus
    assert "The paper's claim holds for its controller (eq 7) on 0 of 2: none" in versus
    assert "Under the paper's protocol it cannot hold on 2" in versus
    assert "by 0.9 to 2.9 mJ" in versus  # 20.0 - 19.1 and 22.0 - 19.1
    assert "no controller the search reached can win: the optimum spends +0.9" in versus


def test_the_sections_claims_in_order():
    m = _measurements(
        [*condition_records(STIFF, **STIFF_RUNS), *condition_records(FLIMSY, **FLIMSY_RUNS)]
    )
    assert [c.verdict for c in optimal_claims(m)] == [
        HOLDS,  # the free optimum is below every limited strategy on both
        HOLDS,  # the after-sensing optima cost more than the free ones
        HOLDS,  # and less than force feedback
        FAILS,  # refined: 1.07 on stiff beams
        FAILS,  # eq7: 1.075 on stiff beams
    ]
    assert [c.verdict for c in versus_avoidance_claims(m)] == [FAILS, FAILS, FAILS]


def test_the_study_runs_every_strategy_and_the_free_optimum_but_at_other_delays():
    runs = get_study("optimal").runs
    per_condition = len(OPTIMAL_STRATEGIES)
    delay = [r for r in runs if r.labels["condition"] == "delay"]
    assert len(delay) == 4 * (per_condition - 1)
    assert not any(
        r.config.optimal.problem == "free" and r.config.strategy == "optimal" for r in delay
    )
    assert len(runs) == 13 * per_condition + len(delay)
    assert {r.config.optimal.budget for r in runs} == {160}
    trackers = {
        r.labels["strategy"]: r.config.control.tracker
        for r in runs
        if r.config.strategy == "force_feedback"
    }
    assert trackers == {"force_feedback (eq7)": "eq7", "force_feedback (refined)": "refined"}


def test_the_papers_studies_run_the_papers_controller():
    for name in ("table1", "table2", "fig6", "table3", "adaptive", "table4", "fig8", "ksweep"):
        trackers = {
            run.config.control.tracker
            for run in get_study(name, trials=1).runs
            if run.config.strategy == "force_feedback"
        }
        assert trackers == {"eq7"}, name
