"""Isosurfaces of the landscape: the boundaries of the states below a few energy levels.

Marching cubes (scikit-image) on the relative energy volume of
:class:`~app.viewer.landscape_slice.LandscapeVolume`. The volume is padded with a value above
every level, so each surface closes where its valley meets the grid's edge instead of ending
open; it is strided (every ``stride``-th state per axis) so the surfaces stay a few thousand
triangles each: a page rendering without a GPU slows with every triangle it draws. Pure numpy
(no viser).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skimage.measure import marching_cubes

from app.viewer.landscape_slice import LandscapeVolume

LEVEL_FRACTIONS = (0.05, 0.15, 0.35)  # of the grid's states below each level


@dataclass(frozen=True, eq=False)
class Isosurface:
    """The surface E = ``level_mj`` (relative to the start): ``vertices`` (V, 3) of (X m,
    alpha rad, beta rad), ``faces`` (F, 3) vertex indices; ``fraction`` of states below it."""

    level_mj: float
    fraction: float
    vertices: np.ndarray
    faces: np.ndarray


def iso_levels(
    energy_mj: np.ndarray, fractions: tuple[float, ...] = LEVEL_FRACTIONS
) -> tuple[float, ...]:
    """The energies below which the given ``fractions`` of the finite states lie, ascending."""
    finite = np.asarray(energy_mj, dtype=float)
    finite = finite[np.isfinite(finite)]
    if not finite.size:
        return ()
    return tuple(float(v) for v in np.quantile(finite, sorted(fractions)))


def isosurfaces(
    volume: LandscapeVolume,
    *,
    fractions: tuple[float, ...] = LEVEL_FRACTIONS,
    stride: int = 3,
) -> tuple[Isosurface, ...]:
    """One closed surface per level of :func:`iso_levels` (a level with no crossing is left
    out), vertices in configuration coordinates inside the grid's box."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride!r}")
    axes = (volume.x[::stride], volume.alpha[::stride], volume.beta[::stride])
    energy = volume.energy_mj[::stride, ::stride, ::stride]
    levels = iso_levels(volume.energy_mj, fractions)
    if not levels:
        return ()
    top = float(np.nanmax(energy))
    cap = max(top, levels[-1]) + 1.0
    padded = np.pad(np.nan_to_num(energy, nan=cap), 1, constant_values=cap)
    spacing = tuple(float(a[1] - a[0]) for a in axes)
    origin = np.array([a[0] - s for a, s in zip(axes, spacing, strict=True)])
    lo = np.array([a[0] for a in axes])
    hi = np.array([a[-1] for a in axes])
    out = []
    for fraction, level in zip(sorted(fractions), levels, strict=True):
        if not (energy.min() < level < cap):
            continue
        vertices, faces, _, _ = marching_cubes(padded, level=level, spacing=spacing)
        vertices = np.clip(vertices + origin, lo, hi)  # the closing caps sit on the box's faces
        out.append(Isosurface(level, fraction, vertices, faces.astype(np.uint32)))
    return tuple(out)
