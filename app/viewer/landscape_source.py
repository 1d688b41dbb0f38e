"""Where the viewer's landscape and plan come from: ``planner.landscape`` and the result JSON.

The landscape is optional: when ``planner.landscape`` is not importable (or fails), the viewer
draws the frame, the paths and the marker without the cloud.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LandscapeCloud:
    """Subsampled landscape states: ``points`` (N, 3) of (X m, alpha rad, beta rad), ``energy``
    (N,) in the planner's unit, for stiffness (k1, k2); ``label`` says where k came from."""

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

    Accepts rows of 3 numbers, or a dict of columns (``x_m``/``X``, ``alpha_rad``/``alpha``,
    ``beta_rad``/``beta``).
    """
    plan = result.get("plan") or {}
    path = plan.get("path")
    if not path:
        return None
    if isinstance(path, dict):
        cols = []
        for names in (
            ("x_m", "X", "x"),
            ("alpha_rad", "alpha", "roll_rad"),
            ("beta_rad", "beta", "pitch_rad"),
        ):
            col = next((path[n] for n in names if n in path), None)
            if col is None:
                return None
            cols.append(np.asarray(col, dtype=float))
        return np.stack(cols, axis=1)
    arr = np.asarray(path, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 3:
        return None
    return arr[:, :3]


def load_landscape(k1: float, k2: float, label: str) -> LandscapeCloud | None:
    """The landscape summary for (k1, k2) from ``planner.landscape``, or None if unavailable."""
    try:
        points, energy = _summary(round(k1, 6), round(k2, 6))
    except Exception as exc:  # the layer is optional; say why it is missing
        log.info("landscape unavailable for k=(%s, %s): %s", k1, k2, exc)
        return None
    return LandscapeCloud(points=points, energy=energy, k1=k1, k2=k2, label=label)


@lru_cache(maxsize=16)
def _summary(k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    from planner import landscape  # optional dependency, imported late on purpose

    summary = landscape.summary(k1=k1, k2=k2)
    points = np.asarray(summary["points"], dtype=float)
    return points[:, :3], points[:, 3]
