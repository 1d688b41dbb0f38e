"""Where the viewer's landscape and plan come from: ``planner.landscape`` and the result JSON.

The landscape is optional: when ``planner.landscape`` is not importable (or fails), the viewer
draws the frame, the paths and the marker without the cloud. The cloud is
``planner.landscape.landscape_summary``: the lowest fraction of the grid's states by energy,
thinned to ``max_points``.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LandscapeCloud:
    """Low-energy landscape states: ``points`` (N, 3) of (X m, alpha rad, beta rad), ``energy``
    (N,) J, for stiffness (k1, k2); ``label`` says where k came from (estimated or true)."""

    points: np.ndarray
    energy: np.ndarray
    k1: float
    k2: float
    label: str


def run_stiffness(result: dict[str, Any]) -> tuple[float, float, str] | None:
    """(k1, k2, label): the strategy's estimate when it made one, else the configured truth."""
    estimate = result.get("estimate") or {}
    if estimate.get("k1") is not None and estimate.get("k2") is not None:
        return float(estimate["k1"]), float(estimate["k2"]), "estimated"
    beams = (result.get("config") or {}).get("beams") or {}
    if beams.get("k1") is not None and beams.get("k2") is not None:
        return float(beams["k1"]), float(beams["k2"]), "true"
    return None


def plan_path(result: dict[str, Any]) -> np.ndarray | None:
    """``result["plan"]["path"]`` as (M, 3) rows of (X m, alpha rad, beta rad), or None.

    The planner writes columns ``x_m``, ``alpha_deg``, ``beta_deg`` (``planner.search``); columns
    in radians (``alpha_rad``, ``beta_rad``) and rows of three numbers (SI) are read too.
    """
    plan = result.get("plan") or {}
    path = plan.get("path")
    if not path:
        return None
    if isinstance(path, dict):
        cols = [_column(path, ("x_m",), ())]
        cols.append(_column(path, ("alpha_rad", "roll_rad"), ("alpha_deg", "roll_deg")))
        cols.append(_column(path, ("beta_rad", "pitch_rad"), ("beta_deg", "pitch_deg")))
        if any(c is None for c in cols):
            return None
        return np.stack(cols, axis=1)  # type: ignore[arg-type]
    arr = np.asarray(path, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 3:
        return None
    return arr[:, :3]


def _column(
    path: dict[str, Any], si: tuple[str, ...], degrees: tuple[str, ...]
) -> np.ndarray | None:
    for name in si:
        if name in path:
            return np.asarray(path[name], dtype=float)
    for name in degrees:
        if name in path:
            return np.radians(np.asarray(path[name], dtype=float))
    return None


class LandscapeProvider:
    """Landscape clouds from ``planner.landscape``; the k-independent geometry grid is loaded once
    (from the planner's disk cache) and kept here. Thread-safe; owned by the viewer."""

    def __init__(self, *, max_points: int = 3000) -> None:
        self.max_points = max_points
        self._grid: Any = None
        self._lock = threading.Lock()

    def _geometry_grid(self) -> Any:
        with self._lock:
            if self._grid is None:
                from planner.cache import cached_geometry_grid  # optional: imported late

                self._grid = cached_geometry_grid()
            return self._grid

    def cloud(self, k1: float, k2: float, label: str, fraction: float) -> LandscapeCloud | None:
        """The lowest ``fraction`` of states for (k1, k2), or None if the planner is unavailable."""
        try:
            from planner.landscape import build_landscape, landscape_summary

            landscape = build_landscape(self._geometry_grid(), k1=k1, k2=k2)
            summary = landscape_summary(
                landscape, max_points=self.max_points, low_fraction=min(max(fraction, 0.001), 1.0)
            )
        except Exception as exc:  # the layer is optional; say why it is missing
            log.info("landscape unavailable for k=(%s, %s): %s", k1, k2, exc)
            return None
        return LandscapeCloud(
            points=np.asarray(summary.points, dtype=float),
            energy=np.asarray(summary.energy, dtype=float),
            k1=k1,
            k2=k2,
            label=label,
        )
