"""Poses of the body and the beams in viser's terms (wxyz quaternions, world frame, +Z up).

Conventions follow ``planner.params``: body orientation R = Rx(alpha) Ry(beta); beam i is hinged
on the ground at (hinge_x, centre_y(i), 0) and theta_i >= 0 rotates it about +Y, tipping it
forward (+X). Pure functions over floats and numpy arrays; no viser import.
"""

from __future__ import annotations

import math

import numpy as np

Quaternion = tuple[float, float, float, float]  # (w, x, y, z)


def quat_x(angle: float) -> Quaternion:
    """Rotation by ``angle`` (rad) about +X."""
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def quat_y(angle: float) -> Quaternion:
    """Rotation by ``angle`` (rad) about +Y."""
    return (math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0)


def quat_mul(p: Quaternion, q: Quaternion) -> Quaternion:
    """Hamilton product p q (apply q first, then p)."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def body_wxyz(roll: float, pitch: float) -> Quaternion:
    """Body orientation R = Rx(roll) Ry(pitch) as a quaternion."""
    return quat_mul(quat_x(roll), quat_y(pitch))


def beam_wxyz(theta: float) -> Quaternion:
    """Beam orientation about its hinge: Ry(theta), theta >= 0 tips it towards +X."""
    return quat_y(theta)


def arrow_points(
    points: np.ndarray, forces: np.ndarray, scale_m_per_n: float
) -> tuple[np.ndarray, np.ndarray]:
    """Arrows from each contact point along its force, ``scale_m_per_n`` metres per newton.

    ``points``, ``forces``: (N, 3); rows with a NaN (no contact) are dropped.
    Returns ``(segments, kept)``: segments (M, 2, 3) float32 start/end points and the (M,)
    indices of the rows kept.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    forces = np.asarray(forces, dtype=float).reshape(-1, 3)
    ok = np.isfinite(points).all(axis=1) & np.isfinite(forces).all(axis=1)
    kept = np.flatnonzero(ok)
    start = points[kept]
    segments = np.stack([start, start + scale_m_per_n * forces[kept]], axis=1)
    return segments.astype(np.float32), kept
