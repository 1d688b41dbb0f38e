"""The report of a reproduction: markdown (the claims with their verdicts, then each section of
:data:`sim.reproduce.sections.SECTIONS`), the PNGs, and ``report.json`` holding every number it
was made from, from which the same page can be rendered again (docs/results.md)."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.avoidance import RollFloor
from sim.reproduce.computed import COMPUTED
from sim.reproduce.paper import PaperValues
from sim.reproduce.records import ComputedStudy, Measurements, RunRecord
from sim.reproduce.sections import SECTIONS
from sim.reproduce.verdicts import Claim, Verdict

REPORT_JSON = "report.json"
REPORT_MD = "report.md"
VERDICT_MARKS = {Verdict.HOLDS: "✅ holds", Verdict.DOES_NOT_HOLD: "❌ does not hold"}


@dataclass(frozen=True)
class Environment:
    """Where a reproduction ran: the processor, its core count, the software versions and the
    machine's 1-minute load average when it started (other jobs slow the wall time)."""

    processor: str
    cores: int | None
    versions: Mapping[str, str]
    load_average: float | None = None

    def text(self) -> str:
        cores = "" if self.cores is None else f", {self.cores} cores"
        load = "" if self.load_average is None else f", load {self.load_average:.1f} at the start"
        versions = ", ".join(f"{name} {v}" for name, v in self.versions.items())
        return f"{self.processor}{cores}{load}; {versions}"


@dataclass(frozen=True)
class Reproduction:
    """A finished reproduction: what it measured, what it decided, and how long it took."""

    measurements: Measurements
    claims: tuple[Claim, ...]
    wall_s: float
    workers: int
    environment: Environment
    paper: PaperValues

    @property
    def held(self) -> int:
        return sum(c.verdict == Verdict.HOLDS for c in self.claims)

    def to_json(self, *, plots: list[str]) -> dict[str, Any]:
        m = self.measurements
        return {
            "results": {name: [r.to_json() for r in recs] for name, recs in m.results.items()},
            **{s.name: _computed_json(s, m.value(s)) for s in COMPUTED},
            "roll_floor": dataclasses.asdict(m.roll_floor),  # SI: rad, J, m/s
            "claims": [c.to_json() for c in self.claims],
            "wall_s": self.wall_s,
            "workers": self.workers,
            "environment": {
                "processor": self.environment.processor,
                "cores": self.environment.cores,
                "versions": dict(self.environment.versions),
                "load_average": self.environment.load_average,
            },
            "plots": plots,
            "paper": dict(self.paper.raw),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Reproduction:
        env = data["environment"]
        return cls(
            measurements=Measurements(
                results={
                    name: tuple(RunRecord.from_json(r) for r in recs)
                    for name, recs in data["results"].items()
                },
                roll_floor=RollFloor(**data["roll_floor"]),
                computed={
                    s.name: s.from_json(data[s.name])
                    for s in COMPUTED
                    if data.get(s.name) is not None
                },
            ),
            claims=tuple(Claim.from_json(c) for c in data["claims"]),
            wall_s=data["wall_s"],
            workers=data["workers"],
            environment=Environment(
                env["processor"], env["cores"], dict(env["versions"]), env.get("load_average")
            ),
            paper=PaperValues(data["paper"]),
        )


def decide(m: Measurements) -> tuple[Claim, ...]:
    """Every section's claims, in the sections' order."""
    return tuple(claim for section in SECTIONS for claim in section.claims(m))


def markdown(rep: Reproduction, *, figures: str = "") -> str:
    """The report as markdown; ``figures`` prefixes the PNGs' links (their folder relative to
    the page, with a trailing slash; "" when they sit beside it)."""
    m = rep.measurements
    md = [
        "# beamsense: reproduction of the paper's studies",
        "",
        f"**{rep.held} of {len(rep.claims)} claims hold.** Verdicts are computed from our runs; "
        "the paper's values are shown beside ours, never used to compute them.",
        "",
        "| claim | verdict | evidence (ours) |",
        "|---|---|---|",
    ]
    for c in rep.claims:
        md.append(f"| {c.claim} | {VERDICT_MARKS.get(c.verdict, str(c.verdict))} | {c.evidence} |")
    md.append("")
    for section in SECTIONS:
        md += section.markdown(m, rep.paper, figures)
    failed = m.failed()
    if failed:
        md += ["## Failed runs", ""]
        md += [f"- {name} {dict(r.labels)}: {r.reason}" for name, r in failed]
        md.append("")
    md += [
        "---",
        f"Wall time: **{rep.wall_s:.1f} s** on {rep.workers} worker processes "
        f"({rep.environment.text()}).",
        "",
    ]
    return "\n".join(md)


def write_plots(rep: Reproduction, directory: Path) -> list[str]:
    """Every section's PNGs into ``directory``; their file names."""
    directory.mkdir(parents=True, exist_ok=True)
    return [
        name
        for section in SECTIONS
        for name in section.plots(rep.measurements, rep.paper, directory)
    ]


def write_report(rep: Reproduction, out: Path) -> Path:
    """report.md, report.json and the PNGs into ``out``; the path of report.md."""
    out.mkdir(parents=True, exist_ok=True)
    plots = write_plots(rep, out)
    (out / REPORT_MD).write_text(markdown(rep))
    payload = rep.to_json(plots=plots)
    (out / REPORT_JSON).write_text(json.dumps(payload, indent=1, default=_json_default))
    return out / REPORT_MD


def load_report(path: Path) -> Reproduction:
    """A reproduction from its report.json (``path`` the file or the folder holding it)."""
    if path.is_dir():
        path = path / REPORT_JSON
    return Reproduction.from_json(json.loads(path.read_text()))


def write_page(rep: Reproduction, page: Path, *, figures_dir: Path) -> Path:
    """The report as one markdown page at ``page``, its PNGs in ``figures_dir``, linked relative
    to the page (docs/results.md)."""
    write_plots(rep, figures_dir)
    prefix = Path(os.path.relpath(figures_dir, page.parent)).as_posix()
    preamble = (
        "<!-- Generated by `make reproduce` (sim/reproduce) from the run's report.json; "
        "do not edit by hand. -->\n"
    )
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(preamble + markdown(rep, figures="" if prefix == "." else prefix + "/"))
    return page


def _computed_json(study: ComputedStudy[Any], value: Any) -> dict[str, Any] | None:
    return None if value is None else study.to_json(value)


def _json_default(o: object) -> object:
    if isinstance(o, np.floating | np.integer):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")
