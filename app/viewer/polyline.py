"""A line through points, drawn with viser line segments: created empty and hidden, then shown
once it has two points to join."""

from __future__ import annotations

import numpy as np
import viser


def add_polyline(
    scene: viser.SceneApi, name: str, *, color: tuple[int, int, int], thickness: float
) -> viser.LineSegmentsHandle:
    """An empty, hidden line ``thickness`` screen pixels wide; :func:`set_polyline` draws it."""
    return scene.add_line_segments(
        name,
        points=np.zeros((1, 2, 3), dtype=np.float32),
        colors=color,
        thickness=thickness,
        thickness_units="screen",
        visible=False,
    )


def set_polyline(handle: viser.LineSegmentsHandle, points: np.ndarray | None) -> None:
    """Draw the line through ``points`` (M, 3), skipping non-finite rows; hide it when
    ``points`` is None or fewer than two rows are left."""
    if points is None:
        handle.visible = False
        return
    points = np.asarray(points, dtype=np.float32)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < 2:
        handle.visible = False
        return
    handle.points = np.stack([points[:-1], points[1:]], axis=1)
    handle.visible = True
