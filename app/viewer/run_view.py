"""What one tab draws of its run: the scene layers and the panel, updated from the playback.

The adapter at the edge of the viewer (docs/viewer.md): the scene handles and widgets are created
once, in ``__init__`` (a compared run's ghost robot the first time one is compared, then kept);
:meth:`RunView.update` only sets poses, paths, the slice, the slider, the camera and the plot
cursor from the tracks and a :class:`~app.viewer.playback.Playback`, each at its own rate, and
sends nothing that did not change.

In a field the view follows the row the body is at (``app.viewer.field.row_of``): that row's
beams are highlighted and labelled, and the landscape layers (box, slice, plan, executed path,
markers) show that row's landscape, in its frame (X from its hinges), placed at its hinges. A
fixed camera preset is re-aimed at each row the body reaches.
"""

from __future__ import annotations

import numpy as np
import viser

from app.viewer.camera import CameraPose, field_pose, follow_pose, shifted
from app.viewer.field import FieldRow, row_label, row_of, rows_of
from app.viewer.landscape_layer import LandscapeLayer
from app.viewer.landscape_source import LandscapeCloud, LandscapeView
from app.viewer.moments import Moment
from app.viewer.panel import FORCE_SCALE, Controls, Panel
from app.viewer.periodic import Periodic
from app.viewer.playback import Playback
from app.viewer.robot_scene import RobotScene
from app.viewer.slice_layer import ORIGIN as SLICE_ORIGIN
from app.viewer.slice_layer import SliceLayer
from app.viewer.track import Sample, Track

TRAIL_PERIOD_S = 0.2  # trail and executed path
SLIDER_PERIOD_S = 0.1
PLOT_PERIOD_S = 0.5
SLICE_PERIOD_S = 0.2  # a new slice image at most this often (each is a texture)
MARKER_PERIOD_S = 0.1  # the slice's state marker: a message per tab, so not every pose
PATH_POINTS = 120  # trail and executed path, decimated: each redraw resends the polyline
GHOST_OPACITY = 0.35
FOLLOW_MIN_MOVE_M = 1e-3  # the follow camera moves when the body has moved this far


class RunView:
    def __init__(
        self,
        client: viser.ClientHandle,
        controls: Controls,
        *,
        initial_camera: CameraPose | None = None,
    ) -> None:
        """``initial_camera``: the preset the tab's camera starts at (re-aimed at each row)."""
        self.client = client
        self.show_trail = True
        self.follow_camera = False
        self.slice_pin: float | None = None  # the slice's X from the panel; None: the body's
        self.landscape_view: LandscapeView | None = None  # the current row's
        self.compared: list[Track] = []
        self.compared_rows: list[tuple[FieldRow, ...]] = []
        self.moments: tuple[Moment, ...] = ()
        self.row = 0  # the row the view shows as being crossed
        self.row_views: dict[int, LandscapeView | None] = {}  # by row, as they are computed
        self.row_clouds: dict[int, LandscapeCloud | None] = {}
        self.fraction = 0.1  # of the landscape's states the cloud shows
        self.camera_preset = initial_camera  # the fixed preset (about the first row), if any
        self._camera_hinge = 0.0  # hinge X the fixed preset is aimed at
        self._periodic = Periodic("trail", "slider", "plot", "slice", "marker")
        self._shown = -1  # sample index of the body's pose
        self._marker_shown = -1  # and of the slice's state marker
        self._ghosts_shown: list[int] = []
        self._trail_shown = -1
        self._plotted: tuple[object, ...] = ()  # what the plots hold: tracks, versions, moments
        self._cursor = -1.0  # time of the plots' cursor
        self._camera_at: np.ndarray | None = None  # body position the follow camera aims at
        self._row_shown = -1  # sample index the current row was judged at
        self.ghosts: list[RobotScene] = []
        with client.atomic():
            self.robot = RobotScene(client.scene, scale_m_per_n=FORCE_SCALE)
            self.landscape = LandscapeLayer(client.scene)
            self.slice = SliceLayer(client.scene)
            self.panel = Panel(client.gui, controls)
        self.rows: tuple[FieldRow, ...] = self.robot.rows

    def invalidate(self) -> None:
        """Redraw everything at the next update (another run, a seek, a new force scale)."""
        self._shown = self._trail_shown = self._marker_shown = -1
        self._ghosts_shown = [-1] * len(self.compared)
        self._row_shown = -1
        self._plotted = ()
        self._cursor = -1.0
        self._camera_at = None
        self._periodic.reset()

    def set_force_scale(self, scale_m_per_n: float) -> None:
        self.robot.scale_m_per_n = scale_m_per_n
        self._shown = -1

    def set_trail_layer(self, shown: bool) -> None:
        self.show_trail = shown
        if not shown:
            self.robot.trail.visible = False
        self._trail_shown = -1

    def set_compared(
        self, tracks: list[Track], rows: list[tuple[FieldRow, ...]] | None = None
    ) -> None:
        """Compared runs' tracks, drawn as ghosts on the same time axis (creating their robots
        the first time they are needed), each ghost's beams laid out as its run's ``rows``."""
        with self.client.atomic():
            while len(self.ghosts) < len(tracks):
                self.ghosts.append(
                    RobotScene(
                        self.client.scene,
                        root=f"/ghost{len(self.ghosts) + 1}",
                        opacity=GHOST_OPACITY,
                        scale_m_per_n=self.robot.scale_m_per_n,
                    )
                )
            for i, ghost in enumerate(self.ghosts):
                ghost.root.visible = i < len(tracks)
                if rows and i < len(rows):
                    ghost.set_rows(rows[i])
        self.compared = tracks
        self.compared_rows = list(rows or [])
        self.invalidate()

    def set_rows(self, rows: tuple[FieldRow, ...]) -> None:
        """A run's rows (one for the paper's run): the beams laid out, no landscape yet, the
        first row current."""
        with self.client.atomic():
            self.rows = rows
            self.row_views, self.row_clouds = {}, {}
            self.robot.set_rows(rows)
            self.row = -1
            self._enter_row(0)
        self.invalidate()

    @property
    def field(self) -> bool:
        return len(self.rows) > 1

    def set_row_view(self, index: int, view: LandscapeView | None) -> None:
        """Row ``index``'s landscape (None: it could not be built), shown while it is current."""
        self.row_views[index] = view
        if index == self.row:
            self.set_landscape_view(view)

    def set_row_cloud(self, index: int, cloud: LandscapeCloud | None, fraction: float) -> None:
        """Row ``index``'s cloud of its lowest ``fraction`` of states (None: not available)."""
        self.row_clouds[index] = cloud
        self.fraction = fraction
        if index == self.row:
            self._show_cloud()

    def _show_cloud(self) -> None:
        note = self.landscape.set_cloud(self.row_clouds.get(self.row), self.fraction)
        self.panel.landscape_note.content = note

    def set_landscape_view(self, view: LandscapeView | None) -> None:
        with self.client.atomic():
            self.landscape_view = view
            if view is None:
                self.slice.clear()
                self.landscape.set_surfaces(())
            else:
                self.slice.forget()
                self.landscape.set_surfaces(view.surfaces)
        self._periodic.reset()

    def _enter_row(self, index: int) -> None:
        """Show row ``index`` as the one being crossed: its beams, label, plan and landscape, the
        landscape layers at its hinges, a fixed camera preset re-aimed there."""
        if index == self.row:
            return
        self.row = index
        row = self.rows[index]
        self.robot.set_current_row(index)
        self.robot.set_row_text(row_label(row, len(self.rows)))
        self.landscape.set_hinge_x(row.hinge_x)
        self.slice.set_hinge_x(row.hinge_x)
        self.landscape.set_plan(row.plan)
        self.slice.set_plan(row.plan)
        if index in self.row_views:
            self.set_landscape_view(self.row_views[index])
        elif self.landscape_view is not None:
            self.set_landscape_view(None)
        if index in self.row_clouds or self.field:
            self._show_cloud()
        self._trail_shown = -1
        if self.camera_preset is not None and row.hinge_x != self._camera_hinge:
            self._camera_hinge = row.hinge_x
            self._aim(shifted(self.camera_preset, row.hinge_x))

    def set_slice_pin(self, x: float | None) -> None:
        """The slice at ``x`` (m) from now on; None: at the body's X."""
        self.slice_pin = x
        self.slice.forget()
        self._periodic.reset()

    def set_camera(self, pose: CameraPose | None, *, whole_field: bool = False) -> None:
        """Move the camera to ``pose`` (a preset about the first row's hinges, aimed at the
        current row's and at each row the body reaches), or with ``whole_field`` to frame every
        row and stay; None follows the body from now on."""
        self.follow_camera = pose is None and not whole_field
        self._camera_at = None
        self.camera_preset = None
        if whole_field:
            first, last = self.rows[0].hinge_x, self.rows[-1].hinge_x
            self._aim(field_pose(first, last, landscape_y=SLICE_ORIGIN[1]))
        elif pose is None:
            self._shown = -1  # aim at the body at the next update, even while paused
        else:
            self.camera_preset = pose
            self._camera_hinge = self.rows[max(self.row, 0)].hinge_x
            self._aim(shifted(pose, self._camera_hinge))

    def _aim(self, pose: CameraPose) -> None:
        with self.client.atomic():
            self.client.camera.up_direction = pose.up
            self.client.camera.position = pose.position
            self.client.camera.look_at = pose.look_at

    def update(self, track: Track | None, playback: Playback, now: float) -> None:
        """Show ``track`` (None: no samples yet) and the compared tracks at ``playback``'s
        time; ``now`` is the wall clock (s, monotonic)."""
        self.panel.show_playback(playback)
        if track is None:
            return
        t_s = playback.t_s
        i = track.index_at(t_s)
        with self.client.atomic():
            if i != self._row_shown:
                sample = track.sample(i)
                if sample is not None:
                    self._enter_row(row_of(self.rows, sample.position[0]))
                    self._row_shown = i
            if i != self._shown:
                sample = track.sample(i)
                if sample is not None:
                    self._show_sample(sample)
                    self._shown = i
            if i != self._marker_shown and self._periodic.due("marker", now, MARKER_PERIOD_S):
                sample = track.sample(i)
                if sample is not None:
                    self.slice.set_now(sample.roll, sample.pitch)
                    self._marker_shown = i
            self._update_ghosts(t_s)
            if self._periodic.due("slice", now, SLICE_PERIOD_S):
                self._update_slice(track, i)
            if i != self._trail_shown and self._periodic.due("trail", now, TRAIL_PERIOD_S):
                points = PATH_POINTS * len(self.rows)
                if self.show_trail:
                    self.robot.set_trail(track.path(i, points))
                executed = self._row_path(track.configuration_path(i, points))
                self.landscape.set_executed(executed)
                self.slice.set_executed(executed)
                self._trail_shown = i
        duration = max([track.duration_s, *(c.duration_s for c in self.compared)])
        if self._periodic.due("slider", now, SLIDER_PERIOD_S):
            self.panel.show_time(t_s, duration)
        tracks = [track, *self.compared]
        plotted = (*((t, t.version) for t in tracks), self.moments)
        if (plotted != self._plotted or t_s != self._cursor) and self._periodic.due(
            "plot", now, PLOT_PERIOD_S
        ):
            if plotted != self._plotted:
                self.panel.plots.set_tracks(tracks, self.moments, [self.rows, *self.compared_rows])
                self._plotted = plotted
            self.panel.plots.set_time(t_s)
            self._cursor = t_s

    def _row_path(self, path: np.ndarray) -> np.ndarray:
        """The (M, 3) executed (X, roll, pitch) path's part at the current row, X from its
        hinges (the whole path for one row)."""
        if not self.field:
            return path
        part = path[rows_of(self.rows, path[:, 0]) == self.row]
        return part - np.array([self.rows[self.row].hinge_x, 0.0, 0.0])

    def _show_sample(self, sample: Sample) -> None:
        self.robot.update(sample)
        local_x = sample.position[0] - self.rows[max(self.row, 0)].hinge_x
        self.landscape.set_now((local_x, sample.roll, sample.pitch))
        if self.follow_camera and np.isfinite(sample.position).all():
            at = np.asarray(sample.position)
            if self._camera_at is None or np.abs(at - self._camera_at).max() > FOLLOW_MIN_MOVE_M:
                self._camera_at = at
                self._aim(follow_pose((float(at[0]), float(at[1]), float(at[2]))))

    def _update_ghosts(self, t_s: float) -> None:
        for k, (ghost, track) in enumerate(zip(self.ghosts, self.compared, strict=False)):
            j = track.index_at(t_s)
            if j == self._ghosts_shown[k]:
                continue
            sample = track.sample(j)
            if sample is not None:
                ghost.update(sample)
                self._ghosts_shown[k] = j

    def _update_slice(self, track: Track, i: int) -> None:
        """The slice at the pinned X, or at the body's (clamped to the grid)."""
        view = self.landscape_view
        if view is None:
            return
        if self.slice_pin is not None:
            x = self.slice_pin
        else:
            sample = track.sample(i)
            if sample is None or not np.isfinite(sample.position[0]):
                return
            x = sample.position[0] - self.rows[max(self.row, 0)].hinge_x
        index = view.volume.index_x(x)
        if index == self.slice.shown_index:
            return
        self.slice.show(
            view.volume,
            index,
            view.images[index],
            view.basins[index],
            pinned=self.slice_pin is not None,
        )
        self.landscape.set_slice_x(float(view.volume.x[index]))
