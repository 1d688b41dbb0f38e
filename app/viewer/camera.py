"""Camera presets: where each one puts a tab's camera (world frame, +Z up, metres).

Pure data and arithmetic (no viser). Every preset but *follow* is a fixed pose framing one part
of the scene; *follow* keeps a fixed offset from the body, re-aimed as playback moves it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Vec3 = tuple[float, float, float]
UP: Vec3 = (0.0, 0.0, 1.0)
FOLLOW_OFFSET: Vec3 = (0.06, -0.42, 0.16)  # camera minus body centre, behind and to the right


@dataclass(frozen=True)
class CameraPose:
    position: Vec3
    look_at: Vec3
    up: Vec3 = UP


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def presets(*, landscape_centre: Vec3, slice_centre: Vec3) -> dict[str, CameraPose]:
    """The fixed presets by name: *overview* (the initial camera), *side* (the body and beams
    seen along -y, the pitch plane), *top* (straight down, slightly tilted so +y stays up on
    screen), *landscape* (the 3D landscape and its slice side by side, from the front),
    *slice* (the slice face-on, its colour bar included)."""
    between = tuple((a + b) / 2 for a, b in zip(landscape_centre, slice_centre, strict=True))
    mid: Vec3 = (float(between[0]), float(between[1]), float(between[2]))
    span = float(np.linalg.norm(np.subtract(landscape_centre, slice_centre)))
    return {
        "overview": CameraPose((0.10, -0.66, 0.34), (0.06, 0.16, 0.17)),
        "side": CameraPose((0.04, -0.62, 0.09), (0.04, 0.0, 0.08)),
        "top": CameraPose((0.04, -0.02, 0.78), (0.04, 0.0, 0.0)),
        # From the front, above and to the right: the slice face-on enough to read, the 3D box
        # at an angle so none of its axes is seen end-on.
        "landscape": CameraPose(_add(mid, (0.18, -0.30 - 1.0 * span, 0.32)), mid),
        "slice": CameraPose(
            _add(slice_centre, (0.03, -0.55, 0.0)), _add(slice_centre, (0.03, 0.0, 0.0))
        ),
    }


def shifted(pose: CameraPose, dx: float) -> CameraPose:
    """``pose`` moved ``dx`` metres along +X (the same view of a row hinged ``dx`` further on)."""
    d: Vec3 = (dx, 0.0, 0.0)
    return CameraPose(_add(pose.position, d), _add(pose.look_at, d), pose.up)


def field_pose(first_x: float, last_x: float, *, landscape_y: float) -> CameraPose:
    """*Field*: every row of a field hinged from ``first_x`` to ``last_x`` (m) in view, from the
    front and above, far enough back that the field's length fits the view, the landscape
    layers (at ``landscape_y``) behind the rows included. Aimed a little past the middle, so
    the field sits in the part of the page the panel leaves free (its left)."""
    length = last_x - first_x + 0.7
    mid = (first_x + last_x) / 2 + 0.05
    look: Vec3 = (mid + 0.12 * length, landscape_y / 3, 0.1)
    return CameraPose((look[0], look[1] - 0.2 - 0.5 * length, 0.15 + 0.3 * length), look)


def follow_pose(body: Vec3, offset: Vec3 = FOLLOW_OFFSET) -> CameraPose:
    """The *follow* camera for the body's centre at ``body``."""
    return CameraPose(_add(body, offset), body)
