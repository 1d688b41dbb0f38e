"""What one tab draws of its run: the scene layers and the panel, updated from the playback.

The adapter at the edge of the viewer (docs/viewer.md): the scene handles and widgets are created
once, in ``__init__`` (a compared run's ghost robot the first time one is compared, then kept);
:meth:`RunView.update` only sets poses, paths, the slice, the slider, the camera and the plot
cursor from the tracks and a :class:`~app.viewer.playback.Playback`, each at its own rate, and
sends nothing that did not change.
"""

from __future__ import annotations

import numpy as np
import viser

from app.viewer.camera import CameraPose, follow_pose
from app.viewer.landscape_layer import LandscapeLayer
from app.viewer.landscape_source import LandscapeView
from app.viewer.moments import Moment
from app.viewer.panel import FORCE_SCALE, Controls, Panel
from app.viewer.periodic import Periodic
from app.viewer.playback import Playback
from app.viewer.robot_scene import RobotScene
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
    def __init__(self, client: viser.ClientHandle, controls: Controls) -> None:
        self.client = client
        self.show_trail = True
        self.follow_camera = False
        self.slice_pin: float | None = None  # the slice's X from the panel; None: the body's
        self.landscape_view: LandscapeView | None = None
        self.compared: list[Track] = []
        self.moments: tuple[Moment, ...] = ()
        self._periodic = Periodic("trail", "slider", "plot", "slice", "marker")
        self._shown = -1  # sample index of the body's pose
        self._marker_shown = -1  # and of the slice's state marker
        self._ghosts_shown: list[int] = []
        self._trail_shown = -1
        self._plotted: tuple[object, ...] = ()  # what the plots hold: tracks, versions, moments
        self._cursor = -1.0  # time of the plots' cursor
        self._camera_at: np.ndarray | None = None  # body position the follow camera aims at
        self.ghosts: list[RobotScene] = []
        with client.atomic():
            self.robot = RobotScene(client.scene, scale_m_per_n=FORCE_SCALE)
            self.landscape = LandscapeLayer(client.scene)
            self.slice = SliceLayer(client.scene)
            self.panel = Panel(client.gui, controls)

    def invalidate(self) -> None:
        """Redraw everything at the next update (another run, a seek, a new force scale)."""
        self._shown = self._trail_shown = self._marker_shown = -1
        self._ghosts_shown = [-1] * len(self.compared)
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

    def set_compared(self, tracks: list[Track], gaps: list[float | None] | None = None) -> None:
        """Compared runs' tracks, drawn as ghosts on the same time axis (creating their robots
        the first time they are needed), each ghost's beams at its run's gap (m; None: the
        default)."""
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
                gap = gaps[i] if gaps and i < len(gaps) else None
                if gap is not None:
                    ghost.set_gap(gap)
        self.compared = tracks
        self.invalidate()

    def set_landscape_view(self, view: LandscapeView | None) -> None:
        with self.client.atomic():
            self.landscape_view = view
            if view is None:
                self.slice.clear()
                self.landscape.set_surfaces(())
            else:
                self.landscape.set_surfaces(view.surfaces)
        self._periodic.reset()

    def set_slice_pin(self, x: float | None) -> None:
        """The slice at ``x`` (m) from now on; None: at the body's X."""
        self.slice_pin = x
        self.slice.forget()
        self._periodic.reset()

    def set_camera(self, pose: CameraPose | None) -> None:
        """Move the camera to ``pose``; None follows the body from now on."""
        self.follow_camera = pose is None
        self._camera_at = None
        if pose is None:
            self._shown = -1  # aim at the body at the next update, even while paused
        else:
            self._aim(pose)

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
                if self.show_trail:
                    self.robot.set_trail(track.path(i, PATH_POINTS))
                executed = track.configuration_path(i, PATH_POINTS)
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
                self.panel.plots.set_tracks(tracks, self.moments)
                self._plotted = plotted
            self.panel.plots.set_time(t_s)
            self._cursor = t_s

    def _show_sample(self, sample: Sample) -> None:
        self.robot.update(sample)
        self.landscape.set_now((sample.position[0], sample.roll, sample.pitch))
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
            x = sample.position[0]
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
