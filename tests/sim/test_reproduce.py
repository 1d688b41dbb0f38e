"""A reduced reproduction end to end (table 4 and k0, through ``beamsense reproduce``): its
report, and each claim's verdict against what it must be for these runs, stated here by hand
with the reason, not recomputed with the verdicts' rules."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import pytest

from sim.reproduce.publish import publish
from sim.reproduce.running import Progress

# The verdict each claim must get from table 4's eight runs and k0, and why.
EXPECTED = {
    # |F_X| <= 1 N cannot push over 0.2 N m/rad beams (the paper's 3.1.2, our baseline tests)
    "Pushing with force limits is stuck in front of stiff beams": "holds",
    # pushing without limits works the beams over; twenty times stiffer costs far more
    "Pushing without limits traverses stiff beams at a far higher cost than flimsy ones": "holds",
    # avoidance never touches the beams, so their stiffness never enters its run
    "Obstacle avoidance costs the same on both beam types": "holds",
    # it must roll through the gap too, so it pays the roll floor avoidance nearly meets, plus
    # the pushing of sensing and delay (docs/strategies.md)
    "Force feedback is the cheapest way through stiff beams": "does not hold",
    # leaning on the wound-up beams: its roll actuator spends less than avoidance's
    "The beams help the force-feedback robot roll: its roll costs less than avoidance's": "holds",
    # on flimsy beams it pitches over them, as pushing does, instead of rolling around them
    "On flimsy beams force feedback costs about what pushing costs (within 25%) and less than "
    "avoidance": "holds",
    # k0 of our landscape lies between the beams' 0.01 and 0.2 N m/rad (docs/landscape.md)
    "The critical stiffness separates flimsy (0.01) from stiff (0.2) beams": "holds",
}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    proc = subprocess.run(
        [sys.executable, "-m", "sim.cli", "reproduce", "table4", "k0", "--out", str(out)]
        + ["--trials", "1", "--workers", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "8/8 runs" in proc.stderr  # the progress bar
    assert "6/7 claims hold" in proc.stderr
    return out, json.loads((out / "report.json").read_text()), (out / "report.md").read_text()


def test_each_claim_gets_the_verdict_these_runs_must_give(report):
    _, data, md = report
    assert {c["claim"]: c["verdict"] for c in data["claims"]} == EXPECTED
    assert "**6 of 7 claims hold.**" in md


def _t4(data, strategy, beams):
    (r,) = [
        r
        for r in data["results"]["table4"]
        if r["labels"] == {"strategy": strategy, "beams": beams}
    ]
    return r


def test_avoidance_runs_the_same_on_either_beam_type_to_the_last_bit(report):
    _, data, _ = report
    stiff, flimsy = (_t4(data, "avoid", b) for b in ("stiff", "flimsy"))
    assert stiff["energy"] == flimsy["energy"] and stiff["summary"]["peak_contact_force_n"] == 0


def test_force_feedback_switches_mode_with_the_beams(report):
    _, data, _ = report
    assert _t4(data, "force_feedback", "stiff")["mode"] == "roll"
    assert _t4(data, "force_feedback", "flimsy")["mode"] == "pitch"


def test_report_has_tables_plots_paper_values_and_wall_time(report):
    out, data, md = report
    assert set(data["results"]) == {"table4"} and len(data["results"]["table4"]) == 8
    assert data["k0"]["closed_form"] < data["k0"]["numeric"]  # docs/landscape.md
    for png in ("table4_energy.png", "table4_series.png"):
        assert (out / png).stat().st_size > 5000 and f"({png})" in md
    for heading in (
        "## Table 4: energy cost per strategy",
        "### Stiff beams: where force feedback's energy goes",
        "### Section 3.1.1: pushing without limits",
        "## Critical stiffness k0",
    ):
        assert heading in md
    assert "185.2 mJ" in md and "0.146 N m/rad" in md  # read from paper_values.json
    assert data["wall_s"] > 0 and "Wall time:" in md
    assert all(c["evidence"] and f"| {c['claim']} |" in md for c in data["claims"])


def test_publish_renders_the_same_report_as_a_docs_page(report, tmp_path):
    out, _, md = report
    page = publish(out, page=tmp_path / "results.md", figures_dir=tmp_path / "results")
    text = page.read_text()
    assert text.endswith(md.replace("](table4_", "](results/table4_"))
    assert (tmp_path / "results" / "table4_series.png").is_file()


def test_the_eta_counts_each_kind_of_run_at_its_own_rate():
    """Optimisations run first and take far longer than single simulations: the ETA takes each
    kind's mean run time over the workers, and counts, rather than guesses, the runs of a kind
    not yet timed."""
    stream = io.StringIO()  # not a terminal: a line per decile, here per run
    progress = Progress(5, stream, kinds=[2, 2, 0, 0, 0], workers=2)
    progress.step("a", kind=2, run_s=10.0)
    progress.step("b", kind=2, run_s=20.0)
    progress.step("c", kind=0, run_s=1.0)
    progress.step("d", kind=0, run_s=None)  # failed: no time
    progress.step("e", kind=0, run_s=3.0)
    etas = [line.split("ETA ", 1)[1].rsplit(" ", 1)[0] for line in stream.getvalue().splitlines()]
    assert etas == [
        "   5 s + 3 runs not yet timed",  # one optimisation left at 10 s, on 2 workers
        "   0 s + 3 runs not yet timed",
        "   1 s",  # two left at 1 s each, on 2 workers
        "   0 s",
        "   0 s",
    ]
    plain = io.StringIO()
    uniform = Progress(4, plain)  # without kinds: the rate over all runs
    uniform.step("x")
    assert "ETA " in plain.getvalue() and "not yet timed" not in plain.getvalue()
