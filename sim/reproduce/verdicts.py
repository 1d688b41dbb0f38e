"""Each qualitative claim of the paper's section 3 (and k0's, section 2.5), decided from our
numbers. A claim function takes typed records or the analysis' rows and returns a
:class:`Claim`: the claim as the paper makes it, our verdict and the numbers it rests on. The
thresholds below are our reading of the paper's words; the paper's own numbers are never used.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from sim.reproduce.analysis import (
    ESTIMATE_TOLERANCE,
    EstimationRow,
    Table4Row,
    delay_points,
    estimates_within,
)
from sim.reproduce.fields import best_fixed_policy, compare, strategy_totals
from sim.reproduce.optima import (
    FORCE_FEEDBACK,
    OPTIMUM,
    TRACKERS,
    OptimalRow,
    avoidance_is_best,
    condition_text,
)
from sim.reproduce.records import K0Record, RunRecord, phase_mj
from sim.reproduce.text import mj
from sim.studies import FIG8_PAPER_DELAYS_MS, FLIMSY_K, STIFF_K

FAR_HIGHER_RATIO = 5  # pushing's stiff-beam cost over its flimsy-beam cost, "much larger" (3.1.1)
SAME_COST_TOLERANCE = 0.02  # avoidance's two costs, "the exact same way" (3.1.3)
ABOUT_PUSHING_TOLERANCE = 0.25  # force feedback on flimsy beams, "almost the same" (3.3)
ESTIMATE_SHARE = 0.9  # "e_k < 5% in 90% trials" (3.2.1)
POSITION_ERROR_BOUND_PCT = 15.0  # "e_k < 15%" with position-sensing error (3.2.2)
SENSING_KNEE_MS = 50  # "for a sufficiently long sensing time (>= 50 ms)" (3.2.3)
SENSING_FLAT_MARGIN_PCT = 2.0  # beyond the knee, e1 + e2 may fall by less than this, in points


class Verdict(StrEnum):
    HOLDS = "holds"
    DOES_NOT_HOLD = "does not hold"
    UNDECIDED = "n/a"  # the numbers it needs are missing

    @classmethod
    def of(cls, ok: bool | None) -> Verdict:
        return cls.UNDECIDED if ok is None else (cls.HOLDS if ok else cls.DOES_NOT_HOLD)


@dataclass(frozen=True)
class Claim:
    claim: str
    verdict: Verdict
    evidence: str

    def to_json(self) -> dict[str, str]:
        return {"claim": self.claim, "verdict": str(self.verdict), "evidence": self.evidence}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Claim:
        return cls(data["claim"], Verdict(data["verdict"]), data["evidence"])


def _claim(text: str, ok: bool | None, evidence: str) -> Claim:
    return Claim(text, Verdict.of(ok), evidence)


def _close(a: float | None, b: float | None, *, rel: float) -> bool:
    return a is not None and b is not None and abs(a - b) <= rel * max(abs(a), abs(b))


# -- table 4 (sections 3.1, 3.3) -------------------------------------------------------------
def push_limited_is_stuck(t4: Mapping[str, Table4Row]) -> Claim:
    """Section 3.1.2: with force limits, pushing is stuck in front of stiff beams."""
    stiff = t4["push_limited"].cell("stiff")
    return _claim(
        "Pushing with force limits is stuck in front of stiff beams",
        stiff.outcome == "stuck",
        f"push_limited on stiff beams: {stiff.outcome} ({stiff.reason})",
    )


def push_costs_far_more_on_stiff(t4: Mapping[str, Table4Row]) -> Claim:
    """Section 3.1.1: pushing without limits gets through stiff beams, at far higher cost."""
    stiff, flimsy = t4["push"].cell("stiff"), t4["push"].cell("flimsy")
    a, b = stiff.energy_mj, flimsy.energy_mj
    ratio = a / b if a is not None and b else math.nan
    return _claim(
        "Pushing without limits traverses stiff beams at a far higher cost than flimsy ones",
        stiff.outcome == "traversed" and ratio > FAR_HIGHER_RATIO,
        f"push: {mj(a)} stiff vs {mj(b)} flimsy",
    )


def avoidance_costs_the_same(t4: Mapping[str, Table4Row]) -> Claim:
    """Section 3.1.3: avoidance moves the same way, so costs the same, on both beam types."""
    stiff, flimsy = (t4["avoid"].cell(beams).energy_mj for beams in ("stiff", "flimsy"))
    return _claim(
        "Obstacle avoidance costs the same on both beam types",
        _close(stiff, flimsy, rel=SAME_COST_TOLERANCE),
        f"avoid: {mj(stiff)} stiff vs {mj(flimsy)} flimsy (within {SAME_COST_TOLERANCE:.0%})",
    )


def force_feedback_is_cheapest_on_stiff(
    t4: Mapping[str, Table4Row], ff_stiff: RunRecord | None, after_sensing_mj: float | None
) -> Claim:
    """Section 3.3: on stiff beams force feedback costs less than every strategy without force
    sensing that gets through. The evidence splits its energy by phase and, where the optimal
    study ran these beams, gives the after-sensing optimum: the least the search found for
    force feedback's protocol (docs/optimal.md)."""
    ff, push, avoid = (t4[s].cell("stiff") for s in ("force_feedback", "push", "avoid"))
    others = [c.energy_mj for c in (push, avoid) if c.outcome == "traversed"]
    ours = ff.energy_mj
    cheapest = (
        ff.outcome == "traversed"
        and ours is not None
        and all(o is not None and ours < o for o in others)
    )
    energy = None if ff_stiff is None else ff_stiff.energy
    approach, pushing, control = (
        phase_mj(energy, p) for p in ("approach", "sensing_and_delay", "traversal")
    )
    optimum = (
        "" if after_sensing_mj is None else f"; the after-sensing optimum {mj(after_sensing_mj)}"
    )
    return _claim(
        "Force feedback is the cheapest way through stiff beams",
        cheapest,
        f"force_feedback {mj(ours)} (mode {ff.mode}; approach {mj(approach)} + sensing and "
        f"delay {mj(pushing)} + control {mj(control)}) vs push {mj(push.energy_mj)}, avoid "
        f"{mj(avoid.energy_mj)}{optimum}",
    )


def beams_help_the_roll(ff_stiff: RunRecord | None, avoid_stiff: RunRecord | None) -> Claim:
    """Section 3.3: leaning on the beams helps force feedback roll, so its roll actuator spends
    less than avoidance's, which rolls without touching them."""
    ff_roll = None if ff_stiff is None or ff_stiff.energy is None else ff_stiff.energy.roll_mj
    av_roll = (
        None if avoid_stiff is None or avoid_stiff.energy is None else avoid_stiff.energy.roll_mj
    )
    return _claim(
        "The beams help the force-feedback robot roll: its roll costs less than avoidance's",
        None if ff_roll is None or av_roll is None else ff_roll < av_roll,
        f"roll actuator on stiff beams: force_feedback {mj(ff_roll)}, avoid {mj(av_roll)}",
    )


def force_feedback_on_flimsy(t4: Mapping[str, Table4Row]) -> Claim:
    """Section 3.3: on flimsy beams force feedback costs almost what pushing costs, and less
    than avoidance."""
    mode = t4["force_feedback"].cell("flimsy").mode
    ff, push, avoid = (t4[s].cell("flimsy").energy_mj for s in ("force_feedback", "push", "avoid"))
    ok = _close(ff, push, rel=ABOUT_PUSHING_TOLERANCE) and (
        ff is not None and avoid is not None and ff < avoid
    )
    return _claim(
        "On flimsy beams force feedback costs about what pushing costs "
        f"(within {ABOUT_PUSHING_TOLERANCE:.0%}) and less than avoidance",
        ok,
        f"force_feedback {mj(ff)} (mode {mode}) vs push {mj(push)}, avoid {mj(avoid)}",
    )


# -- estimation (section 3.2) ----------------------------------------------------------------
def estimates_mostly_within(records: Sequence[RunRecord]) -> Claim:
    """Section 3.2.1: under random oscillation, k estimates are within 5% in 90% of trials
    (here: of the estimates, two per trial; an unobservable k is a miss)."""
    share = estimates_within(records)
    return _claim(
        f"Estimation error < {ESTIMATE_TOLERANCE:.0%} in at least {ESTIMATE_SHARE:.0%} of "
        "oscillation trials (tables 1-2)",
        share.within >= ESTIMATE_SHARE,
        f"{100 * share.within:.0f}% of {share.count} estimates (k1 and k2 of {share.runs} "
        f"trials) below {ESTIMATE_TOLERANCE:.0%}",
    )


def position_error_stays_bounded(rows: Sequence[EstimationRow]) -> Claim:
    """Section 3.2.2: with position-sensing error, the mean error stays below 15% at every
    amplitude (figure 6)."""
    worst = max(r.mean_err_pct for r in rows)
    return _claim(
        f"With position-sensing error the estimation error stays < {POSITION_ERROR_BOUND_PCT:g}%",
        worst < POSITION_ERROR_BOUND_PCT,
        "mean error by amplitude: "
        + ", ".join(f"{r.value:g} mm {r.mean_err_pct:.1f}%" for r in rows),
    )


def position_error_grows(rows: Sequence[EstimationRow]) -> Claim:
    """Section 3.2.2: the error grows with oscillation amplitude (largest against smallest).
    ``rows`` by increasing amplitude, at least two."""
    if len(rows) < 2:
        raise ValueError(f"need rows at two amplitudes at least, got {len(rows)}")
    first, last = rows[0], rows[-1]
    return _claim(
        "With position-sensing error the error grows with oscillation amplitude",
        last.mean_err_pct > first.mean_err_pct,
        f"{first.mean_err_pct:.1f}% at {first.value:g} mm, "
        f"{last.mean_err_pct:.1f}% at {last.value:g} mm",
    )


def sensing_time_knee(rows: Sequence[EstimationRow]) -> Claim:
    """Section 3.2.3: e1 + e2 falls as the sensing time grows to about 50 ms, and beyond it
    falls by no more than ``SENSING_FLAT_MARGIN_PCT`` points. ``rows`` must include the knee
    and times on both sides of it."""
    s = {r.value: r.sum_err_pct for r in rows}
    shorter = [t for t in s if t < SENSING_KNEE_MS]
    longer = [t for t in s if t > SENSING_KNEE_MS]
    if SENSING_KNEE_MS not in s or not shorter or not longer:
        raise ValueError(f"need sensing times either side of {SENSING_KNEE_MS} ms, got {list(s)}")
    knee = s[SENSING_KNEE_MS]
    falls = all(s[t] > knee for t in shorter)
    flat = min(s[t] for t in longer) > knee - SENSING_FLAT_MARGIN_PCT
    return _claim(
        f"Estimation error falls with sensing time until about {SENSING_KNEE_MS} ms, then no "
        "longer much",
        falls and flat,
        "e1 + e2: " + ", ".join(f"{t} ms {v:.1f}%" for t, v in sorted(s.items())),
    )


# -- figure 8 (section 3.4) and k0 (section 2.5) ---------------------------------------------
def energy_rises_with_delay(records: Sequence[RunRecord]) -> Claim:
    """Section 3.4: at the paper's delays, every run traverses and the energy rises strictly
    with the delay."""
    points = delay_points(records, FIG8_PAPER_DELAYS_MS)
    energies = [p.energy_mj for p in points]
    return _claim(
        "Energy cost rises with sensorimotor delay (and every run traverses)",
        all(b > a for a, b in zip(energies, energies[1:], strict=False))
        and all(p.outcome == "traversed" for p in points),
        ", ".join(f"{p.delay_ms} ms {p.energy_mj:.1f} mJ ({p.outcome})" for p in points),
    )


def critical_stiffness_separates(k0: K0Record) -> Claim:
    """Section 2.5: k0 lies between the flimsy and the stiff beams, so classifying against it
    tells them apart. Decided on the landscape crossing."""
    numeric = k0.numeric if math.isfinite(k0.numeric) else None
    return _claim(
        f"The critical stiffness separates flimsy ({FLIMSY_K:g}) from stiff ({STIFF_K:g}) beams",
        None if numeric is None else FLIMSY_K < numeric < STIFF_K,
        f"closed form {k0.closed_form:.4f}, landscape crossing "
        f"{'n/a' if numeric is None else f'{numeric:.4f}'} N m/rad",
    )


# -- the optimal study (beyond the paper; docs/optimal.md) -----------------------------------
NO_MORE_TOLERANCE = 1e-3  # "costs no more": within this fraction (the same run, replayed)
NEAR_OPTIMUM_RATIO = 1.05  # force feedback "within 5%" of the least its protocol allows
LIMITED_STRATEGIES = ("push_limited", "avoid", *FORCE_FEEDBACK.values())  # under the limits


def _no_more(a: float, b: float) -> bool:
    return a <= b * (1 + NO_MORE_TOLERANCE)


def _where(rows: Sequence[OptimalRow]) -> str:
    return f"{len(rows)} condition{'s' if len(rows) != 1 else ''}"


def free_optimum_is_least(rows: Sequence[OptimalRow]) -> Claim:
    """The free optimum is the least energy of a traversal: it costs no more than any strategy
    run under the same limits that traverses, on every condition that ran it."""
    own = [r for r in rows if r.free is not None and not r.free_shared]
    misses = []
    for row in own:
        free = row.optimum_mj("free")
        for label in LIMITED_STRATEGIES:
            e = row.energy(label)
            if e is not None and (free is None or not _no_more(free, e)):
                misses.append(f"{condition_text(row.condition)}: {label} {mj(e)} < {mj(free)}")
    return _claim(
        "The free optimum costs no more than any strategy under the same limits",
        None if not own else not misses,
        "; ".join(misses) if misses else f"on all {_where(own)} that ran it",
    )


def sensing_price_is_never_negative(rows: Sequence[OptimalRow]) -> Claim:
    """The after-sensing problem is the free one with the protocol's pushing imposed, so its
    optimum can cost no less; a negative price would be a free search that missed."""
    prices = [(r, p) for r in rows if (p := r.sensing_price_mj) is not None]
    negative = [f"{condition_text(r.condition)}: {mj(p)}" for r, p in prices if p < 0]
    values = [p for _, p in prices]
    evidence = (
        "; ".join(negative)
        if negative
        else "no condition ran both optima"
        if not values
        else f"the price of the protocol from {mj(min(values))} to {mj(max(values))} over "
        f"{_where([r for r, _ in prices])}"
    )
    return _claim(
        "The after-sensing optimum costs no less than the free optimum (sensing is never free)",
        None if not prices else not negative,
        evidence,
    )


def after_sensing_optimum_bounds_force_feedback(rows: Sequence[OptimalRow]) -> Claim:
    """The after-sensing optimum is the least force feedback could spend: it costs no more than
    force feedback with either tracker, on every condition."""
    checked, misses = 0, []
    for row in rows:
        after = row.optimum_mj("after_sensing")
        for tracker in TRACKERS:
            ff = row.force_feedback_mj(tracker)
            if ff is None:
                continue
            checked += 1
            if after is None or not _no_more(after, ff):
                misses.append(f"{condition_text(row.condition)}: {tracker} {mj(ff)} < {mj(after)}")
    return _claim(
        "The after-sensing optimum costs no more than force feedback (either tracker)",
        None if not checked else not misses,
        "; ".join(misses) if misses else f"{checked} force-feedback runs on {_where(rows)}",
    )


def force_feedback_near_optimum(
    rows: Sequence[OptimalRow], *, tracker: str, kind: str | None = None
) -> Claim:
    """Force feedback with ``tracker`` spends at most ``NEAR_OPTIMUM_RATIO`` times the
    after-sensing optimum on every condition of class ``kind`` (None: every condition); a run
    that does not traverse misses."""
    chosen = [r for r in rows if kind is None or r.condition.kind == kind]
    ratios = [(r, r.force_feedback_over_optimum(tracker)) for r in chosen]
    return _claim(
        f"Force feedback ({tracker}) spends within {NEAR_OPTIMUM_RATIO:g}x the after-sensing "
        f"optimum on every {'' if kind is None else f'{kind} '}condition",
        None if not chosen else all(q is not None and q <= NEAR_OPTIMUM_RATIO for _, q in ratios),
        ", ".join(
            f"{condition_text(r.condition)}: {'n/a' if q is None else f'{q:.3f}'}"
            for r, q in ratios
        ),
    )


def _beats_avoidance(rows: Sequence[OptimalRow], label: str, claim: str) -> Claim:
    """Whether run ``label`` costs less than avoidance wherever avoidance is the best fixed
    choice."""
    chosen = avoidance_is_best(rows)
    return _claim(
        claim,
        None if not chosen else all(r.beats(label, "avoid") for r in chosen),
        "; ".join(
            f"{condition_text(r.condition)}: {mj(r.energy(label))} vs {mj(r.energy('avoid'))}"
            for r in chosen
        )
        or "avoidance is never the best fixed choice",
    )


def force_feedback_beats_avoidance(rows: Sequence[OptimalRow], *, tracker: str) -> Claim:
    """Section 3.3, over the optimal study: wherever avoidance is the best fixed choice (the
    paper's stiff beams), force feedback with ``tracker`` costs less than it."""
    return _beats_avoidance(
        rows,
        FORCE_FEEDBACK[tracker],
        f"Force feedback ({tracker}) costs less than avoidance wherever avoidance is the best "
        "fixed choice",
    )


def protocol_allows_beating_avoidance(rows: Sequence[OptimalRow]) -> Claim:
    """Wherever avoidance is the best fixed choice, the after-sensing optimum costs less than
    it: some force-feedback controller could beat avoidance under the paper's protocol. Where
    it does not, none the search reached can."""
    return _beats_avoidance(
        rows,
        OPTIMUM["after_sensing"],
        "Under the paper's protocol force feedback could beat avoidance wherever avoidance is "
        "the best fixed choice (the after-sensing optimum costs less)",
    )


# -- the field study (beyond the paper; docs/model.md#beam-fields) ---------------------------
def force_feedback_beats_fixed_choice_on_fields(records: Sequence[RunRecord], label: str) -> Claim:
    """The paper's premise carried to cluttered terrain: across random fields of beam rows, the
    force-feedback run ``label`` spends less on average than the best fixed policy (always
    pitch or always roll, :func:`sim.reproduce.fields.best_fixed_policy`). A field it does not
    traverse fails the claim; undecided when no fixed choice traversed every field."""
    policy = best_fixed_policy(records)
    ours = next((t for t in strategy_totals(records) if t.label == label), None)
    versus = compare(records, label)
    ok = (
        None
        if policy is None or ours is None
        else ours.traversed == ours.runs
        and ours.mean_mj is not None
        and ours.mean_mj < policy.mean_mj
    )
    evidence = (
        "no fixed choice traversed every field"
        if policy is None or ours is None
        else f"{label} {mj(ours.mean_mj)} (traversed {ours.traversed} of {ours.runs} fields) vs "
        f"always {policy.strategy} {mj(policy.mean_mj)}, mean over {versus.fields} fields; "
        f"cheaper than it on {versus.beats_policy} and than each field's hindsight fixed "
        f"choice on {versus.beats_hindsight} of {versus.fields}"
    )
    return _claim(
        f"On random fields of beam rows {label} spends less than the best fixed choice (always "
        "pitch or always roll)",
        ok,
        evidence,
    )
