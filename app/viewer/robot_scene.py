"""The robot layer: ground, the hinged beams of every row, the ellipsoidal body, contact arrows,
trail.

One adapter per viser client: handles are created once (a field's extra beams the first time a
run needs them, then kept); ``update`` only sets poses and arrow endpoints. Node names are stable
(tests read them from the page's scene tree):

- ``/robot/body`` (a frame at the body's geometric centre, R = Rx(alpha) Ry(beta)) with the
  ellipsoid ``/robot/body/shell`` (semi-axes a, b, c) and a nose marker on +x.
- ``/robot/beam1`` .. ``/robot/beam{2R}``: hinge frames at (hinge_x, centre_y(i), 0) of each
  row rotated by Ry(theta_i), beam 2r+1 row r's left and 2r+2 its right; each holds its plate
  ``/robot/beamI/plate`` (h x w x L, base on the hinge).
- ``/robot/force1`` ..: the force of each beam on the body, drawn from the contact point,
  ``scale_m_per_n`` metres per newton; hidden while the beam is not in contact.
- ``/robot/row_label``: in a field, the row being crossed (its index, k, estimate and mode)
  above its beams, which keep their colours while the other rows' are muted.
- ``/robot/trail``: the body centre's path up to the current time.

A compared run's robot is the same layer under another root (``/ghost1`` ...), translucent and
without the ground.
"""

from __future__ import annotations

import numpy as np
import viser

from app.viewer.field import FieldRow
from app.viewer.kinematics import arrow_points, beam_wxyz, body_wxyz
from app.viewer.polyline import add_polyline, set_polyline
from app.viewer.track import Sample
from planner.params import BeamParams, BodyParams

BODY_COLOR = (70, 110, 200)
BEAM_COLORS = ((214, 120, 40), (190, 80, 150))  # beam 1 (left), beam 2 (right)
FORCE_COLOR = (220, 30, 30)
TRAIL_COLOR = (40, 40, 40)
GHOST_COLOR = (150, 150, 165)  # a compared run's body: grey, translucent
MUTED = 0.35  # a field's rows not being crossed: their beams' colours this much of the way
GROUND_BEFORE_M = 0.35  # the ground reaches this far before the first row's hinges
GROUND_AFTER_M = 0.45  # and this far past the last row's
ROW_LABEL_LIFT_M = 0.05  # the row label above the plates' tops


def muted(color: tuple[int, int, int]) -> tuple[int, int, int]:
    """``color`` blended towards light grey, for rows the body is not at."""
    grey = 225
    return (
        round(grey + MUTED * (color[0] - grey)),
        round(grey + MUTED * (color[1] - grey)),
        round(grey + MUTED * (color[2] - grey)),
    )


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
        self._template = beams or BeamParams()
        self._scene = scene
        self._root_name = root
        self._opacity = opacity
        self.scale_m_per_n = scale_m_per_n
        self.ghost = root != "/robot"
        self.ground: viser.GridHandle | None = None
        if not self.ghost:
            self.ground = scene.add_grid(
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
            color=GHOST_COLOR if self.ghost else BODY_COLOR,
            subdivisions=4,
            opacity=opacity,
            cast_shadow=not self.ghost,
        )
        scene.add_icosphere(
            f"{root}/body/nose",
            radius=0.008,
            color=(250, 220, 40),
            position=(body.a, 0.0, 0.0),
            opacity=opacity,
        )
        self.beams: list[viser.FrameHandle] = []
        self.plates: list[viser.BoxHandle] = []
        self.forces: list[viser.ArrowsHandle] = []
        self.rows: tuple[FieldRow, ...] = ()
        self.current_row = -1  # the row drawn as being crossed (-1: none yet)
        self.row_label = scene.add_label(
            f"{root}/row_label", "", font_screen_scale=0.8, anchor="bottom-center", visible=False
        )
        self._add_beams(2)
        self._place(
            (
                FieldRow(
                    0, self._template.hinge_x, self._template.offset_y, self._template.gap, 0, 0
                ),
            )
        )
        self.trail = add_polyline(scene, f"{root}/trail", color=TRAIL_COLOR, thickness=2.0)

    def _add_beams(self, n: int) -> None:
        """Create beam (hinge, plate) and force-arrow handles up to ``n`` beams."""
        t = self._template
        while len(self.beams) < n:
            i = len(self.beams) + 1
            self.beams.append(self._scene.add_frame(f"{self._root_name}/beam{i}", show_axes=False))
            self.plates.append(
                self._scene.add_box(
                    f"{self._root_name}/beam{i}/plate",
                    dimensions=(t.thickness, t.width, t.length),
                    position=(0.0, 0.0, t.length / 2),
                    color=BEAM_COLORS[(i - 1) % 2],
                    opacity=self._opacity,
                    cast_shadow=not self.ghost,
                )
            )
            self.forces.append(
                self._scene.add_arrows(
                    f"{self._root_name}/force{i}",
                    points=np.zeros((1, 2, 3), dtype=np.float32),
                    colors=FORCE_COLOR,
                    shaft_radius=0.0025,
                    head_radius=0.006,
                    head_length=0.012,
                    visible=True,
                )
            )

    def _place(self, rows: tuple[FieldRow, ...]) -> None:
        self.rows = rows
        n = 2 * len(rows)
        self._add_beams(n)
        for r, row in enumerate(rows):
            beams = row.beams(self._template)
            for side in (1, 2):
                hinge = self.beams[2 * r + side - 1]
                hinge.position = (beams.hinge_x, beams.centre_y(side), 0.0)
                hinge.wxyz = beam_wxyz(0.0)
                hinge.visible = True
        for i in range(n, len(self.beams)):
            self.beams[i].visible = False
            self.forces[i].visible = False
        if self.ground is not None:
            lo = rows[0].hinge_x - GROUND_BEFORE_M
            hi = rows[-1].hinge_x + GROUND_AFTER_M
            self.ground.width = hi - lo
            self.ground.position = ((lo + hi) / 2, 0.0, 0.0)
        self.current_row = -1
        self.set_current_row(0)

    def set_rows(self, rows: tuple[FieldRow, ...]) -> None:
        """Lay out the beams of ``rows`` (a run's field; one row for the paper's run), creating
        handles for beams not drawn before and hiding those a shorter field does not use."""
        if not rows:
            raise ValueError("a run has at least one row of beams, got none")
        self._place(rows)

    def set_current_row(self, index: int) -> None:
        """Mark row ``index`` as the one being crossed: in a field, its beams in their colours,
        the others muted, and the row label above it (one row: nothing changes)."""
        if index == self.current_row or not 0 <= index < len(self.rows):
            return
        self.current_row = index
        field = len(self.rows) > 1
        if not self.ghost:
            for i, plate in enumerate(self.plates[: 2 * len(self.rows)]):
                base = BEAM_COLORS[i % 2]
                plate.color = base if not field or i // 2 == index else muted(base)
        if field and not self.ghost:
            row = self.rows[index]
            self.row_label.position = (
                row.hinge_x,
                row.offset_y,
                self._template.length + ROW_LABEL_LIFT_M,
            )
            self.row_label.visible = True
        elif self.row_label.visible:
            self.row_label.visible = False

    def set_row_text(self, text: str) -> None:
        """The row label's text (shown only in a field)."""
        if self.row_label.text != text:
            self.row_label.text = text

    def update(self, sample: Sample) -> None:
        """Set the body and beam poses and the contact arrows to ``sample`` (beams the scene
        does not lay out, as a live run's before its field is known, are left out)."""
        if np.isfinite(sample.position).all():
            self.body.position = sample.position
        if np.isfinite((sample.roll, sample.pitch)).all():
            self.body.wxyz = body_wxyz(sample.roll, sample.pitch)
        n = min(2 * len(self.rows), len(sample.theta))
        for hinge, theta in zip(self.beams[:n], sample.theta[:n], strict=True):
            if np.isfinite(theta):
                hinge.wxyz = beam_wxyz(theta)
        segments, kept = arrow_points(
            sample.contact_points[:n], sample.contact_forces[:n], self.scale_m_per_n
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
