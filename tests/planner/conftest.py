"""Shared planner fixtures: one coarse geometry grid per session (GEO and COARSE in grids.py)."""

from __future__ import annotations

import pytest

from planner.geometry import build_geometry_grid
from tests.planner.grids import COARSE, GEO


@pytest.fixture(scope="session")
def coarse():
    return build_geometry_grid(geometry=GEO, grid=COARSE)
