"""The PE landscape's beam deflections against MuJoCo (docs/landscape.md): the body held
quasi-statically at the poses of a planned pitch-mode path and a planned roll-mode path (whose beams
are first pressed, then released as it rolls), theta agrees within 2 degrees."""

from __future__ import annotations

import numpy as np
import pytest

from planner.astar import plan_path
from planner.cache import cached_geometry_grid
from planner.geometry import beam_angles_along_path
from planner.landscape import build_landscape
from sim.probe import beam_angles_along


@pytest.fixture(scope="module")
def grid():
    return cached_geometry_grid()


def _approach(x0: float) -> np.ndarray:
    """Level poses from X = -0.1 m (clear of the beams) up to x0, 2 mm apart."""
    x = np.arange(-0.1, x0 - 1e-9, 0.002)
    return np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)


@pytest.mark.parametrize(
    ("k", "x0", "engaged", "mode"),
    [(0.01, -0.1, (False, False), "pitch"), (0.2, -0.044, (True, True), "roll")],
)
def test_landscape_theta_matches_mujoco_along_planned_paths(grid, k, x0, engaged, mode):
    plan = plan_path(build_landscape(grid, k1=k, k2=k), x=x0, alpha=0.0, beta=0.0, engaged=engaged)
    assert plan.mode == mode
    approach = _approach(x0)
    states = np.concatenate([approach, plan.states])
    theta_model, flags = beam_angles_along_path(
        x=states[:, 0], alpha=states[:, 1], beta=states[:, 2]
    )
    theta_mujoco = beam_angles_along(states, k=k)
    error_deg = np.degrees(np.abs(theta_model - theta_mujoco))
    assert np.max(error_deg) < 2.0
    # the comparison is not vacuous: the beams were really pushed along the path
    assert np.degrees(theta_mujoco.max()) > (45 if mode == "pitch" else 5)
    if mode == "roll":
        start = len(approach)
        assert flags[start].all() and not flags[-1].any()  # pressed, then released by rolling
        assert np.degrees(theta_mujoco[-1]).max() < 0.5
