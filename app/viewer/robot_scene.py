"""The robot layer: ground, the two hinged beams, the ellipsoidal body, contact arrows, trail.

One adapter per viser client: handles are created once in ``__init__``; ``update`` only sets
poses and arrow endpoints. Node names are stable (tests read them from the page's scene tree):

- ``/robot/body`` (a frame at the body's geometric centre, R = Rx(alpha) Ry(beta)) with the
  ellipsoid ``/robot/body/shell`` (semi-axes a, b, c) and a nose marker on +x.
- ``/robot/beam1``, ``/robot/beam2``: hinge frames at (hinge_x, centre_y(i), 0) rotated by
  Ry(theta_i); each holds its plate ``/robot/beamI/plate`` (h x w x L, base on the hinge).
- ``/robot/force1``, ``/robot/force2``: the force of each beam on the body, drawn from the
  contact point, ``scale_m_per_n`` metres per newton; hidden while the beam is not in contact.
- ``/robot/trail``: the body centre's path up to the current time.

A compared run's robot is the same layer under another root (``/ghost1`` ...), translucent and
without the ground.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import viser

from app.viewer.kinematics import arrow_points, beam_wxyz, body_wxyz
from app.viewer.polyline import add_polyline, set_polyline
from app.viewer.track import Sample
from planner.params import BeamParams, BodyParams

BODY_COLOR = (70, 110, 200)
BEAM_COLORS = ((214, 120, 40), (190, 80, 150))  # beam 1 (left), beam 2 (right)
FORCE_COLOR = (220, 30, 30)
TRAIL_COLOR = (40, 40, 40)
GHOST_COLOR = (150, 150, 165)  # a compared run's body: grey, translucent


class RobotScene:
    """Scene handles for one client; ``update(sample)`` moves them."""

    def __init__(
        self,
        scene: viser.SceneApi,
        *,
        body: BodyParams | None = None,
        beams: BeamParams | None = None,
        scale_m_per_n: float = 0.05,
        root: str = "/robot",
        opacity: float | None = None,
    ) -> None:
        body = body or BodyParams()
        beams = beams or BeamParams()
        self._beams = beams
        self.scale_m_per_n = scale_m_per_n
        ghost = root != "/robot"
        if not ghost:
            scene.add_grid(
                "/ground",
                width=0.8,
                height=0.5,
                cell_size=0.02,
                section_size=0.1,
                position=(0.05, 0.0, 0.0),
                plane_color=(235, 238, 230),
                plane_opacity=0.6,
            )
        self.root = scene.add_frame(root, show_axes=False)
        self.body = scene.add_frame(
            f"{root}/body", show_axes=False, position=(0.0, 0.0, body.centre_height)
        )
        scene.add_icosphere(
            f"{root}/body/shell",
            radius=1.0,
            scale=body.semi_axes,
            color=GHOST_COLOR if ghost else BODY_COLOR,
            subdivisions=4,
            opacity=opacity,
            cast_shadow=not ghost,
        )
        scene.add_icosphere(
            f"{root}/body/nose",
            radius=0.008,
            color=(250, 220, 40),
            position=(body.a, 0.0, 0.0),
            opacity=opacity,
        )
        self.beams: list[viser.FrameHandle] = []
        for i in (1, 2):
            hinge = scene.add_frame(
                f"{root}/beam{i}",
                show_axes=False,
                position=(beams.hinge_x, beams.centre_y(i), 0.0),
            )
            scene.add_box(
                f"{root}/beam{i}/plate",
                dimensions=(beams.thickness, beams.width, beams.length),
                position=(0.0, 0.0, beams.length / 2),
                color=BEAM_COLORS[i - 1],
                opacity=opacity,
                cast_shadow=not ghost,
            )
            self.beams.append(hinge)
        self.forces: list[viser.ArrowsHandle] = [
            scene.add_arrows(
                f"{root}/force{i}",
                points=np.zeros((1, 2, 3), dtype=np.float32),
                colors=FORCE_COLOR,
                shaft_radius=0.0025,
                head_radius=0.006,
                head_length=0.012,
                visible=True,
            )
            for i in (1, 2)
        ]
        self.trail = add_polyline(scene, f"{root}/trail", color=TRAIL_COLOR, thickness=2.0)

    def set_gap(self, gap_m: float) -> None:
        """Move the hinges for a run's beam gap d (inner edges 2 (d/2) apart)."""
        beams = dataclasses.replace(self._beams, gap=gap_m)
        for i, hinge in enumerate(self.beams, start=1):
            hinge.position = (beams.hinge_x, beams.centre_y(i), 0.0)

    def update(self, sample: Sample) -> None:
        """Set the body and beam poses and the contact arrows to ``sample``."""
        if np.isfinite(sample.position).all():
            self.body.position = sample.position
        if np.isfinite((sample.roll, sample.pitch)).all():
            self.body.wxyz = body_wxyz(sample.roll, sample.pitch)
        for hinge, theta in zip(self.beams, sample.theta, strict=True):
            if np.isfinite(theta):
                hinge.wxyz = beam_wxyz(theta)
        segments, kept = arrow_points(
            sample.contact_points, sample.contact_forces, self.scale_m_per_n
        )
        for i, arrow in enumerate(self.forces):
            hits = np.flatnonzero(kept == i)
            if len(hits):
                arrow.points = segments[hits[:1]]
                arrow.visible = True
            elif arrow.visible:
                arrow.visible = False

    def set_trail(self, path: np.ndarray) -> None:
        """Draw the body centre's path, (M, 3) points; hidden below two points."""
        set_polyline(self.trail, path)
