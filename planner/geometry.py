"""Beam deflection and CoM height over the (X, alpha, beta) grid (paper section 2.5; docs/landscape.md).

The landscape of eq 6 needs, per state, theta_1, theta_2 and Z_CoM. Z_CoM = H_o - h_c cos(alpha)
cos(beta) is closed form. The beam angles need care (docs/landscape.md): a beam is either *engaged*
(pushed ahead of the body) or upright, and which one depends on the path, not on the state alone.
This module computes, per state and beam, the three k-independent quantities the engagement model
needs:

- ``theta_push``: the smallest forward angle at which the plate clears every body point in its
  Y-slab within its reach L, thickness included: max over those points of phi + asin(h / (2 r)),
  with (r, phi) the point's polar coordinates about the hinge in the X-Z plane (phi from vertical,
  forward positive), clipped to [0, pi/2];
- ``cut``: the upright plate (theta = 0) would intersect the body;
- ``in_reach``: some body point in the slab lies within L of the hinge.

The engagement rule (applied along a path by the search) is
``engaged' = cut(new) or (engaged and in_reach(new))`` and ``theta = theta_push if engaged else 0``:
a beam first touched is pushed ahead, it stays pressed (never snapping back through the body) until
no body point is within reach, and a beam the body rolled past stays upright.

How ``theta_push`` is computed. The body part inside a beam's slab, projected on the X-Z plane, is
convex (a projection of ellipsoid and slab), and it does not depend on X, only on the orientation.
Its boundary is sampled exactly through its support function: for the ellipsoid q^T A q <= 1
(q relative to the centre, A = R diag(a, b, c)^-2 R^T, P = A^-1) the section at world height y is
the ellipse (u - v y)^T M^-1 (u - v y) <= 1 - y^2 / P_yy in u = (x, z), with v = P_uy / P_yy and
M = P_uu - P_uy P_yu / P_yy; the support point of the slab part in direction n is that of the
section at y_c = clip(y*, slab), y* = P_yy s / sqrt(s^2 P_yy + w^2), s = n.v, w^2 = n^T M n.
Shifting these points by X gives the section for every X at once; the maximum of phi over the
convex region cut by the reach disk lies at a boundary vertex inside the disk or where the boundary
crosses the circle r = L (linearly interpolated between the two vertices).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from functools import cached_property
from typing import Any

import numpy as np

from planner.params import GRAVITY, BeamParams, BodyParams, Geometry

N_BEAMS = 2
DEFAULT_DIRECTIONS = 64  # boundary samples of the slab section; 0.1 deg accurate at 64


@dataclass(frozen=True)
class GridSpec:
    """The (X, alpha, beta) grid of eq 6 (paper section 2.5). Angles in radians.

    Defaults: X in [-0.12, 0.12] m step 2 mm (121), alpha and beta in [-90, 90] deg step 2 deg
    (91 each).
    """

    x_min: float = -0.12
    x_max: float = 0.12
    x_step: float = 0.002
    alpha_min: float = -math.pi / 2
    alpha_max: float = math.pi / 2
    alpha_step: float = math.radians(2.0)
    beta_min: float = -math.pi / 2
    beta_max: float = math.pi / 2
    beta_step: float = math.radians(2.0)

    def __post_init__(self) -> None:
        for name in ("x", "alpha", "beta"):
            lo, hi, step = (getattr(self, f"{name}_{s}") for s in ("min", "max", "step"))
            if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(step)):
                raise ValueError(f"{name} range must be finite, got ({lo!r}, {hi!r}, {step!r})")
            if step <= 0 or hi <= lo:
                raise ValueError(
                    f"{name} needs min < max and step > 0, got min={lo!r} max={hi!r} step={step!r}"
                )
            n = (hi - lo) / step
            if abs(n - round(n)) > 1e-6:
                raise ValueError(
                    f"{name} range ({lo!r}, {hi!r}) is not a whole number of steps {step!r}"
                )
        for name in ("alpha", "beta"):
            if getattr(self, f"{name}_min") < -math.pi / 2 - 1e-9 or (
                getattr(self, f"{name}_max") > math.pi / 2 + 1e-9
            ):
                raise ValueError(f"{name} range must lie in [-pi/2, pi/2], got {self!r}")

    @classmethod
    def from_degrees(
        cls,
        *,
        x_min: float = -0.12,
        x_max: float = 0.12,
        x_step: float = 0.002,
        angle_min_deg: float = -90.0,
        angle_max_deg: float = 90.0,
        angle_step_deg: float = 2.0,
    ) -> GridSpec:
        """A grid with the same angle range and step for alpha and beta, given in degrees."""
        lo, hi, step = (math.radians(v) for v in (angle_min_deg, angle_max_deg, angle_step_deg))
        return cls(x_min, x_max, x_step, lo, hi, step, lo, hi, step)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nX, nA, nB)."""
        return (len(self.x), len(self.alpha), len(self.beta))

    @property
    def x(self) -> np.ndarray:
        """(nX,) X values, m."""
        return _axis(self.x_min, self.x_max, self.x_step)

    @property
    def alpha(self) -> np.ndarray:
        """(nA,) roll values, rad."""
        return _axis(self.alpha_min, self.alpha_max, self.alpha_step)

    @property
    def beta(self) -> np.ndarray:
        """(nB,) pitch values, rad."""
        return _axis(self.beta_min, self.beta_max, self.beta_step)

    def key(self) -> str:
        """A stable hash of the grid, for the geometry cache."""
        blob = json.dumps({k: repr(v) for k, v in asdict(self).items()}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def index(self, *, x: float, alpha: float, beta: float) -> tuple[int, int, int]:
        """The nearest grid node of a state; raises if the state lies outside the grid."""
        out = []
        for name, value in (("x", x), ("alpha", alpha), ("beta", beta)):
            lo, hi, step = (getattr(self, f"{name}_{s}") for s in ("min", "max", "step"))
            if not (math.isfinite(value) and lo - step / 2 <= value <= hi + step / 2):
                raise ValueError(f"{name}={value!r} is outside the grid range [{lo!r}, {hi!r}]")
            out.append(min(round((value - lo) / step), round((hi - lo) / step)))
        return (out[0], out[1], out[2])


DEFAULT_GRID = GridSpec()
DEFAULT_GEOMETRY = Geometry()


def _axis(lo: float, hi: float, step: float) -> np.ndarray:
    n = round((hi - lo) / step) + 1
    return lo + step * np.arange(n)


@dataclass(frozen=True, eq=False)
class GeometryGrid:
    """The k-independent part of the landscape (eq 6) over a grid.

    Arrays (nX, nA, nB = grid.shape; beam axis first, index 0 = beam 1 left, 1 = beam 2 right):
    ``z_com`` (nA, nB) m; ``theta_push`` (2, nX, nA, nB) rad in [0, pi/2]; ``cut`` and
    ``in_reach`` (2, nX, nA, nB) bool. ``geometry`` carries the masses eq 6 also needs.
    """

    geometry: Geometry
    grid: GridSpec
    z_com: np.ndarray
    theta_push: np.ndarray
    cut: np.ndarray
    in_reach: np.ndarray

    @cached_property
    def engagement_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """(gravity, spring), each (2, nX, nA, nB): engaging beam i changes eq 6 by
        gravity[i] + k_i spring[i] = (1/2) m g L (cos theta_push - 1) + (1/2) k_i theta_push^2."""
        beams = self.geometry.beams
        half_mgl = 0.5 * beams.mass * GRAVITY * beams.length
        return half_mgl * (np.cos(self.theta_push) - 1.0), 0.5 * np.square(self.theta_push)

    def __post_init__(self) -> None:
        nx, na, nb = self.grid.shape
        expect = {
            "z_com": (na, nb),
            "theta_push": (N_BEAMS, nx, na, nb),
            "cut": (N_BEAMS, nx, na, nb),
            "in_reach": (N_BEAMS, nx, na, nb),
        }
        for name, shape in expect.items():
            got = getattr(self, name).shape
            if got != shape:
                raise ValueError(f"{name} must have shape {shape} for {self.grid!r}, got {got}")


def com_height(body: BodyParams, *, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Z_CoM = H_o - h_c cos(alpha) cos(beta) (docs/model.md); broadcasts alpha and beta."""
    return body.centre_height - body.com_offset * np.cos(alpha) * np.cos(beta)


def body_rotation(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """R = Rx(alpha) Ry(beta), body to world, shape (n, 3, 3) for roll alpha, pitch beta (n,)."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    zero = np.zeros_like(alpha)
    return np.stack(
        [
            np.stack([cb, zero, sb], -1),
            np.stack([sa * sb, ca, -sa * cb], -1),
            np.stack([-ca * sb, sa, ca * cb], -1),
        ],
        -2,
    )


def slab_limits(beams: BeamParams, beam: int) -> tuple[float, float]:
    """World-Y interval of beam ``beam``'s plate (0 = beam 1 left, 1 = beam 2 right), m."""
    centre = beams.centre_y(beam + 1)
    return (centre - beams.width / 2, centre + beams.width / 2)


def slab_section_boundary(
    geometry: Geometry,
    *,
    alpha: np.ndarray,
    beta: np.ndarray,
    beam: int,
    n_directions: int = DEFAULT_DIRECTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Boundary of the body's part inside a beam's Y-slab, projected on X-Z, relative to the centre.

    alpha, beta: (n,) orientations. Returns ``points`` (n, n_directions, 2) = (x, z) offsets from
    the geometric centre, ordered counter-clockwise by outward normal angle, and ``present`` (n,)
    bool: whether the body reaches into the slab at all (points are meaningless where it does not).
    """
    body = geometry.body
    lo, hi = slab_limits(geometry.beams, beam)
    rot = body_rotation(np.asarray(alpha, float), np.asarray(beta, float))
    cov = np.einsum("nij,j,nkj->nik", rot, np.square(body.semi_axes), rot)  # P = A^-1
    p_yy = cov[:, 1, 1]
    p_uy = cov[:, [0, 2], 1]  # (n, 2)
    m = cov[:, [0, 2]][:, :, [0, 2]] - p_uy[:, :, None] * p_uy[:, None, :] / p_yy[:, None, None]
    v = p_uy / p_yy[:, None]
    sigma = np.sqrt(p_yy)
    y_lo = np.maximum(lo, -sigma)
    y_hi = np.minimum(hi, sigma)
    present = y_lo < y_hi

    # normals M^-1/2 e(t): uniform in each section ellipse's parametric angle t, so the samples
    # are spread evenly along flat and curved parts alike
    ang = 2 * np.pi * np.arange(n_directions) / n_directions
    evals, evecs = np.linalg.eigh(m)
    inv_sqrt = np.einsum("nij,nj,nkj->nik", evecs, 1 / np.sqrt(np.maximum(evals, 1e-30)), evecs)
    normals = np.einsum("nij,dj->ndi", inv_sqrt, np.stack([np.cos(ang), np.sin(ang)], -1))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)  # (n, d, 2)
    mn = np.einsum("nij,ndj->ndi", m, normals)
    w = np.sqrt(np.maximum(np.einsum("ndi,ndi->nd", mn, normals), 0.0))
    s = np.einsum("ndi,ni->nd", normals, v)
    y_star = p_yy[:, None] * s / np.sqrt(s * s * p_yy[:, None] + w * w)
    y_c = np.clip(y_star, y_lo[:, None], y_hi[:, None])
    rho = np.sqrt(np.maximum(1.0 - y_c * y_c / p_yy[:, None], 0.0))
    scale = np.divide(rho, w, out=np.zeros_like(w), where=w > 0)
    points = v[:, None, :] * y_c[..., None] + mn * scale[..., None]
    return points, present


def beam_contact_states(
    geometry: Geometry,
    *,
    x: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    n_directions: int = DEFAULT_DIRECTIONS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta_push, cut and in_reach for every X at each of n orientations (module docstring).

    x: (nX,) m; alpha, beta: (n,) rad. Returns ``theta_push`` (2, n, nX) rad in [0, pi/2] and
    ``cut``, ``in_reach`` (2, n, nX) bool; beam axis first (0 = beam 1 left, 1 = beam 2 right).
    The heavy arrays are float32 (angles to ~1e-6 rad, far below the boundary sampling error).
    """
    beams = geometry.beams
    x = np.asarray(x, float)
    alpha, beta = np.atleast_1d(np.asarray(alpha, float)), np.atleast_1d(np.asarray(beta, float))
    n, nx = len(alpha), len(x)
    theta = np.zeros((N_BEAMS, n, nx))
    cut = np.zeros((N_BEAMS, n, nx), bool)
    reach = np.zeros((N_BEAMS, n, nx), bool)
    half_h = beams.thickness / 2
    length = np.float32(beams.length)
    for beam in range(N_BEAMS):
        pts, present = slab_section_boundary(
            geometry, alpha=alpha, beta=beta, beam=beam, n_directions=n_directions
        )
        idx = np.flatnonzero(present)
        if len(idx) == 0:
            continue
        pts = pts[idx].astype(np.float32)
        # (m, nX, d) coordinates about the hinge; d + 1 closes the polygon
        pts = np.concatenate([pts, pts[:, :1]], axis=1)
        px = pts[:, None, :, 0] + (x - beams.hinge_x).astype(np.float32)[None, :, None]
        pz = np.broadcast_to(pts[:, None, :, 1] + np.float32(geometry.body.centre_height), px.shape)
        r = np.hypot(px, pz)
        inside = r <= length
        phi = np.arctan2(px, pz)
        val = phi + np.arcsin(np.minimum(np.float32(half_h) / r, np.float32(1.0)))
        val[~inside] = -np.inf
        best = val[..., :-1].max(axis=-1)
        in_v = inside[..., :-1]
        any_in = in_v.any(axis=-1)
        front = np.asarray((in_v & (px[..., :-1] >= -half_h)).any(axis=-1))
        behind = np.asarray((in_v & (px[..., :-1] <= half_h)).any(axis=-1))
        # where the boundary crosses the reach circle (sparse): interpolate between the vertices
        i, j, k = np.nonzero(inside[..., :-1] != inside[..., 1:])
        x0, z0 = px[i, j, k].astype(float), pz[i, j, k].astype(float)
        dx, dz = px[i, j, k + 1] - x0, pz[i, j, k + 1] - z0
        # |p0 + t (p1 - p0)| = L on the chord, the root in [0, 1]
        qa, qb, qc = dx * dx + dz * dz, x0 * dx + z0 * dz, x0 * x0 + z0 * z0 - beams.length**2
        disc = np.sqrt(np.maximum(qb * qb - qa * qc, 0.0))
        t = np.where(qc > 0, (-qb - disc), (-qb + disc)) / np.maximum(qa, 1e-300)
        t = np.clip(t, 0.0, 1.0)
        px_c, pz_c = x0 + t * dx, z0 + t * dz
        phi_c = np.arctan2(px_c, pz_c)
        np.maximum.at(best, (i, j), phi_c + math.asin(min(half_h / beams.length, 1.0)))
        np.logical_or.at(front, (i, j), px_c >= -half_h)
        np.logical_or.at(behind, (i, j), px_c <= half_h)
        theta[beam, idx] = np.where(any_in, np.clip(best, 0.0, np.pi / 2), 0.0)
        reach[beam, idx] = any_in
        cut[beam, idx] = any_in & front & behind
    return theta, cut, reach


ChunkMap = Callable[
    [Callable[[tuple[Any, ...]], tuple[np.ndarray, ...]], Sequence[tuple[Any, ...]]],
    Iterable[tuple[np.ndarray, ...]],
]


def chunk_states(args: tuple[Any, ...]) -> tuple[np.ndarray, ...]:
    """:func:`beam_contact_states` of one chunk, args = (geometry, x, alpha, beta,
    n_directions): a module-level function, so a process pool can run it."""
    geometry, x, alpha, beta, n_directions = args
    return beam_contact_states(geometry, x=x, alpha=alpha, beta=beta, n_directions=n_directions)


def build_geometry_grid(
    *,
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    n_directions: int = DEFAULT_DIRECTIONS,
    chunk: int = 256,
    map_chunks: ChunkMap | None = None,
) -> GeometryGrid:
    """Compute the :class:`GeometryGrid` (no cache; see ``planner.cache`` for the cached form).

    Splits the orientations into chunks of ``chunk`` and vectorises over X inside each. The
    chunks are independent: ``map_chunks(fn, chunks)``, if given, runs :func:`chunk_states` on
    each and yields the results in order (e.g. in several processes); the builtin ``map``
    otherwise. Either way the arrays are the same.
    """
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk!r}")
    nx, na, nb = grid.shape
    aa, bb = np.meshgrid(grid.alpha, grid.beta, indexing="ij")
    aa, bb = aa.ravel(), bb.ravel()
    theta = np.empty((N_BEAMS, na * nb, nx))
    cut = np.empty((N_BEAMS, na * nb, nx), bool)
    reach = np.empty((N_BEAMS, na * nb, nx), bool)
    starts = range(0, na * nb, chunk)
    chunks = [
        (geometry, grid.x, aa[i : i + chunk], bb[i : i + chunk], n_directions) for i in starts
    ]
    results = (map_chunks or map)(chunk_states, chunks)
    for start, (t, c, r) in zip(starts, results, strict=True):
        sl = slice(start, start + chunk)
        theta[:, sl], cut[:, sl], reach[:, sl] = t, c, r

    def to_grid(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a.reshape(N_BEAMS, na, nb, nx).transpose(0, 3, 1, 2))

    return GeometryGrid(
        geometry=geometry,
        grid=grid,
        z_com=com_height(geometry.body, alpha=grid.alpha[:, None], beta=grid.beta[None, :]),
        theta_push=to_grid(theta),
        cut=to_grid(cut),
        in_reach=to_grid(reach),
    )


def update_engagement(engaged: np.ndarray, *, cut: np.ndarray, in_reach: np.ndarray) -> np.ndarray:
    """engaged' = cut(new) or (engaged and in_reach(new)), elementwise (docs/landscape.md)."""
    return np.logical_or(cut, np.logical_and(engaged, in_reach))


def beam_angles(
    *,
    geometry: Geometry = DEFAULT_GEOMETRY,
    x: float,
    alpha: float,
    beta: float,
    engaged: tuple[bool, bool],
    n_directions: int = DEFAULT_DIRECTIONS,
) -> tuple[float, float]:
    """(theta_1, theta_2) in rad for one state and the given engagement *after* the update.

    ``engaged`` is the flag pair entering the state; it is updated with the state's own ``cut``
    and ``in_reach`` first (a cutting beam is engaged whatever was passed), so the value equals
    what a path arriving here with those flags sees. For MuJoCo comparisons hold the body at the
    pose and pass the engagement the path had (see :func:`beam_angles_along_path`).
    """
    theta, cut, reach = beam_contact_states(
        geometry,
        x=np.array([x], float),
        alpha=np.array([alpha], float),
        beta=np.array([beta], float),
        n_directions=n_directions,
    )
    eng = update_engagement(np.asarray(engaged, bool), cut=cut[:, 0, 0], in_reach=reach[:, 0, 0])
    out = np.where(eng, theta[:, 0, 0], 0.0)
    return (float(out[0]), float(out[1]))


def beam_angles_along_path(
    *,
    geometry: Geometry = DEFAULT_GEOMETRY,
    x: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    engaged: tuple[bool, bool] = (False, False),
    n_directions: int = DEFAULT_DIRECTIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Beam angles along a sequence of states, carrying the engagement flags from state to state.

    x, alpha, beta: (n,) (m, rad). ``engaged`` enters the first state. Returns ``theta`` (n, 2) rad
    and ``engaged`` (n, 2) bool, the flags in force at each state.
    """
    x, alpha, beta = (np.atleast_1d(np.asarray(a, float)) for a in (x, alpha, beta))
    if not (x.shape == alpha.shape == beta.shape) or x.ndim != 1:
        raise ValueError(
            f"x, alpha, beta must be equal-length 1-D arrays, got {x.shape}, {alpha.shape}, "
            f"{beta.shape}"
        )
    theta_out = np.zeros((len(x), N_BEAMS))
    eng_out = np.zeros((len(x), N_BEAMS), bool)
    eng = np.asarray(engaged, bool)
    for i in range(len(x)):
        theta, cut, reach = beam_contact_states(
            geometry,
            x=x[i : i + 1],
            alpha=alpha[i : i + 1],
            beta=beta[i : i + 1],
            n_directions=n_directions,
        )
        eng = update_engagement(eng, cut=cut[:, 0, 0], in_reach=reach[:, 0, 0])
        eng_out[i] = eng
        theta_out[i] = np.where(eng, theta[:, 0, 0], 0.0)
    return theta_out, eng_out
