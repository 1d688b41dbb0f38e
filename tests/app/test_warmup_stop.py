"""Stopping the start-up warm-up ends every process it started (a real ``python -m sim.warmup``
on an empty cache, whose pool spawns a second process)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from app.warmup import PlannerWarmup
from planner.cache import CACHE_ENV


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes in process group ``pgid``, from /proc."""
    members = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            members.append(int(stat.parent.name))
    return members


def test_stopping_the_warm_up_ends_its_pool_process_too(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    warmup = PlannerWarmup()
    warmup.start()
    pgid = warmup.pid
    assert pgid is not None
    deadline = time.monotonic() + 60
    while len(group_members(pgid)) < 2:  # the warm-up and its pool's process
        if time.monotonic() > deadline or warmup.status != "warming":
            warmup.stop()
            pytest.fail(f"the warm-up's pool never started (status {warmup.status})")
        time.sleep(0.05)
    warmup.stop()
    deadline = time.monotonic() + 10
    while group_members(pgid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert group_members(pgid) == []
    assert warmup.status == "off"
