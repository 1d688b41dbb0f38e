"""The landscape as the viewer draws it: eq 6 relative to the run's start, its (alpha, beta)
slices as heat-map images, and the pitch and roll basins of each slice.

Pure numpy (no viser, no I/O). Energies are the landscape's display energy
(``planner.landscape.display_energy``, every beam pushed wherever the body is within its reach:
the paper's figure 4(A)), in mJ relative to the state the run started in, so a colour reads as
"this much more than where the robot began". One colour range serves every X, so scrubbing X
changes the map and not the scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.graph import ROLL_MODE_THRESHOLD

RAMP = np.array([[48, 18, 120], [33, 110, 160], [40, 170, 120], [150, 210, 60], [250, 230, 40]])
COLOUR_QUANTILE = 0.9  # the colour range tops out here: the few highest states saturate


def ramp_colors(u: np.ndarray) -> np.ndarray:
    """Values in [0, 1] (any shape; clipped) to uint8 RGB on a blue-green-yellow ramp, shape
    ``u.shape + (3,)``; low is dark blue."""
    u = np.clip(np.nan_to_num(np.asarray(u, dtype=float), nan=1.0), 0.0, 1.0)
    pos = np.linspace(0.0, 1.0, len(RAMP))
    rgb = np.stack([np.interp(u, pos, RAMP[:, c]) for c in range(3)], axis=-1)
    return rgb.round().astype(np.uint8)


def nearest_index(axis: np.ndarray, value: float) -> int:
    """Index of the ``axis`` value nearest ``value`` (clamped to the axis's ends)."""
    return int(np.abs(np.asarray(axis) - value).argmin())


@dataclass(frozen=True)
class Basin:
    """The lowest state of a slice in one mode's region: ``name`` ("pitch" or "roll"), the
    state (rad) and its energy (mJ, relative to the start)."""

    name: str
    alpha: float
    beta: float
    energy_mj: float


@dataclass(frozen=True, eq=False)
class LandscapeVolume:
    """eq 6 on the planner's grid, relative to a reference state.

    ``x`` (nX,) m, ``alpha`` (nA,) rad, ``beta`` (nB,) rad; ``energy_mj`` (nX, nA, nB): E minus
    E at ``reference`` (X m, alpha rad, beta rad, snapped to the grid), mJ; ``colour_range_mj``
    the (low, high) every slice image maps to the ramp; k1, k2 and their ``label`` (estimated
    or true).
    """

    x: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    energy_mj: np.ndarray
    reference: tuple[float, float, float]
    colour_range_mj: tuple[float, float]
    k1: float
    k2: float
    label: str

    def index_x(self, x: float) -> int:
        return nearest_index(self.x, x)


def relative_volume(
    *,
    x: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    energy_j: np.ndarray,
    start: tuple[float, float, float],
    k1: float,
    k2: float,
    label: str,
) -> LandscapeVolume:
    """The volume of ``energy_j`` (nX, nA, nB) J relative to its value at the grid state nearest
    ``start`` (X m, alpha rad, beta rad; outside the grid it is clamped onto it)."""
    energy_j = np.asarray(energy_j, dtype=float)
    expected = (len(x), len(alpha), len(beta))
    if energy_j.shape != expected:
        raise ValueError(f"energy_j must have shape {expected}, got {energy_j.shape}")
    i = (nearest_index(x, start[0]), nearest_index(alpha, start[1]), nearest_index(beta, start[2]))
    energy_mj = (energy_j - energy_j[i]) * 1e3
    finite = energy_mj[np.isfinite(energy_mj)]
    lo = float(min(0.0, finite.min())) if finite.size else 0.0
    hi = float(np.quantile(finite, COLOUR_QUANTILE)) if finite.size else 1.0
    return LandscapeVolume(
        x=np.asarray(x, dtype=float),
        alpha=np.asarray(alpha, dtype=float),
        beta=np.asarray(beta, dtype=float),
        energy_mj=energy_mj,
        reference=(float(x[i[0]]), float(alpha[i[1]]), float(beta[i[2]])),
        colour_range_mj=(lo, max(hi, lo + 1e-9)),
        k1=k1,
        k2=k2,
        label=label,
    )


def heat_image(energy_mj: np.ndarray, colour_range_mj: tuple[float, float]) -> np.ndarray:
    """An (alpha, beta) slice (nA, nB) as an image (nB, nA, 3) uint8: alpha left to right,
    beta bottom to top (row 0 is the highest beta), as a plot of the slice reads."""
    lo, hi = colour_range_mj
    u = (np.asarray(energy_mj, dtype=float) - lo) / (hi - lo)
    return np.ascontiguousarray(ramp_colors(u.T[::-1]))


def colour_bar_image(n: int = 64) -> np.ndarray:
    """The ramp as an (n, 1, 3) uint8 image, low at the bottom."""
    return ramp_colors(np.linspace(1.0, 0.0, n)[:, None])


def basins(
    alpha: np.ndarray,
    beta: np.ndarray,
    energy_mj: np.ndarray,
    *,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
) -> tuple[Basin, ...]:
    """The slice's pitch basin (its lowest state with |alpha| below ``roll_threshold``, the
    planner's mode boundary) and its roll basin (the lowest with |alpha| at or above it, on
    either side). ``energy_mj`` is (nA, nB); a region without a finite state has no basin."""
    energy = np.asarray(energy_mj, dtype=float)
    rolled = np.abs(np.asarray(alpha)) >= roll_threshold - 1e-12
    out = []
    for name, rows in (("pitch", ~rolled), ("roll", rolled)):
        region = np.where(rows[:, None] & np.isfinite(energy), energy, np.inf)
        if not np.isfinite(region).any():
            continue
        ia, ib = np.unravel_index(int(region.argmin()), region.shape)
        out.append(Basin(name, float(alpha[ia]), float(beta[ib]), float(energy[ia, ib])))
    return tuple(out)


def slice_images(volume: LandscapeVolume) -> np.ndarray:
    """Every X's heat map: (nX, nB, nA, 3) uint8 (see :func:`heat_image`)."""
    return np.stack([heat_image(s, volume.colour_range_mj) for s in volume.energy_mj])


def slice_basins(volume: LandscapeVolume) -> tuple[tuple[Basin, ...], ...]:
    """Every X's basins (see :func:`basins`)."""
    return tuple(basins(volume.alpha, volume.beta, s) for s in volume.energy_mj)
