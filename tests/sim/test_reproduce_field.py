"""The field study: its analysis on hand-made records (stuck runs counted, never averaged; the
best fixed policy against each field's hindsight choice), and a reduced study end to end (one
field of two rows, real runs through the reproduction's pool) whose report, figures and JSON
carry the runs' own numbers."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import pytest

from sim.config import RunConfig
from sim.field import field_rows
from sim.reproduce.fields import (
    best_fixed_policy,
    compare,
    estimate_accuracy,
    fields_of,
    hindsight_choice,
    modes_vs_k0,
    row_hindsight_mj,
    strategy_totals,
)
from sim.reproduce.paper import paper_values
from sim.reproduce.records import (
    Classification,
    EstimateRecord,
    Measurements,
    RowRecord,
    RunRecord,
)
from sim.reproduce.report import Reproduction, decide, load_report, write_report
from sim.reproduce.running import run_studies
from sim.reproduce.sections.field import FIELD
from sim.reproduce.verdicts import Verdict
from sim.result import Energy
from sim.studies import FIELD_OPTIMAL_LABEL, FIELD_STRATEGIES, Study, field_run, field_runs
from tests.sim.test_reproduce_optimal import optimum
from tests.sim.test_reproduce_report import ENV
from tests.sim.test_reproduce_verdicts import FLOOR

K0 = 0.02
FF = "force_feedback (refined)"


def estimate(k1: float, k2: float, e1: float | None, e2: float | None) -> EstimateRecord:
    return EstimateRecord(
        k1=None if e1 is None else k1 * (1 + e1),
        k2=None if e2 is None else k2 * (1 + e2),
        method="direct",
        residual=0.0,
        samples=5,
        solve_s=0.0,
        sensing_time_used_s=0.1,
        estimated_at_s=1.5,
        relative_error=(e1, e2),
    )


def run(
    label: str, seed: int, row_mj: list[float], *, outcome: str = "traversed", modes=None
) -> RunRecord:
    """A two-row field run of ``label`` on field ``seed``: rows (0.01, 0.005) and (0.5, 0.1),
    force feedback's estimates 1% off but the second row's k2 unestimated."""
    strategy = next((s for lab, s, _ in FIELD_STRATEGIES if lab == label), "optimal")
    config = field_run(strategy, seed=seed, rows=2)
    beams = ((0.01, 0.005), (0.5, 0.1))
    sensing = strategy == "force_feedback"
    rows = tuple(
        RowRecord(
            k1=k1,
            k2=k2,
            reached=True,
            energy_mj=e,
            mode=None if modes is None else modes[i],
            estimate=estimate(k1, k2, 0.01, None if i else 0.01) if sensing else None,
            classification=Classification(
                "stiff" if i else "flimsy", "flimsy" if i else "stiff", K0
            )
            if sensing
            else None,
        )
        for i, ((k1, k2), e) in enumerate(zip(beams, row_mj, strict=True))
    )
    return RunRecord(
        labels={"strategy": label, "field_seed": seed, "rows": 2},
        config=config,
        outcome=outcome,
        reason="",
        energy=Energy(sum(row_mj), 0.0, 0.0, by_row_mj=list(row_mj)),
        rows=rows,
    )


# field 0: push 30, avoid 40, FF 35; field 1: push stuck, avoid 40, FF 38; field 2: push 20,
# avoid 40, FF stuck. Push never traverses every field, so the best policy is always roll.
RECORDS = (
    run("push", 0, [10.0, 20.0]),
    run("avoid", 0, [20.0, 20.0]),
    run(FF, 0, [15.0, 20.0], modes=["pitch", "roll"]),
    run("push", 1, [10.0, 55.0], outcome="stuck"),
    run("avoid", 1, [20.0, 20.0]),
    run(FF, 1, [18.0, 20.0], modes=["pitch", "roll"]),
    run("push", 2, [8.0, 12.0]),
    run("avoid", 2, [20.0, 20.0]),
    run(FF, 2, [12.0, 70.0], outcome="stuck", modes=["pitch", None]),
)


def test_stuck_runs_are_counted_and_left_out_of_the_means():
    totals = {t.label: t for t in strategy_totals(RECORDS)}
    assert totals["push"].totals_mj == (30.0, 20.0) and totals["push"].stuck == 1
    assert totals["push"].mean_mj == 25.0  # the stuck 65 mJ is not averaged in
    assert totals[FF].traversed == 2 and totals[FF].mean_mj == pytest.approx(36.5)


def test_the_best_policy_traverses_every_field_and_hindsight_takes_the_cheaper():
    policy = best_fixed_policy(RECORDS)
    assert policy is not None and (policy.strategy, policy.mean_mj) == ("avoid", 40.0)
    fields = fields_of(RECORDS)
    assert [hindsight_choice(f) for f in fields.values()] == [
        ("push", 30.0),
        ("avoid", 40.0),  # push stuck here
        ("push", 20.0),
    ]
    assert row_hindsight_mj(fields[0]) == 10.0 + 20.0
    assert row_hindsight_mj(fields[1]) is None  # a fixed choice did not traverse


def test_force_feedback_beats_a_reference_only_where_it_traverses():
    c = compare(RECORDS, FF)
    assert (c.fields, c.beats_policy, c.beats_hindsight) == (3, 2, 1)  # not on its stuck field
    assert c.ratio_to_hindsight == (35.0 / 30.0, 38.0 / 40.0)
    (claim,) = FIELD.claims(Measurements({"field": RECORDS}, FLOOR))
    assert claim.verdict == Verdict.DOES_NOT_HOLD  # a field it does not traverse fails it
    assert "traversed 2 of 3 fields" in claim.evidence


def test_estimates_and_modes_row_by_row():
    a = estimate_accuracy(RECORDS, FF)
    assert a.beams == 12 and a.unobserved == 3 and a.within == pytest.approx(9 / 12)
    k0s, counts = modes_vs_k0(RECORDS, FF)
    assert k0s == (K0,)
    by_class = {c.stiffness: c for c in counts}
    # (0.01, 0.005) both below k0, pitched; (0.5, 0.1) both above, rolled or no mode (stuck)
    assert by_class["both flimsy"].modes["pitch"] == 3 and by_class["both flimsy"].rows == 3
    assert by_class["both stiff"].modes["roll"] == 2 and by_class["both stiff"].modes["none"] == 1
    assert by_class["both flimsy"].misclassified == 3  # labelled (flimsy, stiff): k2 is wrong
    assert by_class["both stiff"].misclassified == 3  # labelled (stiff, flimsy)
    assert by_class["one stiff"].rows == 0


def test_the_section_shows_stuck_runs_as_stuck():
    md = "\n".join(FIELD.markdown(Measurements({"field": RECORDS}, FLOOR), paper_values(), ""))
    assert "| push | 2 of 3 | 1 | 0 | 25.0 (7.1) mJ |" in md
    assert "| 1 | 0 2 | stuck (65.0) | 40.0 | 38.0 | avoid 40.0 | — | PR |" in md
    assert "**always roll (avoid)**: 40.0 mJ on average over 3 fields" in md
    assert "The row-by-row optimum did not run here" in md


# -- end to end ---------------------------------------------------------------------------------
SMALL = ("push", "avoid", "force_feedback (eq7)")  # the cheap strategies; eq7 senses per row


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    """One field of two rows, push, avoid and force feedback (eq7), through the pool."""
    strategies = tuple(s for s in FIELD_STRATEGIES if s[0] in SMALL)
    study = Study(
        "field",
        "fields",
        "beyond the paper",
        field_runs(seeds=1, rows=2, strategies=strategies, optimal_seeds=0),
    )
    results = run_studies([study], workers=2)
    m = Measurements(results=results, roll_floor=FLOOR)
    rep = Reproduction(m, decide(m), 1.0, 2, ENV, paper_values())
    out = tmp_path_factory.mktemp("field")
    write_report(rep, out)
    return rep, out, json.loads((out / "report.json").read_text()), (out / "report.md").read_text()


def test_every_run_crosses_the_drawn_rows_and_splits_its_energy_by_row(reduced):
    _, _, data, _ = reduced
    records = data["results"]["field"]
    assert [r["labels"]["strategy"] for r in records] == list(SMALL)
    drawn = field_rows(RunConfig().replace(field={"count": 2, "seed": 0}))
    for r in records:
        assert [(row["k1"], row["k2"]) for row in r["rows"]] == [(b.k1, b.k2) for b in drawn]
        if r["outcome"] == "traversed":
            assert sum(row["energy_mj"] for row in r["rows"]) == pytest.approx(
                r["energy"]["total_mj"], rel=1e-9
            )
            assert r["energy"]["by_row_mj"] == [row["energy_mj"] for row in r["rows"]]


def test_force_feedback_estimates_every_row_it_reaches(reduced):
    _, _, data, _ = reduced
    (ff,) = [r for r in data["results"]["field"] if r["config"]["strategy"] == "force_feedback"]
    for row in ff["rows"]:
        if not row["reached"]:
            continue
        est = row["estimate"]
        for k, k_hat, e in zip(
            (row["k1"], row["k2"]), (est["k1"], est["k2"]), est["relative_error"], strict=True
        ):
            assert k_hat is None or math.isclose(e, abs(k_hat - k) / k, rel_tol=1e-9)
        assert row["mode"] in ("pitch", "roll")
        assert row["classification"]["critical_stiffness"] > 0


def test_the_report_gives_the_runs_numbers_the_policy_and_the_figures(reduced):
    rep, out, data, md = reduced
    by = {r["labels"]["strategy"]: r for r in data["results"]["field"]}
    assert "## Beyond the paper: random fields of beam rows" in md
    for label, r in by.items():
        if r["outcome"] == "traversed":
            assert f"| {label} | 1 of 1 | 0 | 0 | {r['energy']['total_mj']:.1f} mJ |" in md
        else:
            assert f"| {label} | 0 of 1 |" in md
    fixed = {
        s: by[s]["energy"]["total_mj"] for s in ("push", "avoid") if by[s]["outcome"] == "traversed"
    }
    best = min(fixed, key=fixed.__getitem__)
    name = {"push": "always pitch (push)", "avoid": "always roll (avoid)"}[best]
    assert f"**{name}**: {fixed[best]:.1f} mJ on average over 1 field" in md
    (claim,) = [c for c in data["claims"] if "force_feedback (eq7)" in c["claim"]]
    ff = by["force_feedback (eq7)"]
    wins = ff["outcome"] == "traversed" and ff["energy"]["total_mj"] < fixed[best]
    assert claim["verdict"] == ("holds" if wins else "does not hold")
    linked = re.findall(r"\]\((field_[a-z]+\.png)\)", md)
    assert sorted(linked) == sorted(data["plots"]) == ["field_energy.png", "field_sensing.png"]
    for png in linked:
        assert (out / png).stat().st_size > 5000
    assert load_report(out) == rep  # every row's record back from report.json, exactly


def test_the_full_study_is_every_strategy_on_twenty_fields_and_the_optimum_on_two():
    from sim.studies import get_study

    runs = get_study("field").runs
    seeds = {r.labels["field_seed"] for r in runs}
    assert seeds == set(range(20))
    optimal = [r for r in runs if r.labels["strategy"] == FIELD_OPTIMAL_LABEL]
    assert [r.labels["field_seed"] for r in optimal] == [0, 1]
    assert len(runs) == 20 * len(FIELD_STRATEGIES) + 2
    assert {len(field_rows(r.config)) for r in runs} == {5}
    assert len(get_study("field", trials=1).runs) == 4 * len(FIELD_STRATEGIES) + 2


def test_the_optimum_is_compared_on_the_fields_it_ran_on_only():
    opt = run(FIELD_OPTIMAL_LABEL, 0, [9.0, 12.0])
    assert opt.rows is not None
    opt = dataclasses.replace(
        opt, rows=tuple(dataclasses.replace(r, optimum=optimum("free", 11.0)) for r in opt.rows)
    )
    records = (*RECORDS, opt)
    c = compare(records, FIELD_OPTIMAL_LABEL)
    assert (c.fields, c.beats_policy, c.beats_hindsight) == (1, 1, 1)  # 21 < 30 < 40
    md = "\n".join(FIELD.markdown(Measurements({"field": records}, FLOOR), paper_values(), ""))
    wall = optimum("free", 11.0).wall_s
    assert f"| 0 | 9.0, 12.0 | 21.0 | 35.0 | — | push 30.0 | {wall:.0f} s (7), mean of 2 |" in md
    assert "The optimum ran on 1 field only" in md
