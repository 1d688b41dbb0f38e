"""The landscape slice: the (alpha, beta) energy map at one X, drawn as a plane in the scene.

Under ``/slice`` (a frame beside the 3D landscape, facing the default camera), handles created
once and then only re-posed or re-filled:

- ``/slice/heatmap``: E - E_start over roll (left to right) and pitch (bottom to top), the
  colour bar ``/slice/colorbar`` beside it with its range in mJ;
- ``/slice/now``: the current state's (alpha, beta); ``/slice/plan`` and ``/slice/executed``:
  the planned and executed paths projected on the slice;
- ``/slice/basin_pitch``, ``/slice/basin_roll``: labels at each mode's lowest state;
- ``/slice/title`` (the slice's X and the landscape's k) and the axis labels.

Which X is drawn (the body's, or the panel's slider) is the session's choice; this layer draws
what it is given. The images come precomputed (:func:`app.viewer.landscape_slice.slice_images`),
so showing another X only swaps one texture.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import viser

from app.viewer.kinematics import quat_x
from app.viewer.landscape_slice import Basin, LandscapeVolume, colour_bar_image
from app.viewer.polyline import add_polyline, set_polyline

ORIGIN = (-0.34, 0.45, 0.36)  # beside the 3D landscape (ConfigFrame's origin), left of it
HALF = 0.13  # metres from the centre to each edge of the map
ANGLE_HALF_RANGE = math.pi / 2  # the planner's grid: alpha, beta in [-90, 90] deg
PLAN_COLOR = (20, 160, 60)
EXECUTED_COLOR = (220, 40, 40)
Anchor = Literal["top-center", "center-left", "center-right", "bottom-left", "bottom-center"]
LIFT = 0.003  # paths and marker sit this far in front of the map, so they are not hidden by it


def slice_point(alpha: np.ndarray, beta: np.ndarray, lift: float = LIFT) -> np.ndarray:
    """(alpha, beta) rad to (N, 3) points in the slice frame: alpha along local x, beta along
    local y, the map spanning [-HALF, HALF] over [-90, 90] deg."""
    u = np.asarray(alpha, dtype=float) / ANGLE_HALF_RANGE * HALF
    v = np.asarray(beta, dtype=float) / ANGLE_HALF_RANGE * HALF
    return np.stack([u, v, np.full_like(u, lift)], axis=-1).reshape(-1, 3).astype(np.float32)


class SliceLayer:
    """Scene handles of the slice for one client."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self._scene = scene
        # Rx(90 deg): the map's local x stays world x, its local y becomes world z, its face
        # (local +z) looks along world -y, towards the default camera.
        self.root = scene.add_frame(
            "/slice", show_axes=False, position=ORIGIN, wxyz=quat_x(math.pi / 2)
        )
        blank = np.full((8, 8, 3), 235, dtype=np.uint8)
        self.heatmap = scene.add_image(
            "/slice/heatmap", blank, 2 * HALF, 2 * HALF, format="png", receive_shadow=False
        )
        self.colorbar = scene.add_image(
            "/slice/colorbar",
            colour_bar_image(),
            0.012,
            2 * HALF,
            format="png",
            position=(HALF + 0.02, 0.0, 0.0),
            receive_shadow=False,
        )
        self.bar_low = self._label("/slice/colorbar/low", "", (0.01, -HALF, 0.0), "center-left")
        self.bar_high = self._label("/slice/colorbar/high", "", (0.01, HALF, 0.0), "center-left")
        self.title = self._label(
            "/slice/title", "Landscape slice: no data", (-HALF, HALF + 0.012, 0.0), "bottom-left"
        )
        self._label("/slice/label_alpha", "alpha roll (deg)", (0.0, -HALF - 0.03, 0.0))
        self._label(
            "/slice/label_beta", "beta pitch (deg)", (-HALF - 0.01, 0.0, 0.0), "center-right"
        )
        for tag, sign in (("lo", -1), ("hi", 1)):
            text = f"{sign * 90:+d}"
            self._label(f"/slice/tick_alpha_{tag}", text, (sign * HALF, -HALF - 0.012, 0.0))
            self._label(
                f"/slice/tick_beta_{tag}", text, (-HALF - 0.005, sign * HALF, 0.0), "center-right"
            )
        self.plan = add_polyline(scene, "/slice/plan", color=PLAN_COLOR, thickness=4.0)
        self.executed = add_polyline(scene, "/slice/executed", color=EXECUTED_COLOR, thickness=2.5)
        self.now = scene.add_icosphere(
            "/slice/now",
            radius=0.006,
            color=(255, 60, 60),
            position=(0.0, 0.0, LIFT),
            visible=False,
        )
        self.basin_labels = {
            name: self._label(
                f"/slice/basin_{name}", f"{name} basin", (0.0, 0.0, LIFT), "bottom-center"
            )
            for name in ("pitch", "roll")
        }
        for label in self.basin_labels.values():
            label.visible = False
        self._shown_index = -1

    def _label(
        self,
        name: str,
        text: str,
        position: tuple[float, float, float],
        anchor: Anchor = "top-center",
    ) -> viser.LabelHandle:
        return self._scene.add_label(
            name,
            text,
            position=position,
            font_screen_scale=0.65,
            anchor=anchor,
        )

    def clear(self) -> None:
        """No landscape: a blank map, no basins (the paths and marker stay)."""
        self.heatmap.image = np.full((8, 8, 3), 235, dtype=np.uint8)
        self.title.text = "Landscape slice: not available"
        self.bar_low.text = self.bar_high.text = ""
        for label in self.basin_labels.values():
            label.visible = False
        self._shown_index = -1

    def show(
        self,
        volume: LandscapeVolume,
        index: int,
        image: np.ndarray,
        basins: tuple[Basin, ...],
        *,
        pinned: bool,
    ) -> None:
        """The map at ``volume.x[index]`` (its precomputed ``image`` and ``basins``); ``pinned``
        says the X comes from the panel's slider, not from the body."""
        if index == self._shown_index:
            return
        self._shown_index = index
        self.heatmap.image = image
        lo, hi = volume.colour_range_mj
        self.bar_low.text = f"{lo:+.0f}"
        self.bar_high.text = f"{hi:+.0f} mJ"
        source = "slider" if pinned else "body"
        self.title.text = (
            f"E - E_start (mJ) at X = {volume.x[index]:+.3f} m ({source}); "
            f"{volume.label} k = {volume.k1:.3g}, {volume.k2:.3g} N m/rad"
        )
        shown = set()
        for basin in basins:
            label = self.basin_labels[basin.name]
            point = slice_point(np.array([basin.alpha]), np.array([basin.beta]), 2 * LIFT)[0]
            label.position = (float(point[0]), float(point[1]), float(point[2]))
            label.text = f"{basin.name} basin {basin.energy_mj:+.0f}"
            label.visible = True
            shown.add(basin.name)
        for name, label in self.basin_labels.items():
            if name not in shown and label.visible:
                label.visible = False

    def set_hinge_x(self, hinge_x: float) -> None:
        """Stand beside the row hinged at world ``hinge_x`` (m), as the 3D landscape does."""
        position = (ORIGIN[0] + hinge_x, ORIGIN[1], ORIGIN[2])
        if tuple(self.root.position) != position:
            self.root.position = position

    @property
    def shown_index(self) -> int:
        return self._shown_index

    def forget(self) -> None:
        """Redraw the map at the next :meth:`show`, even at the same X."""
        self._shown_index = -1

    def set_now(self, alpha: float, beta: float) -> None:
        """The current state's marker at (alpha, beta) rad."""
        if not math.isfinite(alpha) or not math.isfinite(beta):
            return
        x, y, z = (float(c) for c in slice_point(np.array([alpha]), np.array([beta]))[0])
        self.now.position = (x, y, z)
        self.now.visible = True

    def set_plan(self, path: np.ndarray | None) -> None:
        """The planned path's (alpha, beta) from its (M, 3) rows of (X, alpha, beta)."""
        set_polyline(self.plan, None if path is None else slice_point(path[:, 1], path[:, 2]))

    def set_executed(self, path: np.ndarray) -> None:
        """The executed path's (alpha, beta) from its (M, 3) rows of (X, roll, pitch)."""
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        set_polyline(self.executed, slice_point(path[:, 1], path[:, 2]))
