"""A section of the report: the claims it decides, the figures it draws and the markdown it
writes, each from the measurements (and, for display, the paper's values). The report lists
its sections in order in :data:`sim.reproduce.sections.SECTIONS`; a new study adds a module
with its section and one line there. Every function returns nothing when the studies it reads
were not run."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from sim.reproduce.paper import PaperValues
from sim.reproduce.records import Measurements
from sim.reproduce.verdicts import Claim

ClaimsFn = Callable[[Measurements], list[Claim]]
PlotsFn = Callable[[Measurements, PaperValues, Path], list[str]]  # -> file names written
MarkdownFn = Callable[[Measurements, PaperValues, str], list[str]]  # figures' link prefix -> lines


def no_claims(m: Measurements) -> list[Claim]:
    return []


def no_plots(m: Measurements, paper: PaperValues, directory: Path) -> list[str]:
    return []


@dataclass(frozen=True)
class Section:
    name: str
    markdown: MarkdownFn
    claims: ClaimsFn = no_claims
    plots: PlotsFn = no_plots


def image(alt: str, name: str, figures: str) -> str:
    """A markdown image of the PNG ``name``, linked relative to the page (``figures`` is the
    folder prefix, "" beside the page)."""
    return f"![{alt}]({figures}{name})"
