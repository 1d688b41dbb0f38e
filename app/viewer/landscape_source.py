"""Where the viewer's landscape and plan come from: ``planner.landscape`` and the result JSON.

The cloud is ``planner.landscape.landscape_summary`` (docs/landscape.md): the lowest fraction of
the grid's states by energy, thinned to ``max_points``. The view (:class:`LandscapeView`) is the
whole display-energy grid relative to the run's start, with every X's slice image and basins and
the isosurfaces, computed once per run on the session's thread pool. When either cannot be built
(say, the planner's cache cannot be written), the viewer says so and draws the frames, the paths
and the markers without it.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.viewer.isosurface import Isosurface, isosurfaces
from app.viewer.landscape_slice import (
    Basin,
    LandscapeVolume,
    relative_volume,
    slice_basins,
    slice_images,
)
from planner.cache import cached_geometry_grid
from planner.geometry import GeometryGrid
from planner.landscape import build_landscape, display_energy, landscape_summary
from planner.params import BeamParams, Geometry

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
    """``result["plan"]["path"]`` as (M, 3) rows of (X m, alpha rad, beta rad), or None when the
    run has no plan. The planner writes the columns ``x_m``, ``alpha_deg`` and ``beta_deg``
    (docs/results.md)."""
    path = (result.get("plan") or {}).get("path") or {}
    if not all(name in path for name in ("x_m", "alpha_deg", "beta_deg")):
        return None
    x = np.asarray(path["x_m"], dtype=float)
    alpha, beta = (np.radians(np.asarray(path[n], dtype=float)) for n in ("alpha_deg", "beta_deg"))
    return np.stack([x, alpha, beta], axis=1)


def geometry_grid(beams: BeamParams | None = None) -> GeometryGrid:
    """The planner's geometry grid of ``beams`` in their row's frame (hinges at X = 0; None:
    the paper's beams), from the planner's cache."""
    return cached_geometry_grid() if beams is None else cached_geometry_grid(Geometry(beams=beams))


def landscape_cloud(
    k1: float,
    k2: float,
    label: str,
    fraction: float,
    *,
    max_points: int = 3000,
    beams: BeamParams | None = None,
) -> LandscapeCloud | None:
    """The lowest ``fraction`` of states for (k1, k2) (on the grid of ``beams``, see
    :func:`geometry_grid`), or None (logged) if it cannot be built."""
    try:
        landscape = build_landscape(geometry_grid(beams), k1=k1, k2=k2)
        summary = landscape_summary(
            landscape, max_points=max_points, low_fraction=min(max(fraction, 0.001), 1.0)
        )
    except Exception as exc:  # the viewer goes on without the cloud and says why in its log
        log.info("landscape unavailable for k=(%s, %s): %s", k1, k2, exc)
        return None
    return LandscapeCloud(
        points=np.asarray(summary.points, dtype=float),
        energy=np.asarray(summary.energy, dtype=float),
        k1=k1,
        k2=k2,
        label=label,
    )


@dataclass(frozen=True, eq=False)
class LandscapeView:
    """What the slice and the isosurfaces draw for one run: the relative ``volume``, its
    ``images`` (nX, nB, nA, 3) uint8 and ``basins`` per X, and the ``surfaces``."""

    volume: LandscapeVolume
    images: np.ndarray
    basins: tuple[tuple[Basin, ...], ...]
    surfaces: tuple[Isosurface, ...]


def landscape_view(
    k1: float,
    k2: float,
    label: str,
    start: tuple[float, float, float],
    beams: BeamParams | None = None,
) -> LandscapeView | None:
    """The view for (k1, k2) on the grid of ``beams`` (see :func:`geometry_grid`), energies
    relative to the grid state nearest ``start`` (X m from the hinges, alpha rad, beta rad), or
    None (logged) if it cannot be built."""
    try:
        return _landscape_view(k1, k2, label, start, beams)
    except Exception as exc:  # the viewer goes on without the slice and says why in its log
        log.info("landscape view unavailable for k=(%s, %s): %s", k1, k2, exc)
        return None


@functools.lru_cache(maxsize=16)
def _landscape_view(
    k1: float,
    k2: float,
    label: str,
    start: tuple[float, float, float],
    beams: BeamParams | None,
) -> LandscapeView:
    """:func:`landscape_view`, kept for the last few rows (every tab that opens a run needs the
    same ones, and they are never modified); a failure raises, so it is not kept."""
    geometry = geometry_grid(beams)
    energy = display_energy(build_landscape(geometry, k1=k1, k2=k2))
    grid = geometry.grid
    volume = relative_volume(
        x=grid.x,
        alpha=grid.alpha,
        beta=grid.beta,
        energy_j=energy,
        start=start,
        k1=k1,
        k2=k2,
        label=label,
    )
    return LandscapeView(
        volume=volume,
        images=slice_images(volume),
        basins=slice_basins(volume),
        surfaces=isosurfaces(volume),
    )
