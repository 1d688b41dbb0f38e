"""The report's machinery without simulating: records round-trip through report.json exactly, a
reproduction of every study renders every section, the docs page links its figures relative to
itself, report.json diffs ignore timings only, and the package has no import cycle."""

from __future__ import annotations

import ast
import dataclasses
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

import sim.reproduce
from sim.field import field_rows
from sim.reproduce.compare import compare_files, diff, ulps_apart
from sim.reproduce.computed import COMPUTED
from sim.reproduce.paper import paper_values
from sim.reproduce.records import (
    Classification,
    EstimateRecord,
    LabelValue,
    Measurements,
    RefinementRecord,
    RowRecord,
    RunRecord,
    RunSummary,
    Series,
)
from sim.reproduce.report import (
    Environment,
    Reproduction,
    decide,
    load_report,
    markdown,
    write_page,
    write_report,
)
from sim.reproduce.sections import SECTIONS
from sim.result import Energy
from sim.studies import COMPUTED_STUDIES, get_study, study_names
from tests.sim.test_reproduce_optimal import optimum
from tests.sim.test_reproduce_verdicts import FLOOR, k0_record

ENV = Environment("x86_64", 2, {"beamsense": "0", "python": "3.11"}, load_average=3.0)


def full_record(labels: dict[str, LabelValue], config, *, i: int, series: bool) -> RunRecord:
    """A record with every field set, its numbers varying with ``i``."""
    estimated = config.strategy == "force_feedback"
    return RunRecord(
        labels=labels,
        config=config,
        outcome="traversed",
        reason=f"passed the beams at t = {8 + i / 10:.2f} s",
        energy=Energy(
            x_mj=5.0 + i,
            roll_mj=12.0 + 0.1 * i,
            pitch_mj=1.0 / (i + 3),  # not a short decimal: the JSON must keep it exactly
            by_phase_mj={"approach": 1.3, "sensing_and_delay": 5.9, "traversal": 10.0 + i},
        ),
        estimate=EstimateRecord(
            k1=config.beams.k1 * (1 + 0.01 * (i % 7)),
            k2=None if i % 5 == 4 else config.beams.k2 * (1 - 0.02 * (i % 3)),
            method="direct",
            residual=0.09,
            samples=5,
            solve_s=0.006,
            sensing_time_used_s=0.1,
            estimated_at_s=1.48,
            relative_error=(0.01, None),
        )
        if estimated
        else None,
        classification=Classification("stiff", "stiff", 0.0113) if estimated else None,
        mode=("roll" if i % 2 else "pitch") if estimated else None,
        summary=RunSummary(
            outcome="traversed",
            reason="",
            energy_mj=18.0 + i,
            sim_time_s=9.3,
            wall_s=4.6,
            first_contact_s=1.38,
            peak_contact_force_n=1.6,
            peak_resistive_force_n=1.3,
            pitch_min_deg=-7.0,
            pitch_max_deg=1.0,
            roll_min_deg=-35.8,
            roll_max_deg=0.35,
            final_x_m=0.25,
            mode=None,
            k1_hat=None,
            k2_hat=None,
        ),
        wall_s=4.6,
        plan_cost_mj=8.4 if estimated else None,
        series=Series(*(tuple(float(t + n) for t in range(50)) for n in range(5)))
        if series
        else None,
        optimum=optimum(config.optimal.problem, 18.0 + i) if config.strategy == "optimal" else None,
        refinement=RefinementRecord("roll: cma", 12.0, 14.0, "traversed", 24, 21.0)
        if estimated and config.control.tracker == "refined"
        else None,
        rows=field_records(config, i=i) if config.field.count else None,
    )


def field_records(config, *, i: int) -> tuple[RowRecord, ...]:
    """A field run's rows: each its drawn beams, an energy, and for force feedback a mode, an
    estimate and a classification; an optimal row its optimum."""
    estimated = config.strategy == "force_feedback"
    return tuple(
        RowRecord(
            k1=row.k1,
            k2=row.k2,
            reached=True,
            energy_mj=4.0 + i + r,
            mode=("roll" if row.k1 + row.k2 > 0.05 else "pitch") if estimated else None,
            estimate=EstimateRecord(
                k1=row.k1 * 1.02,
                k2=None if r == 4 else row.k2 * 0.97,
                method="direct",
                residual=0.01,
                samples=5,
                solve_s=0.006,
                sensing_time_used_s=0.1,
                estimated_at_s=1.4 + r,
                relative_error=(0.02, None if r == 4 else 0.03),
            )
            if estimated
            else None,
            classification=Classification("stiff", "flimsy", 0.0185) if estimated else None,
            optimum=optimum("free", 15.0 + r) if config.strategy == "optimal" else None,
        )
        for r, row in enumerate(field_rows(config))
    )


@pytest.fixture(scope="module")
def every_study() -> Reproduction:
    """A synthetic reproduction of every study (one trial), one failed run, and k0."""
    results = {}
    for name in study_names():
        runs = get_study(name, trials=1).runs
        results[name] = tuple(
            full_record(run.labels, run.config, i=i, series=name == "table4")
            for i, run in enumerate(runs)
        )
    broken = get_study("ksweep").runs[0]
    results["ksweep"] = (
        RunRecord(broken.labels, broken.config, "failed", "RuntimeError: diverged"),
        *results["ksweep"][1:],
    )
    m = Measurements(results=results, roll_floor=FLOOR, computed={"k0": k0_record(0.0185)})
    return Reproduction(m, decide(m), 12.5, 2, ENV, paper_values())


@pytest.fixture(scope="module")
def written(every_study, tmp_path_factory) -> Path:
    """``every_study`` written as a report into report/."""
    folder = tmp_path_factory.mktemp("written")
    write_report(every_study, folder / "report")
    return folder


def test_report_json_round_trips_exactly(every_study, written):
    again = load_report(written / "report")
    assert again == every_study
    # the stored numbers are the records' numbers, to the last bit
    stored = json.loads((written / "report" / "report.json").read_text())
    pitch = stored["results"]["table4"][1]["energy"]["by_actuator_mj"]["pitch"]
    assert pitch == 1.0 / 4


def test_failed_run_round_trips_with_nothing_but_its_reason():
    run = get_study("fig8").runs[0]
    failed = RunRecord(run.labels, run.config, "failed", "ValueError: bad")
    data = json.loads(json.dumps(failed.to_json()))
    assert data["energy"] is None and "series" not in data
    assert RunRecord.from_json(data) == failed


def test_every_section_renders_and_every_figure_is_linked(every_study, written):
    md = (written / "report" / "report.md").read_text()
    for heading in (
        "## Table 4: energy cost per strategy",
        "### Stiff beams: where force feedback's energy goes",
        "### Section 3.1.1: pushing without limits",
        "## Table 1: estimation vs oscillation frequency (A = 1 mm)",
        "## Table 3: estimation vs sensing time (f = 2 Hz, A = 1 mm)",
        "## Figure 8: energy vs sensorimotor delay (stiff beams)",
        "## Beyond the paper: the adaptive sensing window",
        "## Beyond the paper: energy vs beam stiffness",
        "## Critical stiffness k0",
        "## Beyond the paper: every strategy against the optimum",
        "## Force feedback versus avoidance",
        "## Beyond the paper: random fields of beam rows",
        "### Force feedback row by row: estimates and modes",
        "### The optimiser's reference",
        "## Failed runs",
    ):
        assert heading in md
    assert "- ksweep {'strategy': 'push', 'k': 0.005}: RuntimeError: diverged" in md
    assert (
        "Wall time: **12.5 s** on 2 worker processes (x86_64, 2 cores, load 3.0 at the start;" in md
    )
    stored = json.loads((written / "report" / "report.json").read_text())
    linked = re.findall(r"\]\(([^)]+\.png)\)", md)
    assert sorted(linked) == sorted(stored["plots"])
    assert len(linked) == 12
    for name in linked:
        assert (written / "report" / name).stat().st_size > 5000
    # every claim is in the table, with its verdict
    assert len(every_study.claims) == 12 + 8 + 3 + 2  # the paper's, the optimal and field studies'
    for claim in every_study.claims:
        assert f"| {claim.claim} |" in md


def test_the_papers_values_come_from_the_data_file(every_study):
    md = markdown(every_study)
    assert "| push | 17.3 mJ | 185.2 mJ | 18.4 mJ | 14.8 mJ |" in md
    assert "| push_limited | 19.4 mJ | failure | 20.5 mJ | 14.8 mJ |" in md
    assert "| stiff: pitch range | -7.0 to 1.0 deg | -37 to 38 deg |" in md
    assert "0.146 N m/rad" in md


def test_the_docs_page_links_its_figures_relative_to_itself(every_study, tmp_path):
    m = every_study.measurements
    fig8 = dataclasses.replace(m, results={"fig8": m.records("fig8")})
    rep = dataclasses.replace(every_study, measurements=fig8, claims=decide(fig8))
    page = write_page(
        rep, tmp_path / "docs" / "results.md", figures_dir=tmp_path / "docs" / "results"
    )
    md = page.read_text()
    links = re.findall(r"\]\(([^)]+)\)", md)
    assert links == ["results/fig8.png"]
    for link in links:
        assert (page.parent / link).is_file()
    assert md.startswith("<!-- Generated by `make reproduce`")


def test_every_computed_study_of_sim_studies_has_a_computation():
    assert [s.name for s in COMPUTED] == list(COMPUTED_STUDIES)


def test_sections_are_named_once_and_return_nothing_without_their_studies(tmp_path):
    names = [s.name for s in SECTIONS]
    assert len(names) == len(set(names))
    empty = Measurements(results={}, roll_floor=FLOOR)
    for section in SECTIONS:
        assert section.claims(empty) == []
        assert section.plots(empty, paper_values(), tmp_path) == []
        assert section.markdown(empty, paper_values(), "") == []


# -- compare ------------------------------------------------------------------------------------
def test_compare_ignores_timings_and_the_machine_only():
    old = {"wall_s": 1.0, "workers": 2, "a": {"solve_s": 3.0, "sim_time_s": 9.3, "x": [1.0, "s"]}}
    new = {"wall_s": 9.0, "workers": 1, "a": {"solve_s": 4.0, "sim_time_s": 9.3, "x": [1.0, "s"]}}
    assert list(diff(old, new)) == []
    new["a"]["sim_time_s"] = 9.4  # simulated time is a result, not a timing
    (d,) = diff(old, new)
    assert (d.path, d.kind, d.old, d.new) == ("a.sim_time_s", "changed", 9.3, 9.4)


def test_compare_reports_removed_added_length_and_type_changes():
    old = {"a": 1, "b": [1, 2], "c": None, "plots": ["x.png", "y.png"]}
    new = {"b": [1], "c": 0.0, "d": True, "plots": ["y.png", "x.png"]}
    found = {(d.path, d.kind) for d in diff(old, new)}
    assert found == {("a", "removed"), ("b (length)", "changed"), ("c", "changed"), ("d", "added")}


def test_compare_float_tolerance_in_last_places():
    a = 21.488644393897818
    b = math.nextafter(a, math.inf)
    assert ulps_apart(a, b) == 1
    assert len(list(diff({"e": a}, {"e": b}))) == 1
    assert list(diff({"e": a}, {"e": b}, ulps=1)) == []
    assert list(diff({"e": math.nan}, {"e": math.nan})) == []


def test_compare_files_of_one_report_finds_nothing(every_study, written, tmp_path):
    plots = json.loads((written / "report" / "report.json").read_text())["plots"]
    later = dataclasses.replace(every_study, wall_s=99.0, workers=8)
    (tmp_path / "report.json").write_text(json.dumps(later.to_json(plots=plots[::-1])))
    assert compare_files(written / "report", tmp_path / "report.json") == []
    changed = dataclasses.replace(every_study, claims=every_study.claims[1:])
    (tmp_path / "report.json").write_text(json.dumps(changed.to_json(plots=plots)))
    assert compare_files(written / "report", tmp_path / "report.json")


# -- structure -----------------------------------------------------------------------------------
def _imports(path: Path) -> set[str]:
    """The sim.reproduce modules ``path`` imports (``from sim.reproduce import x`` imports the
    package itself, which imports every module: a cycle for any module it reaches)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("sim.reproduce"):
            found.add(node.module or "")
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("sim.reproduce")}
    return found


def test_the_package_has_no_import_cycle():
    root = Path(sim.reproduce.__file__).parent
    graph = {}
    for path in root.rglob("*.py"):
        name = ".".join(path.relative_to(root.parent.parent).with_suffix("").parts)
        graph[name.removesuffix(".__init__")] = _imports(path)
    assert {"sim.reproduce.records", "sim.reproduce.sections.strategies"} <= set(graph)

    def visit(node: str, path: tuple[str, ...]) -> None:
        for dep in graph.get(node, ()):
            assert dep not in path, f"import cycle: {' -> '.join((*path, dep))}"
            visit(dep, (*path, dep))

    for module in graph:
        visit(module, (module,))


def test_a_pool_worker_does_not_import_the_report():
    """A reproduction's worker imports sim.reproduce.running (run_one): not the analysis, the
    report or matplotlib, which only the reproduction's own process needs."""
    code = (
        "import sys, sim.reproduce.running; "
        "print(sorted(m for m in ('matplotlib', 'sim.reproduce.report', 'sim.reproduce.analysis')"
        " if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        check=True,
        capture_output=True,
        text=True,
        cwd=Path(sim.reproduce.__file__).parents[2],
    )
    assert out.stdout.strip() == "[]"


def test_docstrings_cite_the_paper_or_the_docs_not_a_design_brief():
    root = Path(sim.reproduce.__file__).parent
    for path in [*root.rglob("*.py"), root.parent / "studies.py"]:
        assert "DESIGN" not in path.read_text(), path
