"""A planned path and its serialisation into the result JSON's ``plan`` (docs/landscape.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.graph import ROLL_MODE_THRESHOLD, Mode


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned path from a start state to the target (paper section 2.6).

    ``states`` (n, 3): X m, alpha rad, beta rad on the grid; ``engaged`` (n, 2) bool beam flags;
    ``energy`` (n,) J eq 6 along the path; ``cost`` J the summed rises (the predicted mechanical
    energy cost); ``mode`` ``"pitch"`` or ``"roll"`` by the path's peak |alpha| against
    ``roll_threshold``; ``constraint`` the mode the search was restricted to (None = free);
    ``expanded`` node expansions; ``solve_s`` wall time of the search, ``heuristic_s`` of its
    heuristic (not included in ``solve_s``).
    """

    states: np.ndarray
    engaged: np.ndarray
    energy: np.ndarray
    cost: float
    mode: Mode
    peak_roll: float
    roll_threshold: float
    constraint: Mode | None
    k1: float
    k2: float
    expanded: int
    solve_s: float
    heuristic_s: float
    edge_cost: np.ndarray | None = None  # (n - 1,) J; None: the rises of ``energy``
    dissipation: float = 0.0  # J of ``cost`` that is beam damping (a search with a pace)

    @property
    def cost_mj(self) -> float:
        return 1e3 * self.cost

    @property
    def edge_costs(self) -> np.ndarray:
        """(n - 1,) J along the path: max(0, E(next) - E(cur)), plus the beams' damping when
        the search had a pace; their sum is ``cost``."""
        if self.edge_cost is not None:
            return self.edge_cost
        return np.maximum(np.diff(self.energy), 0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able: the result JSON's ``plan`` (docs/api.md), angles in degrees."""
        return {
            "predicted_cost_mj": self.cost_mj,
            "predicted_dissipation_mj": 1e3 * self.dissipation,
            "mode": self.mode,
            "constraint": self.constraint,
            "peak_roll_deg": math.degrees(self.peak_roll),
            "k1": self.k1,
            "k2": self.k2,
            "expanded": self.expanded,
            "solve_s": self.solve_s,
            "heuristic_s": self.heuristic_s,
            "path": {
                "x_m": self.states[:, 0].tolist(),
                "alpha_deg": np.degrees(self.states[:, 1]).tolist(),
                "beta_deg": np.degrees(self.states[:, 2]).tolist(),
                "engaged1": self.engaged[:, 0].tolist(),
                "engaged2": self.engaged[:, 1].tolist(),
                "energy_mj": (1e3 * self.energy).tolist(),
            },
        }


def path_mode(alpha: np.ndarray, *, roll_threshold: float = ROLL_MODE_THRESHOLD) -> Mode:
    """``"roll"`` if the peak |alpha| along the path reaches ``roll_threshold``, else ``"pitch"``."""
    peak = float(np.max(np.abs(alpha))) if len(alpha) else 0.0
    return "roll" if peak >= roll_threshold - 1e-12 else "pitch"
