"""Obstacle avoidance from geometry alone (paper section 2.3; docs/strategies.md ``avoid``).

The body, level in pitch, rolls until it passes through the gap between the beams' inner edges
(Y = +-d/2) without touching either upright plate, holds that roll while passing and rolls back.
While passing, the body sweeps every X, so "no contact at any X" is "the body's projection on the
Y-Z plane misses both plates' Y-Z rectangles": y in [d/2, d/2 + w] (and mirrored), z in [0, L].
With the body rolled by alpha that projection is the ellipse (p - c)^T P^-1 (p - c) <= 1,
c = (0, H_o), P = Rx(alpha) diag(b^2, c^2) Rx(alpha)^T in (y, z); it misses a rectangle iff the
quadratic's minimum over the rectangle exceeds 1, a convex minimum taken exactly on the edges.
For the default parameters the answer is the closed form sin^2 alpha = (b^2 - (d/2)^2)/(b^2 - c^2),
about 33.1 deg; the code does not assume the plates are tall enough for that to be the case.

The X range to hold the roll over is where the *unrolled* level body would cut an upright plate
(``planner.geometry``'s cut test on a fine X grid), widened by ``x_margin``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from planner.geometry import DEFAULT_GEOMETRY, beam_contact_states, slab_limits
from planner.params import FORWARD_SPEED, GRAVITY, Geometry

DEFAULT_ROLL_MARGIN = math.radians(2.0)  # rad added to the clearance roll
DEFAULT_X_MARGIN = 0.005  # m added on both sides of the contact X range


@dataclass(frozen=True)
class AvoidancePlan:
    """``roll`` = direction * (clearance_roll + margin), rad, to hold over X in
    [x_start, x_end] m; ``contact_x`` the X range where the unrolled body touches a plate."""

    roll: float
    clearance_roll: float
    margin: float
    x_start: float
    x_end: float
    contact_x: tuple[float, float]
    x_margin: float


def _min_quadratic_on_segment(q: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> float:
    """min over t in [0, 1] of p(t)^T q p(t), p(t) = p0 + t (p1 - p0)."""
    d = p1 - p0
    a = float(d @ q @ d)
    b = float(p0 @ q @ d)
    t = 0.0 if a <= 0 else min(max(-b / a, 0.0), 1.0)
    p = p0 + t * d
    return float(p @ q @ p)


def _touches(q: np.ndarray, corners: np.ndarray) -> bool:
    """Does the ellipse p^T q p <= 1 (centred at 0) meet the rectangle with these 4 corners?"""
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    if np.all(lo <= 0) and np.all(hi >= 0):
        return True  # the centre is inside
    edges = [(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    return min(_min_quadratic_on_segment(q, a, b) for a, b in edges) <= 1.0


def gap_contact(*, geometry: Geometry = DEFAULT_GEOMETRY, alpha: float) -> bool:
    """True if the level-pitch body rolled by ``alpha`` would touch a plate at some X."""
    body, beams = geometry.body, geometry.beams
    ca, sa = math.cos(alpha), math.sin(alpha)
    rot = np.array([[ca, -sa], [sa, ca]])
    q = np.linalg.inv(rot @ np.diag([body.b**2, body.c**2]) @ rot.T)
    for beam in range(2):
        y0, y1 = slab_limits(beams, beam)
        z0, z1 = -body.centre_height, beams.length - body.centre_height  # relative to the centre
        corners = np.array([[y0, z0], [y1, z0], [y1, z1], [y0, z1]])
        if _touches(q, corners):
            return True
    return False


def clearance_roll(
    *, geometry: Geometry = DEFAULT_GEOMETRY, resolution: float = math.radians(0.05)
) -> float:
    """The least roll in [0, pi/2] rad with no plate contact at level pitch (module docstring).

    Scans at ``resolution`` for the first clear angle, then bisects to 1e-9 rad. Raises if the
    body touches at every roll.
    """
    if gap_contact(geometry=geometry, alpha=0.0) is False:
        return 0.0
    grid = np.arange(0.0, math.pi / 2 + resolution, resolution)
    grid[-1] = min(grid[-1], math.pi / 2)
    prev = 0.0
    for a in grid[1:]:
        if not gap_contact(geometry=geometry, alpha=float(a)):
            lo, hi = prev, float(a)
            while hi - lo > 1e-9:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if gap_contact(geometry=geometry, alpha=mid) else (lo, mid)
            return hi
        prev = float(a)
    raise ValueError(f"the body touches a beam at every roll up to 90 deg for {geometry!r}")


def avoidance_plan(
    *,
    geometry: Geometry = DEFAULT_GEOMETRY,
    margin: float = DEFAULT_ROLL_MARGIN,
    x_margin: float = DEFAULT_X_MARGIN,
    direction: int = 1,
    x_resolution: float = 1e-4,
) -> AvoidancePlan:
    """Roll angle and X range for the ``avoid`` strategy (module docstring).

    ``direction`` +1 rolls left side up (alpha > 0), -1 the other way; the geometry is symmetric.
    Only the shapes matter, not the beams' stiffness, damping or mass, so the plan is kept per
    shape: a sweep over k computes it once.
    """
    beams = dataclasses.replace(geometry.beams, k1=0.0, k2=0.0, damping=0.0, mass=0.0)
    return _avoidance_plan(
        geometry=Geometry(body=geometry.body, beams=beams),
        margin=margin,
        x_margin=x_margin,
        direction=direction,
        x_resolution=x_resolution,
    )


@functools.lru_cache(maxsize=32)
def _avoidance_plan(
    *, geometry: Geometry, margin: float, x_margin: float, direction: int, x_resolution: float
) -> AvoidancePlan:
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be >= 0 rad, got {margin!r}")
    if not (math.isfinite(x_margin) and x_margin >= 0):
        raise ValueError(f"x_margin must be >= 0 m, got {x_margin!r}")
    roll = clearance_roll(geometry=geometry)
    body, beams = geometry.body, geometry.beams
    reach = body.a + beams.thickness
    xs = np.arange(beams.hinge_x - reach, beams.hinge_x + reach + x_resolution, x_resolution)
    _, cut, _ = beam_contact_states(
        geometry, x=xs, alpha=np.zeros(1), beta=np.zeros(1), n_directions=512
    )
    touching = xs[cut[:, 0, :].any(axis=0)]
    if touching.size == 0:
        contact = (beams.hinge_x, beams.hinge_x)
    else:
        contact = (float(touching.min()), float(touching.max()))
    return AvoidancePlan(
        roll=direction * min(roll + margin, math.pi / 2),
        clearance_roll=roll,
        margin=margin,
        x_start=contact[0] - x_margin,
        x_end=contact[1] + x_margin,
        contact_x=contact,
        x_margin=x_margin,
    )


@dataclass(frozen=True)
class RollFloor:
    """The least energy (J) any strategy can spend rolling through the gap with the beams
    upright (:func:`roll_floor`): ``lift`` + ``start`` = ``total``."""

    clearance_roll: float  # rad
    lift: float  # M g h_c (1 - cos clearance_roll), J
    start: float  # (1/2) M v^2, J
    speed: float  # m/s

    @property
    def total(self) -> float:
        return self.lift + self.start


def roll_floor(*, geometry: Geometry = DEFAULT_GEOMETRY, speed: float = FORWARD_SPEED) -> RollFloor:
    """The CoM lift to the clearance roll, M g h_c (1 - cos alpha_c), plus starting the body at
    ``speed``, (1/2) M v^2. Actuators do not recycle energy (eq 8), so their positive work up to
    the moment the body passes the gap upright beams is at least the mechanical energy it then
    has. It ignores what the beams' springs can return once pushed."""
    body = geometry.body
    clearance = clearance_roll(geometry=geometry)
    lift = body.mass * GRAVITY * body.com_offset * (1 - math.cos(clearance))
    return RollFloor(
        clearance_roll=clearance, lift=lift, start=0.5 * body.mass * speed**2, speed=speed
    )


def slice_clearance_roll(x: np.ndarray, *, geometry: Geometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """The least roll (rad) at which the level-pitch body's cross-section at the plates clears
    both inner edges, with the body's centre at X = ``x`` (m, any shape): the clearance roll as
    the body passes, zero where its section is narrower than the gap.

    The plates occupy X in hinge +- h/2, so the section taken is the ellipsoid's at body-frame
    |x| = max(0, |X - hinge| - h/2), an ellipse of semi-axes b s, c s with s = sqrt(1 - (x/a)^2)
    in (y, z); rolled by alpha, its half-width at the edges' height clears d/2 when
    sin^2 alpha >= (b'^2 - (d/2)^2) / (b'^2 - c'^2) (the closed form of the module docstring for
    that section; tall plates assumed, as the peak value at X = 0 is :func:`clearance_roll`'s)."""
    body, beams = geometry.body, geometry.beams
    u = np.maximum(0.0, np.abs(np.asarray(x, dtype=float) - beams.hinge_x) - beams.thickness / 2)
    s2 = np.clip(1.0 - (u / body.a) ** 2, 0.0, 1.0)
    b2, c2, h2 = body.b**2 * s2, body.c**2 * s2, (beams.gap / 2) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        sin2 = np.where(b2 > h2, (b2 - h2) / (b2 - c2), 0.0)
    return np.arcsin(np.sqrt(np.clip(sin2, 0.0, 1.0)))
