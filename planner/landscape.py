"""The potential-energy landscape E(X, alpha, beta; k1, k2) of eq 6 and its summaries for viewing.

eq 6: E = M g Z_CoM + (1/2) m g L (cos theta_1 + cos theta_2) + (1/2) k1 theta_1^2
          + (1/2) k2 theta_2^2.

The beam angles depend on each beam's engagement (``planner.geometry``), so the landscape holds one
energy per grid state and engagement pair: ``energy[f, ix, ia, ib]`` with the flag index
``f = e1 + 2 e2`` (bit 0 beam 1 left, bit 1 beam 2 right). theta_i = theta_push_i where engaged,
else 0. Everything k-dependent is a few array operations on the cached geometry, so a landscape for
a new (k1, k2) costs milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from planner.geometry import N_BEAMS, GeometryGrid
from planner.params import GRAVITY, Geometry

N_FLAGS = 4  # engagement pairs (e1, e2) as f = e1 + 2 e2
Engagement = Literal["pushed", "cut"]


def flag_bits(flags: np.ndarray | int) -> np.ndarray:
    """Engagement flag index f -> (..., 2) bool (beam 1, beam 2)."""
    f = np.asarray(flags)
    return np.stack([(f & 1) != 0, (f & 2) != 0], axis=-1)


def flag_index(engaged: tuple[bool, bool] | np.ndarray) -> int:
    """(e1, e2) -> f = e1 + 2 e2."""
    e = np.asarray(engaged, bool)
    if e.shape != (N_BEAMS,):
        raise ValueError(f"engaged must be a pair of bools, got {engaged!r}")
    return int(e[0]) + 2 * int(e[1])


@dataclass(frozen=True, eq=False)
class Landscape:
    """eq 6 over a grid for one stiffness pair.

    ``energy``: (4, nX, nA, nB) J, first axis the engagement flag index f = e1 + 2 e2.
    """

    geometry_grid: GeometryGrid
    k1: float
    k2: float
    energy: np.ndarray

    @property
    def grid(self):
        return self.geometry_grid.grid

    @property
    def geometry(self) -> Geometry:
        return self.geometry_grid.geometry


def _check_stiffness(k1: float, k2: float) -> None:
    for name, k in (("k1", k1), ("k2", k2)):
        if not (math.isfinite(k) and k >= 0):
            raise ValueError(f"{name} must be finite and >= 0 N m/rad, got {k!r}")


def build_landscape(geometry_grid: GeometryGrid, *, k1: float, k2: float) -> Landscape:
    """E of eq 6 for every grid state and engagement pair; milliseconds on the full grid."""
    _check_stiffness(k1, k2)
    geo = geometry_grid.geometry
    half_mgl = 0.5 * geo.beams.mass * GRAVITY * geo.beams.length
    gravity_term, spring_term = geometry_grid.engagement_terms
    base = geo.body.mass * GRAVITY * geometry_grid.z_com + 2 * half_mgl  # beams upright
    nx, na, nb = geometry_grid.grid.shape
    energy = np.empty((N_FLAGS, nx, na, nb))
    # engaging beam i adds (1/2) m g L (cos theta - 1) + (1/2) k_i theta^2
    np.multiply(spring_term[0], k1, out=energy[1])
    energy[1] += gravity_term[0]
    np.multiply(spring_term[1], k2, out=energy[2])
    energy[2] += gravity_term[1]
    np.add(energy[1], energy[2], out=energy[3])
    energy[0] = base
    energy[1:] += base
    return Landscape(geometry_grid=geometry_grid, k1=float(k1), k2=float(k2), energy=energy)


def level_minimum_energy(geometry: Geometry, *, k1: float, k2: float) -> float:
    """E of the level body with both beams upright: M g (H_o - h_c) + m g L, J.

    This is the landscape's minimum whenever k_i >= m g L / 2 (then (1/2) k theta^2 outweighs the
    beam's own weight, (1/2) m g L (1 - cos theta) <= (1/4) m g L theta^2).
    """
    _check_stiffness(k1, k2)
    body, beams = geometry.body, geometry.beams
    return body.mass * GRAVITY * (body.centre_height - body.com_offset) + (
        beams.mass * GRAVITY * beams.length
    )


def display_flags(geometry_grid: GeometryGrid, *, engagement: Engagement) -> np.ndarray:
    """A state-wise engagement for viewing (nX, nA, nB) flag index.

    ``"pushed"``: each beam engaged wherever the body is within its reach (the paper's figure 4(A)
    landscape, every beam pushed ahead); ``"cut"``: engaged only where the upright plate would cut
    the body (beams never pressed beyond that).
    """
    if engagement == "pushed":
        bits = geometry_grid.in_reach
    elif engagement == "cut":
        bits = geometry_grid.cut
    else:
        raise ValueError(f"engagement must be 'pushed' or 'cut', got {engagement!r}")
    return bits[0].astype(np.int8) + 2 * bits[1].astype(np.int8)


def display_energy(landscape: Landscape, *, engagement: Engagement = "pushed") -> np.ndarray:
    """(nX, nA, nB) J: the landscape under :func:`display_flags`."""
    flags = display_flags(landscape.geometry_grid, engagement=engagement)
    return np.take_along_axis(landscape.energy, flags[None].astype(np.intp), axis=0)[0]


@dataclass(frozen=True, eq=False)
class LandscapeSummary:
    """A viewer-sized digest of a landscape.

    ``points`` (n, 3): (X m, alpha rad, beta rad) of low-energy states; ``energy`` (n,) J there.
    ``slice_x`` m, ``slice_energy`` (nA, nB) J: E over (alpha, beta) at the grid X nearest the
    requested one; ``alpha``, ``beta`` the slice axes, rad.
    """

    k1: float
    k2: float
    engagement: str
    points: np.ndarray
    energy: np.ndarray
    energy_min: float
    energy_max: float
    slice_x: float
    alpha: np.ndarray
    beta: np.ndarray
    slice_energy: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-able lists; angles in degrees (the viewer's edge), energies in J."""
        return {
            "k1": self.k1,
            "k2": self.k2,
            "engagement": self.engagement,
            "energy_min_j": self.energy_min,
            "energy_max_j": self.energy_max,
            "points": {
                "x_m": self.points[:, 0].tolist(),
                "alpha_deg": np.degrees(self.points[:, 1]).tolist(),
                "beta_deg": np.degrees(self.points[:, 2]).tolist(),
                "energy_j": self.energy.tolist(),
            },
            "slice": {
                "x_m": self.slice_x,
                "alpha_deg": np.degrees(self.alpha).tolist(),
                "beta_deg": np.degrees(self.beta).tolist(),
                "energy_j": self.slice_energy.tolist(),
            },
        }


def energy_slice(
    landscape: Landscape, *, x: float, engagement: Engagement = "pushed"
) -> tuple[float, np.ndarray]:
    """E over (alpha, beta) at the grid X nearest ``x``: (that X in m, (nA, nB) J)."""
    ix, _, _ = landscape.grid.index(x=x, alpha=0.0, beta=0.0)
    energy = display_energy(landscape, engagement=engagement)
    return float(landscape.grid.x[ix]), energy[ix]


def landscape_summary(
    landscape: Landscape,
    *,
    max_points: int = 4000,
    low_fraction: float = 0.1,
    slice_x: float = 0.0,
    engagement: Engagement = "pushed",
) -> LandscapeSummary:
    """The lowest ``low_fraction`` of states (by energy), thinned deterministically to at most
    ``max_points`` by an even stride in energy order, plus the (alpha, beta) slice at ``slice_x``."""
    if max_points < 1:
        raise ValueError(f"max_points must be >= 1, got {max_points!r}")
    if not 0 < low_fraction <= 1:
        raise ValueError(f"low_fraction must be in (0, 1], got {low_fraction!r}")
    grid = landscape.grid
    energy = display_energy(landscape, engagement=engagement)
    flat = energy.ravel()
    n_low = max(1, int(round(low_fraction * flat.size)))
    low = np.argpartition(flat, n_low - 1)[:n_low]
    low = low[np.lexsort((low, flat[low]))]  # energy order, ties by index: deterministic
    pick = low[np.unique(np.linspace(0, n_low - 1, min(max_points, n_low)).round().astype(int))]
    ix, ia, ib = np.unravel_index(pick, energy.shape)
    points = np.stack([grid.x[ix], grid.alpha[ia], grid.beta[ib]], axis=-1)
    sx, sl = energy_slice(landscape, x=slice_x, engagement=engagement)
    return LandscapeSummary(
        k1=landscape.k1,
        k2=landscape.k2,
        engagement=engagement,
        points=points,
        energy=flat[pick],
        energy_min=float(flat.min()),
        energy_max=float(flat.max()),
        slice_x=sx,
        alpha=grid.alpha.copy(),
        beta=grid.beta.copy(),
        slice_energy=sl,
    )
