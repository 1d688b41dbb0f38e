"""The claims of the paper's section 3 decided on synthetic, typed records, against verdicts
stated by hand (boundaries included), and the analysis that feeds them against numbers worked
out by hand. No simulation runs here."""

from __future__ import annotations

import math

import pytest

from planner.avoidance import RollFloor
from planner.params import critical_stiffness_closed_form
from sim.config import BeamsConfig, OscillationConfig, RunConfig, SensingConfig
from sim.reproduce.analysis import (
    EstimationRow,
    Table4Row,
    closed_form_height_for,
    delay_points,
    estimates_within,
    estimation_table,
    relative_errors,
    table4,
    table4_rows,
    window_comparison,
)
from sim.reproduce.records import (
    EstimateRecord,
    K0Record,
    LabelValue,
    Measurements,
    RunRecord,
)
from sim.reproduce.report import decide
from sim.reproduce.verdicts import (
    Verdict,
    avoidance_costs_the_same,
    beams_help_the_roll,
    critical_stiffness_separates,
    energy_rises_with_delay,
    estimates_mostly_within,
    force_feedback_is_cheapest_on_stiff,
    force_feedback_on_flimsy,
    position_error_grows,
    position_error_stays_bounded,
    push_costs_far_more_on_stiff,
    push_limited_is_stuck,
    sensing_time_knee,
)
from sim.result import Energy

HOLDS, FAILS, UNDECIDED = Verdict.HOLDS, Verdict.DOES_NOT_HOLD, Verdict.UNDECIDED
FLOOR = RollFloor(clearance_roll=math.radians(33.0), lift=0.015, start=0.002, speed=0.05)


def run(
    labels: dict[str, LabelValue],
    *,
    energy_mj: float | None = 10.0,
    roll_mj: float = 0.0,
    outcome: str = "traversed",
    reason: str = "",
    mode: str | None = None,
    phases: dict[str, float] | None = None,
    k_hat: tuple[float | None, float | None] | None = None,
    truth: float = 0.5,
    sensing_used_s: float = 0.1,
    condition: tuple[float, float] = (2.0, 1.0),  # (Hz, mm)
    seed: int = 0,
) -> RunRecord:
    """A record as a run would leave it; ``energy_mj`` is the total (X work but ``roll_mj``),
    None for a failed run."""
    estimate = None
    if k_hat is not None:
        estimate = EstimateRecord(
            k1=k_hat[0],
            k2=k_hat[1],
            method="direct",
            residual=0.0,
            samples=5,
            solve_s=0.0,
            sensing_time_used_s=sensing_used_s,
            estimated_at_s=1.5,
            relative_error=(None, None),
        )
    config = RunConfig(
        beams=BeamsConfig(k1=truth, k2=truth),
        oscillation=OscillationConfig(
            frequency_hz=condition[0], lateral_amplitude_mm=condition[1], vertical=True
        ),
        sensing=SensingConfig(adaptive=False),
        seed=seed,
    )
    energy = (
        None
        if energy_mj is None
        else Energy(x_mj=energy_mj - roll_mj, roll_mj=roll_mj, pitch_mj=0.0, by_phase_mj=phases)
    )
    return RunRecord(
        labels=labels,
        config=config,
        outcome=outcome,
        reason=reason,
        energy=energy,
        estimate=estimate,
        mode=mode,
    )


def t4_runs(**energies: float | str | None) -> list[RunRecord]:
    """Table 4 records from ``push_stiff=207.5, push_limited_stiff="stuck", ...``: a number is
    a traversal costing that many mJ, "stuck" a stuck run (at 60 mJ)."""
    out = []
    for key, value in energies.items():
        strategy, beams = key.rsplit("_", 1)
        labels: dict[str, LabelValue] = {"strategy": strategy, "beams": beams}
        if value == "stuck":
            out.append(run(labels, energy_mj=60.0, outcome="stuck", reason="advanced 1 mm"))
        else:
            assert not isinstance(value, str)
            out.append(run(labels, energy_mj=value))
    return out


def t4(**energies: float | str | None) -> dict[str, Table4Row]:
    return table4(t4_runs(**energies))


# -- table 4 -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("outcome", "verdict"), [("stuck", HOLDS), ("traversed", FAILS), ("failed", FAILS)]
)
def test_push_limited_must_be_stuck_on_stiff_beams(outcome, verdict):
    rows = table4([run({"strategy": "push_limited", "beams": "stiff"}, outcome=outcome)])
    claim = push_limited_is_stuck(rows)
    assert claim.verdict == verdict and outcome in claim.evidence


def test_push_limited_not_run_does_not_hold():
    assert push_limited_is_stuck(t4(push_stiff=1.0)).verdict == FAILS


@pytest.mark.parametrize(
    ("stiff", "flimsy", "verdict"),
    [
        (60.0, 10.0, HOLDS),  # six times
        (50.0, 10.0, FAILS),  # exactly five times is not "far higher"
        (50.0, 0.0, FAILS),  # no ratio without a flimsy cost
        ("stuck", 10.0, FAILS),  # it must get through
    ],
)
def test_push_costs_far_more_on_stiff_beams(stiff, flimsy, verdict):
    claim = push_costs_far_more_on_stiff(t4(push_stiff=stiff, push_flimsy=flimsy))
    assert claim.verdict == verdict


@pytest.mark.parametrize(
    ("stiff", "flimsy", "verdict"),
    [
        (19.1, 19.1, HOLDS),
        (98.0, 100.0, HOLDS),  # 2% of the larger: on the boundary, still the same
        (97.9, 100.0, FAILS),
        (19.1, None, FAILS),  # not run on flimsy beams
    ],
)
def test_avoidance_costs_the_same_within_two_percent(stiff, flimsy, verdict):
    claim = avoidance_costs_the_same(t4(avoid_stiff=stiff, avoid_flimsy=flimsy))
    assert claim.verdict == verdict
    assert "within 2%" in claim.evidence


def _ff_stiff(total: float) -> RunRecord:
    phases = {"approach": 1.0, "sensing_and_delay": 6.0, "traversal": total - 7.0}
    labels: dict[str, LabelValue] = {"strategy": "force_feedback", "beams": "stiff"}
    return run(labels, energy_mj=total, roll_mj=12.0, mode="roll", phases=phases)


@pytest.mark.parametrize(
    ("ff", "push", "avoid", "verdict"),
    [
        (17.4, 185.2, 35.8, HOLDS),  # the paper's table 4
        (21.5, 207.5, 19.1, FAILS),  # dearer than avoidance
        (19.1, 207.5, 19.1, FAILS),  # a tie is not cheapest
        (21.5, 207.5, "stuck", HOLDS),  # only strategies that get through count
    ],
)
def test_force_feedback_is_cheapest_on_stiff_beams(ff, push, avoid, verdict):
    rows = table4([*t4_runs(push_stiff=push, avoid_stiff=avoid), _ff_stiff(ff)])
    claim = force_feedback_is_cheapest_on_stiff(rows, _ff_stiff(ff), 20.04)
    assert claim.verdict == verdict
    # the energy split by phase and the after-sensing optimum are the evidence
    assert "approach 1.0 mJ + sensing and delay 6.0 mJ" in claim.evidence
    assert claim.evidence.endswith("; the after-sensing optimum 20.0 mJ")
    without = force_feedback_is_cheapest_on_stiff(rows, _ff_stiff(ff), None)
    assert without.verdict == verdict and "optimum" not in without.evidence


def test_force_feedback_stuck_on_stiff_beams_is_not_cheapest():
    stuck = run({"strategy": "force_feedback", "beams": "stiff"}, energy_mj=5.0, outcome="stuck")
    rows = table4([*t4_runs(push_stiff=200.0, avoid_stiff=20.0), stuck])
    assert force_feedback_is_cheapest_on_stiff(rows, stuck, None).verdict == FAILS


@pytest.mark.parametrize(
    ("ff_roll", "avoid_roll", "verdict"),
    [(12.3, 17.8, HOLDS), (17.8, 17.8, FAILS), (20.0, 17.8, FAILS)],
)
def test_beams_help_the_roll_when_force_feedback_rolls_for_less(ff_roll, avoid_roll, verdict):
    ff = run({"strategy": "force_feedback", "beams": "stiff"}, energy_mj=30.0, roll_mj=ff_roll)
    avoid = run({"strategy": "avoid", "beams": "stiff"}, energy_mj=30.0, roll_mj=avoid_roll)
    assert beams_help_the_roll(ff, avoid).verdict == verdict


def test_beams_help_the_roll_is_undecided_without_both_runs():
    ff = run({"strategy": "force_feedback", "beams": "stiff"}, energy_mj=30.0, roll_mj=10.0)
    assert beams_help_the_roll(ff, None).verdict == UNDECIDED
    failed = run({"strategy": "avoid", "beams": "stiff"}, energy_mj=None, outcome="failed")
    assert beams_help_the_roll(ff, failed).verdict == UNDECIDED


@pytest.mark.parametrize(
    ("ff", "push", "avoid", "verdict"),
    [
        (15.0, 14.8, 35.8, HOLDS),  # the paper's
        (20.0, 15.0, 35.8, HOLDS),  # 25% of the larger: on the boundary
        (20.1, 15.0, 35.8, FAILS),
        (17.6, 18.0, 17.0, FAILS),  # about pushing's, but dearer than avoidance
    ],
)
def test_force_feedback_on_flimsy_beams(ff, push, avoid, verdict):
    rows = t4(force_feedback_flimsy=ff, push_flimsy=push, avoid_flimsy=avoid)
    assert force_feedback_on_flimsy(rows).verdict == verdict


def test_table4_rows_keep_the_papers_order_and_leave_unrun_cells_empty():
    rows = table4_rows(t4_runs(avoid_stiff=19.0, push_flimsy=18.0))
    assert [r.strategy for r in rows] == ["push", "push_limited", "avoid", "force_feedback"]
    assert rows[0].cell("flimsy").energy_mj == 18.0 and rows[0].cell("stiff").energy_mj is None
    assert rows[1].cell("stiff").outcome is None and rows[2].cell("stiff").outcome == "traversed"


# -- estimation ---------------------------------------------------------------------------------
def _estimated(k1: float | None, k2: float | None, **labels: LabelValue) -> RunRecord:
    return run(dict(labels), k_hat=(k1, k2))


def test_relative_errors_are_against_the_configured_stiffness():
    assert relative_errors(_estimated(0.52, 0.45)) == pytest.approx((0.04, 0.1))
    e1, e2 = relative_errors(_estimated(None, math.nan))
    assert math.isnan(e1) and math.isnan(e2)
    e1, e2 = relative_errors(run({}))  # no estimate at all
    assert math.isnan(e1) and math.isnan(e2)


@pytest.mark.parametrize(
    ("hats", "verdict", "share"),
    [
        # 10 estimates, 9 within 5% (0.52: 4% off), one 6% off: exactly 90%
        ([(0.52, 0.52)] * 4 + [(0.52, 0.53)], HOLDS, "90% of 10 estimates"),
        ([(0.52, 0.52)] * 3 + [(0.52, 0.53), (0.53, 0.52)], FAILS, "80% of 10 estimates"),
        # an unobservable k counts as a miss
        ([(0.52, 0.52)] * 4 + [(0.52, None)], HOLDS, "90% of 10 estimates"),
        ([(0.52, 0.52)] * 3 + [(None, 0.52), (0.52, None)], FAILS, "80% of 10 estimates"),
    ],
)
def test_estimates_within_five_percent_in_ninety_percent(hats, verdict, share):
    records = [_estimated(k1, k2, trial=j) for j, (k1, k2) in enumerate(hats)]
    claim = estimates_mostly_within(records)
    assert claim.verdict == verdict
    assert claim.evidence == f"{share} (k1 and k2 of 5 trials) below 5%"


def test_an_estimate_exactly_five_percent_off_is_not_within_five_percent():
    # 0.25 / 5 rounds to the very double 0.05 is, so these are exactly 5% off
    assert estimates_within([run({}, k_hat=(5.25, 4.75), truth=5.0)]).within == 0.0
    assert estimates_within([run({}, k_hat=(5.125, 4.75), truth=5.0)]).within == 0.5


def test_estimation_table_means_over_trials_by_hand():
    records = [
        _estimated(0.52, 0.45, amplitude_mm=1.0, trial=0),  # errors 4%, 10%
        _estimated(0.48, None, amplitude_mm=1.0, trial=1),  # 4%, unobservable
        _estimated(0.40, 0.60, amplitude_mm=3.0, trial=0),  # 20%, 20%
    ]
    one, three = estimation_table(records, "amplitude_mm")
    assert (one.value, one.trials, three.value, three.trials) == (1.0, 2, 3.0, 1)
    assert one.k1 == pytest.approx(0.50) and one.k2 == pytest.approx(0.45)
    assert one.e1_pct == pytest.approx(4.0) and one.e2_pct == pytest.approx(10.0)
    # per trial (e1 + e2) / 2 over the observed beams: 7% and 4%
    assert one.mean_err_pct == pytest.approx(5.5) and one.mean_err_sd_pct == pytest.approx(1.5)
    assert one.sum_err_pct == pytest.approx(14.0)
    assert one.sensing_used_ms == pytest.approx(100.0) and one.traversed == 2
    assert three.mean_err_pct == pytest.approx(20.0) and three.mean_err_sd_pct == 0.0


def _row(value: float, *, mean: float = 5.0, total: float = 10.0) -> EstimationRow:
    return EstimationRow(
        value=value,
        trials=5,
        k1=0.5,
        e1_pct=total / 2,
        k2=0.5,
        e2_pct=total / 2,
        mean_err_pct=mean,
        mean_err_sd_pct=1.0,
        sum_err_pct=total,
        traversed=5,
        sensing_used_ms=100.0,
    )


@pytest.mark.parametrize(
    ("means", "bounded", "grows"),
    [
        ((2.7, 6.6, 17.6), FAILS, HOLDS),  # our baseline shape: over 15% at 3 mm
        ((2.0, 5.0, 14.9), HOLDS, HOLDS),
        ((2.0, 5.0, 15.0), FAILS, HOLDS),  # the bound is strict
        ((6.0, 5.0, 6.0), HOLDS, FAILS),  # largest amplitude no worse than the smallest
    ],
)
def test_position_error_bound_and_growth(means, bounded, grows):
    rows = [_row(a, mean=m) for a, m in zip((1.0, 2.0, 3.0), means, strict=True)]
    assert position_error_stays_bounded(rows).verdict == bounded
    assert position_error_grows(rows).verdict == grows


def test_position_error_growth_needs_two_amplitudes():
    with pytest.raises(ValueError, match="two amplitudes"):
        position_error_grows([_row(1.0)])


@pytest.mark.parametrize(
    ("sums", "verdict"),
    [
        ((29.6, 8.0, 5.0, 7.6), FAILS),  # the paper's own table 3 falls 3 points past 50 ms
        ((10.0, 5.0, 3.5, 4.0), HOLDS),  # beyond 50 ms it falls by 1.5 points at most
        ((10.0, 5.0, 3.0, 4.0), FAILS),  # by 2 points: more than "no longer much"
        ((6.4, 7.9, 3.3, 1.5), FAILS),  # rises from 25 to 50 ms
    ],
)
def test_sensing_time_knee_at_fifty_ms(sums, verdict):
    rows = [_row(ms, total=s) for ms, s in zip((25, 50, 100, 200), sums, strict=True)]
    claim = sensing_time_knee(rows)
    assert claim.verdict == verdict
    assert claim.evidence.startswith(f"e1 + e2: 25 ms {sums[0]:.1f}%, 50 ms")


def test_sensing_time_knee_needs_times_either_side():
    with pytest.raises(ValueError, match="either side of 50 ms"):
        sensing_time_knee([_row(50), _row(100)])


# -- figure 8 and k0 ---------------------------------------------------------------------------
def _delays(**energies: float | None) -> list[RunRecord]:
    """``d320=21.5`` -> a traversal at 320 ms costing 21.5 mJ; None: a stuck run."""
    return [
        run(
            {"delay_ms": int(key[1:])},
            energy_mj=20.0 if e is None else e,
            outcome="stuck" if e is None else "traversed",
        )
        for key, e in energies.items()
    ]


@pytest.mark.parametrize(
    ("energies", "verdict"),
    [
        ({"d640": 27.7, "d320": 21.5, "d480": 23.6}, HOLDS),  # order of the records is immaterial
        (
            {"d100": 40.0, "d320": 21.5, "d480": 23.6, "d640": 27.7},
            HOLDS,
        ),  # 100 ms: not the paper's
        ({"d320": 21.5, "d480": 21.5, "d640": 27.7}, FAILS),  # level is not rising
        ({"d320": 21.5, "d480": None, "d640": 27.7}, FAILS),  # every run must traverse
    ],
)
def test_energy_rises_with_delay_at_the_papers_delays(energies, verdict):
    claim = energy_rises_with_delay(_delays(**energies))
    assert claim.verdict == verdict
    assert claim.evidence.startswith("320 ms 21.5 mJ (traversed), 480 ms")


def test_delay_points_sort_and_filter():
    points = delay_points(_delays(d640=3.0, d100=1.0, d320=2.0), (320, 640))
    assert [(p.delay_ms, p.energy_mj) for p in points] == [(320, 2.0), (640, 3.0)]


def k0_record(numeric: float) -> K0Record:
    return K0Record(0.0119, 0.075, numeric, 16.8, 16.8, 0.0113, 16.8, 0.0, 0.0)


@pytest.mark.parametrize(
    ("numeric", "verdict"),
    [
        (0.0185, HOLDS),
        (0.146, HOLDS),
        (0.01, FAILS),
        (0.2, FAILS),
        (0.005, FAILS),
        (math.nan, UNDECIDED),
    ],
)
def test_critical_stiffness_lies_strictly_between_flimsy_and_stiff(numeric, verdict):
    assert critical_stiffness_separates(k0_record(numeric)).verdict == verdict


def test_closed_form_height_inverts_the_closed_form():
    assert closed_form_height_for(critical_stiffness_closed_form()) == pytest.approx(0.075)
    h = closed_form_height_for(0.146)
    assert h is not None and critical_stiffness_closed_form(height=h) == pytest.approx(0.146)
    assert closed_form_height_for(-1.0) is None


# -- the fixed and adaptive windows ------------------------------------------------------------
def test_window_comparison_counts_a_run_shared_by_two_studies_once():
    shared = _estimated(0.52, 0.52, trial=0)  # 2 Hz, 1 mm, seed 0: in table 1 and table 2
    other = run({}, k_hat=(None, 0.52), condition=(6.0, 1.0))
    adaptive = [run({}, k_hat=(0.52, 0.6), condition=c) for c in ((2.0, 1.0), (6.0, 1.0))]
    rows = window_comparison([shared, other, shared], adaptive)
    assert [r.condition for r in rows] == [(2.0, 1.0), (6.0, 1.0), None]
    at_2hz, at_6hz, overall = rows
    assert at_2hz.fixed is not None and at_2hz.fixed.estimates == 2
    assert at_2hz.fixed.within_pct == 100.0 and at_2hz.adaptive.within_pct == 50.0
    assert at_6hz.fixed is not None and at_6hz.fixed.unobserved_pct == 50.0
    assert overall.fixed is not None and overall.fixed.estimates == 4  # not 6
    assert overall.adaptive.mean_err_pct == pytest.approx((4 + 20 + 4 + 20) / 4)


def test_decide_lists_each_sections_claims_in_order():
    m = Measurements(
        results={
            "table4": tuple(
                t4_runs(
                    push_stiff=207.5,
                    push_flimsy=18.0,
                    push_limited_stiff="stuck",
                    avoid_stiff=19.1,
                    avoid_flimsy=19.1,
                )
            )
            + (_ff_stiff(21.5),),
            "fig8": tuple(_delays(d320=21.5, d480=23.6, d640=27.7)),
        },
        roll_floor=FLOOR,
        computed={"k0": k0_record(0.0185)},
    )
    claims = decide(m)
    assert [c.verdict for c in claims] == [
        HOLDS,  # push_limited stuck
        HOLDS,  # push far dearer on stiff
        HOLDS,  # avoidance the same
        FAILS,  # force feedback dearer than avoidance on stiff beams
        FAILS,  # force feedback's 12 mJ of roll against this avoidance's none
        FAILS,  # force feedback not run on flimsy beams
        HOLDS,  # delay
        HOLDS,  # k0
    ]
