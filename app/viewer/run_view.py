"""What one tab draws of its run: the scene layers and the panel, updated from the playback.

The adapter at the edge of the viewer (docs/viewer.md): the scene handles and widgets are created
once, in ``__init__``; :meth:`RunView.update` only sets poses, paths, the slider and the plot
cursor from a track and a :class:`~app.viewer.playback.Playback`, each at its own rate, and sends
nothing that did not change.
"""

from __future__ import annotations

import viser

from app.viewer.landscape_layer import LandscapeLayer
from app.viewer.panel import FORCE_SCALE, Controls, Panel
from app.viewer.periodic import Periodic
from app.viewer.playback import Playback
from app.viewer.robot_scene import RobotScene
from app.viewer.track import Track

TRAIL_PERIOD_S = 0.2  # trail and executed path
SLIDER_PERIOD_S = 0.1
PLOT_PERIOD_S = 0.5
PATH_POINTS = 120  # trail and executed path, decimated: each redraw resends the polyline


class RunView:
    def __init__(self, client: viser.ClientHandle, controls: Controls) -> None:
        self.client = client
        self.show_trail = True
        self._periodic = Periodic("trail", "slider", "plot")
        self._shown = -1  # sample index of the body's pose
        self._trail_shown = -1
        self._plotted: tuple[Track | None, int] = (None, -1)  # track and version in the plots
        self._cursor = -1.0  # time of the plots' cursor
        with client.atomic():
            self.robot = RobotScene(client.scene, scale_m_per_n=FORCE_SCALE)
            self.landscape = LandscapeLayer(client.scene)
            self.panel = Panel(client.gui, controls)

    def invalidate(self) -> None:
        """Redraw everything at the next update (another run, a seek, a new force scale)."""
        self._shown = self._trail_shown = -1
        self._plotted = (None, -1)
        self._cursor = -1.0
        self._periodic.reset()

    def set_force_scale(self, scale_m_per_n: float) -> None:
        self.robot.scale_m_per_n = scale_m_per_n
        self._shown = -1

    def set_trail_layer(self, shown: bool) -> None:
        self.show_trail = shown
        if not shown:
            self.robot.trail.visible = False
        self._trail_shown = -1

    def update(self, track: Track | None, playback: Playback, now: float) -> None:
        """Show ``track`` (None: no samples yet) at ``playback``'s time; ``now`` is the wall
        clock (s, monotonic)."""
        self.panel.show_playback(playback)
        if track is None:
            return
        t_s = playback.t_s
        i = track.index_at(t_s)
        with self.client.atomic():
            if i != self._shown:
                sample = track.sample(i)
                if sample is not None:
                    self.robot.update(sample)
                    self.landscape.set_now((sample.position[0], sample.roll, sample.pitch))
                    self._shown = i
            if i != self._trail_shown and self._periodic.due("trail", now, TRAIL_PERIOD_S):
                if self.show_trail:
                    self.robot.set_trail(track.path(i, PATH_POINTS))
                self.landscape.set_executed(track.configuration_path(i, PATH_POINTS))
                self._trail_shown = i
        if self._periodic.due("slider", now, SLIDER_PERIOD_S):
            self.panel.show_time(t_s, track.duration_s)
        plotted = (track, track.version)
        if (plotted != self._plotted or t_s != self._cursor) and self._periodic.due(
            "plot", now, PLOT_PERIOD_S
        ):
            if plotted != self._plotted:
                self.panel.plots.set_track(track)
                self._plotted = plotted
            self.panel.plots.set_time(t_s)
            self._cursor = t_s
