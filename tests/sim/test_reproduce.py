"""Issue 5: a reduced reproduction end to end, its report's structure and its verdicts against the
numbers in report.json."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim.cli",
            "reproduce",
            "table4",
            "table3",
            "fig8",
            "ksweep",
            "table1",
            "adaptive",
            "k0",
            "--out",
            str(out),
            "--trials",
            "1",
            "--workers",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "runs" in proc.stderr and "claims hold" in proc.stderr  # progress and summary
    return out, json.loads((out / "report.json").read_text()), (out / "report.md").read_text()


def test_report_has_tables_plots_and_wall_time(report):
    out, data, md = report
    assert set(data["results"]) == {"table4", "table3", "fig8", "ksweep", "table1", "adaptive"}
    assert len(data["results"]["table4"]) == 8 and len(data["results"]["table3"]) == 4
    assert sorted(r["labels"]["delay_ms"] for r in data["results"]["fig8"]) == [
        100,
        200,
        320,
        480,
        640,
    ]
    assert "### Stiff beams: where force feedback's energy goes" in md
    for png in ("table4_energy.png", "table4_series.png", "fig8.png", "table3.png", "ksweep.png"):
        assert (out / png).stat().st_size > 5000
        assert f"({png})" in md
    assert "## Table 4: energy cost per strategy" in md and "Wall time:" in md
    assert data["wall_s"] > 0 and data["k0"]["numeric"] > 0
    # the paper's values appear beside ours, read from the data file
    assert "185.2 mJ" in md and "0.146" in md


def _t4(data, strategy, beams):
    (r,) = [
        r
        for r in data["results"]["table4"]
        if r["labels"] == {"strategy": strategy, "beams": beams}
    ]
    return r


def test_verdicts_follow_the_numbers_in_report_json(report):
    _, data, md = report
    claims = {c["claim"]: c["verdict"] for c in data["claims"]}
    stuck = _t4(data, "push_limited", "stiff")["outcome"] == "stuck"
    assert claims["Pushing with force limits is stuck in front of stiff beams"] == (
        "holds" if stuck else "does not hold"
    )
    avoid = [_t4(data, "avoid", b)["energy"]["total_mj"] for b in ("stiff", "flimsy")]
    same = abs(avoid[0] - avoid[1]) <= 0.02 * max(avoid)
    assert claims["Obstacle avoidance costs the same on both beam types"] == (
        "holds" if same else "does not hold"
    )
    ff = _t4(data, "force_feedback", "stiff")["energy"]["total_mj"]
    others = [_t4(data, s, "stiff")["energy"]["total_mj"] for s in ("push", "avoid")]
    assert claims["Force feedback is the cheapest way through stiff beams"] == (
        "holds" if ff < min(others) else "does not hold"
    )
    delays = sorted(
        (r for r in data["results"]["fig8"] if r["labels"]["delay_ms"] in (320, 480, 640)),
        key=lambda r: r["labels"]["delay_ms"],
    )
    e = [r["energy"]["total_mj"] for r in delays]
    rises = e[0] < e[1] < e[2] and all(r["outcome"] == "traversed" for r in delays)
    key = "Energy cost rises with sensorimotor delay (and every run traverses)"
    assert claims[key] == ("holds" if rises else "does not hold")
    rolls = [
        _t4(data, s, "stiff")["energy"]["by_actuator_mj"]["roll"]
        for s in ("force_feedback", "avoid")
    ]
    key = "The beams help the force-feedback robot roll: its roll costs less than avoidance's"
    assert claims[key] == ("holds" if rolls[0] < rolls[1] else "does not hold")
    for c in data["claims"]:
        assert c["claim"] in md and c["evidence"]


def test_stiffness_sweep_covers_every_strategy_and_shows_the_mode(report):
    _, data, md = report
    recs = data["results"]["ksweep"]
    labels = {r["labels"]["strategy"] for r in recs}
    assert labels == {"push", "avoid", "force_feedback", "force_feedback, quasi-static plan"}
    assert len(recs) == 40 and all(r["outcome"] == "traversed" for r in recs)
    ff = {r["labels"]["k"]: r for r in recs if r["labels"]["strategy"] == "force_feedback"}
    assert ff[0.005]["mode"] == "pitch" and ff[1.0]["mode"] == "roll"
    assert "## Beyond the paper: energy vs beam stiffness" in md
    row = next(line for line in md.splitlines() if line.startswith("| 0.2 |"))
    assert f"{ff[0.2]['energy']['total_mj']:.1f} mJ, roll" in row


def test_adaptive_window_section_compares_with_the_fixed_one(report):
    _, data, md = report
    adaptive = data["results"]["adaptive"]
    assert len(adaptive) == 5 and all(r["config"]["sensing"]["adaptive"] for r in adaptive)
    assert not any(r["config"]["sensing"]["adaptive"] for r in data["results"]["table1"])
    assert "## Beyond the paper: the adaptive sensing window" in md
    rows = [line for line in md.splitlines() if line.startswith("| 2 Hz, 1 mm |")]
    assert len(rows) == 1 and rows[0].count("%") == 6  # both windows filled for a shared condition
    for r in adaptive:  # the adaptive window never leaves a beam unobserved here
        assert all(e is not None for e in r["estimate"]["relative_error"])
