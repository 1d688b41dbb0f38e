"""``python -m sim.warmup``: what it builds and prints, cold and warm."""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from planner.cache import CACHE_ENV
from sim.config import ControlConfig, plan_pace
from sim.warmup import default_paces, shared_map, warm_caches

ROOT = Path(__file__).resolve().parents[2]


def run_warmup(cache: Path) -> list[str]:
    env = {**os.environ, CACHE_ENV: str(cache), "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "sim.warmup"], env=env, check=True, capture_output=True, text=True
    )
    lines = done.stdout.splitlines()
    assert lines[-1].startswith("warm in")
    return lines[:-1]


def test_the_warmup_warms_the_paces_force_feedback_plans_on():
    """The warm-up states plan_pace's rule itself (the strategy's import is heavy)."""
    assert default_paces() == [None, plan_pace(ControlConfig())]


def _stamps(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}


def test_a_warm_cache_is_only_read_and_described_as_warm_caches_does(planner_cache):
    # other tests may have added files (optima, other geometries) since the session's warm-up
    before = _stamps(planner_cache.folder)
    assert set(planner_cache.after) <= set(before)
    held = run_warmup(planner_cache.folder)
    assert held == planner_cache.held
    assert _stamps(planner_cache.folder) == before  # nothing built, nothing rewritten


@pytest.mark.slow
def test_a_cold_warmup_builds_every_file_a_run_reads(tmp_path, planner_cache):
    held = run_warmup(tmp_path)
    assert held == planner_cache.held
    files = sorted(p.name for p in tmp_path.iterdir() if p.is_file())
    assert files == sorted(p for p in planner_cache.after if (planner_cache.folder / p).is_file())
    os.environ[CACHE_ENV] = str(tmp_path)  # the strategy reads them, building nothing
    try:
        assert warm_caches() == held
    finally:
        os.environ[CACHE_ENV] = str(planner_cache.folder)
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == files


def test_shared_map_returns_maps_results_in_order():
    with ThreadPoolExecutor(1) as pool:
        items = list(range(40))
        assert shared_map(pool)(lambda i: i * i, items) == [i * i for i in items]
        assert shared_map(pool)(lambda i: i, []) == []
