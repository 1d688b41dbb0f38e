"""Render a reproduction's report.json as the project's results page: docs/results.md with its
PNGs in docs/results/, linked relative to the page so they work on GitHub.

    python -m sim.reproduce.publish reports/latest   # what ``make reproduce`` runs after the run
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.reproduce.report import load_report, write_page

DOCS_PAGE = Path("docs/results.md")
DOCS_FIGURES = Path("docs/results")


def publish(report: Path, *, page: Path = DOCS_PAGE, figures_dir: Path = DOCS_FIGURES) -> Path:
    """docs/results.md (``page``) and its PNGs (``figures_dir``) from ``report`` (a report.json
    or the folder holding it)."""
    return write_page(load_report(report), page, figures_dir=figures_dir)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.reproduce.publish", description=__doc__)
    parser.add_argument("report", type=Path, help="a reproduction's folder or its report.json")
    parser.add_argument("--page", type=Path, default=DOCS_PAGE)
    parser.add_argument("--figures", type=Path, default=DOCS_FIGURES)
    args = parser.parse_args(argv)
    page = publish(args.report, page=args.page, figures_dir=args.figures)
    print(f"wrote {page} and its figures in {args.figures}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
