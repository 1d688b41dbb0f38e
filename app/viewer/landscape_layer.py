"""The potential-energy landscape beside the robot, in an (X, alpha, beta) frame.

The layer draws, under ``/landscape`` (placed beside the robot, axes labelled):

- ``/landscape/iso0`` .. ``iso2``: isosurfaces at a few energy levels (relative to the run's
  start), translucent, coloured by level on the slice's ramp;
- ``/landscape/cloud``: optionally, the landscape's lowest-energy states (a chosen fraction, so
  the valleys show through), coloured by energy (low = dark blue);
- ``/landscape/slice_plane``: where the slice (``app.viewer.slice_layer``) cuts the box;
- ``/landscape/plan``: the planned path (``result["plan"]["path"]``), when the strategy planned;
- ``/landscape/executed``: the executed path (series x_m, roll_rad, pitch_rad) up to now;
- ``/landscape/now``: a marker at the current state.

Configuration coordinates map to scene metres by :class:`ConfigFrame`; X is measured from the
hinges of the row the landscape is that of, and the layer stands beside that row
(:meth:`LandscapeLayer.set_hinge_x`). The cloud itself comes
from ``planner.landscape`` (see :mod:`app.viewer.landscape_source`); without it the frame,
paths and marker are still drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser

from app.viewer.isosurface import Isosurface
from app.viewer.landscape_slice import RAMP, ramp_colors
from app.viewer.landscape_source import LandscapeCloud
from app.viewer.polyline import add_polyline, set_polyline

PLAN_COLOR = (20, 160, 60)
EXECUTED_COLOR = (220, 40, 40)
N_SURFACES = 3  # isosurface handles per tab (app.viewer.isosurface.LEVEL_FRACTIONS)
SURFACE_OPACITY = 0.3


@dataclass(frozen=True)
class ConfigFrame:
    """Maps (X [m], alpha [rad], beta [rad]) to scene coordinates of the landscape frame.

    X runs along scene x, roll alpha along scene y, pitch beta along scene z; each axis spans
    ``half_size`` metres either side of the frame's origin over the landscape's range.
    """

    origin: tuple[float, float, float] = (0.02, 0.45, 0.36)
    x_range: tuple[float, float] = (-0.12, 0.12)
    angle_range: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    half_size: float = 0.14

    def to_scene(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) configurations to (N, 3) scene points, relative to ``origin``."""
        q = np.asarray(q, dtype=float).reshape(-1, 3)
        lo = np.array([self.x_range[0], self.angle_range[0], self.angle_range[0]])
        hi = np.array([self.x_range[1], self.angle_range[1], self.angle_range[1]])
        unit = (q - lo) / (hi - lo) * 2.0 - 1.0  # [-1, 1] on each axis
        return (unit * self.half_size).astype(np.float32)


def energy_colors(energy: np.ndarray) -> np.ndarray:
    """(N,) energies to (N, 3) uint8 colours on a blue-green-yellow ramp (low = blue)."""
    e = np.asarray(energy, dtype=float)
    lo, hi = np.nanmin(e), np.nanmax(e)
    u = np.zeros_like(e) if hi <= lo else (e - lo) / (hi - lo)
    return ramp_colors(u)


class LandscapeLayer:
    """Scene handles of the landscape frame for one client."""

    def __init__(self, scene: viser.SceneApi, *, frame: ConfigFrame = ConfigFrame()) -> None:
        self._scene = scene
        self.frame = frame
        self.root = scene.add_frame("/landscape", show_axes=False, position=frame.origin)
        self._add_axes()
        self.cloud: viser.PointCloudHandle | None = None
        self.plan = add_polyline(scene, "/landscape/plan", color=PLAN_COLOR, thickness=5.0)
        self.executed = add_polyline(
            scene, "/landscape/executed", color=EXECUTED_COLOR, thickness=2.5
        )
        self.now = scene.add_icosphere(
            "/landscape/now", radius=0.008, color=(255, 60, 60), visible=False
        )
        empty = np.zeros((3, 3), dtype=np.float32)
        self.surfaces = [
            scene.add_mesh_simple(
                f"/landscape/iso{i}",
                vertices=empty,
                faces=np.array([[0, 1, 2]], dtype=np.uint32),
                color=(int(RAMP[1 + i][0]), int(RAMP[1 + i][1]), int(RAMP[1 + i][2])),
                opacity=SURFACE_OPACITY,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
                visible=False,
            )
            for i in range(N_SURFACES)
        ]
        s = frame.half_size
        self.slice_plane = scene.add_box(
            "/landscape/slice_plane",
            color=(120, 120, 120),
            dimensions=(0.002, 2 * s, 2 * s),
            opacity=0.25,
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self.iso_legend = scene.add_label(
            "/landscape/iso_legend",
            "",
            position=(-s, 0.0, -s - 0.03),
            font_screen_scale=0.6,
            anchor="top-left",
        )
        self.show_points = False
        self.show_surfaces = True
        self.title = scene.add_label(
            "/landscape/title",
            "PE landscape: no data",
            position=(-frame.half_size, 0.0, frame.half_size + 0.02),
            font_screen_scale=0.8,
            anchor="bottom-left",
        )

    def _add_axes(self) -> None:
        s = self.frame.half_size
        corner = np.array([-s, -s, -s], dtype=np.float32)
        ends = corner + np.eye(3, dtype=np.float32) * 2 * s
        self._scene.add_line_segments(
            "/landscape/axes",
            points=np.stack([np.tile(corner, (3, 1)), ends], axis=1),
            colors=np.repeat(
                np.array([[[200, 40, 40]], [[40, 160, 40]], [[40, 80, 200]]], dtype=np.uint8),
                2,
                axis=1,
            ),
            thickness=2.0,
            thickness_units="screen",
        )
        x0, x1 = self.frame.x_range
        a0, a1 = (math.degrees(v) for v in self.frame.angle_range)
        labels = {
            "x": ("X (m)", (0.0, -s, -s), f"{x0:+.2f}", f"{x1:+.2f}"),
            "alpha": ("alpha roll (deg)", (-s, 0.0, -s), f"{a0:+.0f}", f"{a1:+.0f}"),
            "beta": ("beta pitch (deg)", (-s, -s, 0.0), f"{a0:+.0f}", f"{a1:+.0f}"),
        }
        for axis, (name, middle, low, high) in labels.items():
            k = ("x", "alpha", "beta").index(axis)
            self._scene.add_label(
                f"/landscape/label_{axis}", name, position=middle, font_screen_scale=0.7
            )
            for tag, text, sign in (("lo", low, -1), ("hi", high, 1)):
                pos = list(corner)
                pos[k] = sign * s
                self._scene.add_label(
                    f"/landscape/tick_{axis}_{tag}",
                    text,
                    position=tuple(pos),
                    font_screen_scale=0.6,
                )

    def set_hinge_x(self, hinge_x: float) -> None:
        """Stand beside the row hinged at world ``hinge_x`` (m): the frame's origin moves along
        scene x by as much, and everything drawn in it is that row's."""
        x0, y0, z0 = self.frame.origin
        position = (x0 + hinge_x, y0, z0)
        if tuple(self.root.position) != position:
            self.root.position = position

    def set_style(self, *, points: bool, surfaces: bool) -> None:
        """Which of the two 3D drawings show: the point cloud, the isosurfaces (or both)."""
        self.show_points, self.show_surfaces = points, surfaces
        if self.cloud is not None:
            self.cloud.visible = points
        for mesh in self.surfaces:
            mesh.visible = surfaces and mesh.vertices.shape[0] > 3
        self.iso_legend.visible = surfaces

    def set_surfaces(self, surfaces: tuple[Isosurface, ...]) -> None:
        """The isosurfaces (up to N_SURFACES, lowest level first), vertices in configuration
        coordinates; none hides them."""
        for i, mesh in enumerate(self.surfaces):
            if i < len(surfaces):
                mesh.vertices = self.frame.to_scene(surfaces[i].vertices)
                mesh.faces = surfaces[i].faces
                mesh.visible = self.show_surfaces
            elif mesh.visible:
                mesh.visible = False
        levels = ", ".join(f"{s.level_mj:+.0f}" for s in surfaces[: len(self.surfaces)])
        self.iso_legend.text = f"isosurfaces at E - E_start = {levels} mJ" if levels else ""

    def set_slice_x(self, x: float | None) -> None:
        """Where the slice cuts the box (None: hidden)."""
        if x is None or not self.frame.x_range[0] <= x <= self.frame.x_range[1]:
            if self.slice_plane.visible:
                self.slice_plane.visible = False
            return
        px = float(self.frame.to_scene(np.array([x, 0.0, 0.0]))[0, 0])
        self.slice_plane.position = (px, 0.0, 0.0)
        self.slice_plane.visible = True

    def set_cloud(self, cloud: LandscapeCloud | None, fraction: float) -> str:
        """Show ``cloud`` (the lowest ``fraction`` of the landscape's states), or nothing.
        Returns a one-line description for the panel."""
        if cloud is None:
            if self.cloud is not None:
                self.cloud.visible = False
            self.title.text = "PE landscape: not available"
            return "Landscape cloud not available for this run."
        finite = np.isfinite(cloud.energy)
        q, e = cloud.points[finite], cloud.energy[finite]
        points = self.frame.to_scene(q)
        colors = energy_colors(e)
        if self.cloud is None:
            self.cloud = self._scene.add_point_cloud(
                "/landscape/cloud",
                points=points,
                colors=colors,
                point_size=0.0022,
                point_shape="circle",
                visible=self.show_points,
            )
        else:
            self.cloud.points = points
            self.cloud.colors = colors
            self.cloud.visible = self.show_points
        self.title.text = f"PE landscape, {cloud.label} k = {cloud.k1:.3g}, {cloud.k2:.3g} N m/rad"
        return (
            f"Landscape: {cloud.label} k1 = {cloud.k1:.3g}, k2 = {cloud.k2:.3g} N m/rad; lowest "
            f"{fraction:.0%} of states, {len(e)} drawn, E {e.min() * 1e3:.0f} to "
            f"{e.max() * 1e3:.0f} mJ (absolute). Green: plan, red: executed path."
        )

    def set_plan(self, path: np.ndarray | None) -> None:
        """The planned path, (M, 3) rows of (X, alpha, beta)."""
        set_polyline(self.plan, None if path is None else self.frame.to_scene(path))

    def set_executed(self, path: np.ndarray) -> None:
        """The executed path so far, (M, 3) rows of (X, alpha, beta), inside the frame's X range
        (the run goes on past the landscape's X = 0.12 m)."""
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        x0, x1 = self.frame.x_range
        path = path[(path[:, 0] >= x0) & (path[:, 0] <= x1)]
        set_polyline(self.executed, self.frame.to_scene(path))

    def set_now(self, q: tuple[float, float, float]) -> None:
        """The current state's marker; hidden while X is outside the landscape."""
        if not np.isfinite(q).all():
            return
        inside = self.frame.x_range[0] <= q[0] <= self.frame.x_range[1]
        if not inside:
            if self.now.visible:
                self.now.visible = False
            return
        x, y, z = (float(v) for v in self.frame.to_scene(np.array(q))[0])
        self.now.position = (x, y, z)
        self.now.visible = True
