"""One client's control panel: run picker, playback, layers, summary and plots.

The panel only builds widgets and forwards user actions to a :class:`Controls` implementation
(the client's session). Server-side assignments to a widget's value also fire viser's update
callbacks, with ``event.client`` None; those are ignored so the playback loop can move the time
slider without seeking.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import viser

from app.viewer.playback import Playback
from app.viewer.plots import PlotPanel

T = TypeVar("T")

SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
NO_RUNS = "(no runs yet)"
FORCE_SCALE = 0.05  # m/N: 1 N draws 5 cm


class Controls(Protocol):
    def open_run(self, run_id: str) -> None: ...
    def refresh_runs(self) -> None: ...
    def toggle_play(self) -> None: ...
    def seek(self, t_s: float) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def set_follow(self, follow: bool) -> None: ...
    def set_force_scale(self, scale_m_per_n: float) -> None: ...
    def set_layers(self, *, landscape: bool, fraction: float, trail: bool) -> None: ...


def set_value(handle: viser.GuiInputHandle[T], value: T) -> None:
    """``handle.value = value`` (sent to the tab only if it changed)."""
    # viser declares the value setter apart from its getter, which mypy reads as read-only.
    handle.value = value  # type: ignore[misc]


def _user(fn: Callable[[Any], None]) -> Callable[[viser.GuiEvent], None]:
    """An update callback that only reacts to the user (not to server-side assignments)."""

    def callback(event: viser.GuiEvent) -> None:
        if event.client is not None:
            fn(event.target.value)

    return callback


def run_label(row: dict[str, Any]) -> str:
    created = str(row.get("created_at") or "")[:19].replace("T", " ")
    return f"{row.get('id')} · {row.get('strategy', '?')} · {row.get('status', '?')} · {created}"


class Panel:
    def __init__(self, gui: viser.GuiApi, controls: Controls) -> None:
        self._controls = controls
        self._run_ids: dict[str, str] = {}
        gui.configure_theme(control_width="large")
        with gui.add_folder("Run"):
            self.picker = gui.add_dropdown("Latest runs", options=(NO_RUNS,), initial_value=NO_RUNS)
            self.run_id = gui.add_text("Run id", initial_value="")
            self.open_button = gui.add_button("Open run id")
            self.refresh_button = gui.add_button("Refresh list")
            self.status = gui.add_markdown("No run open.")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            self.speed = gui.add_button_group("Speed", options=SPEEDS)
            self.speed_value = gui.add_markdown("Speed: **1x**")
            self.follow = gui.add_checkbox("Follow latest", initial_value=True)
            self._follow_shown = self.follow.value
        with gui.add_folder("Layers"):
            self.force_scale = gui.add_slider(
                "Force scale (m/N)", min=0.005, max=0.5, step=0.005, initial_value=FORCE_SCALE
            )
            self.force_legend = gui.add_markdown(_force_legend(FORCE_SCALE))
            self.trail = gui.add_checkbox("Body trail", initial_value=True)
            self.landscape = gui.add_checkbox("PE landscape", initial_value=True)
            self.fraction = gui.add_slider(
                "Landscape: lowest % of states", min=1, max=50, step=1, initial_value=10
            )
            self.landscape_note = gui.add_markdown("")
        with gui.add_folder("Summary"):
            self.summary = gui.add_markdown("")
        with gui.add_folder("Plots"):
            self.plots = PlotPanel(gui)
        self._wire()

    def _wire(self) -> None:
        c = self._controls

        def picked(label: str) -> None:
            if label in self._run_ids:
                c.open_run(self._run_ids[label])

        def open_typed(_: viser.GuiEvent) -> None:
            if self.run_id.value.strip():
                c.open_run(self.run_id.value.strip())

        def speed(label: str) -> None:
            self.speed_value.content = f"Speed: **{label}**"
            c.set_speed(float(label.rstrip("x")))

        def scale(value: float) -> None:
            self.force_legend.content = _force_legend(value)
            c.set_force_scale(value)

        def layers(_: Any) -> None:
            c.set_layers(
                landscape=self.landscape.value,
                fraction=self.fraction.value / 100.0,
                trail=self.trail.value,
            )

        self.picker.on_update(_user(picked))
        self.open_button.on_click(open_typed)
        self.refresh_button.on_click(lambda _: c.refresh_runs())
        self.play.on_click(lambda _: c.toggle_play())
        self.time.on_update(_user(c.seek))
        self.speed.on_click(_user(speed))
        self.follow.on_update(_user(c.set_follow))
        self.force_scale.on_update(_user(scale))
        for handle in (self.trail, self.landscape, self.fraction):
            handle.on_update(_user(layers))

    def set_runs(self, rows: list[dict[str, Any]], current: str | None) -> None:
        """Fill the picker with ``rows`` (newest first), selecting ``current`` if listed."""
        labels = {run_label(r): str(r.get("id")) for r in rows}
        if labels == self._run_ids:
            return
        self._run_ids = labels
        options = tuple(labels) or (NO_RUNS,)
        self.picker.options = options
        chosen = next((lab for lab, rid in labels.items() if rid == current), None)
        if chosen is not None:
            set_value(self.picker, chosen)

    def set_run_id(self, run_id: str) -> None:
        set_value(self.run_id, run_id)

    def show_playback(self, playback: Playback) -> None:
        """The play button (Pause while the clock runs) and the follow box, as ``playback`` has
        them; each widget is sent only when it changes (each assignment is a message)."""
        label = "Pause" if playback.running else "Play"
        if self.play.label != label:
            self.play.label = label
            self.play.icon = viser.Icon.PLAYER_PAUSE if playback.running else viser.Icon.PLAYER_PLAY
        # Compared with what was last sent, not with the box: a click moves the box before its
        # callback reaches the playback, and sending the old state back would undo the click.
        if playback.follow != self._follow_shown:
            self._follow_shown = playback.follow
            set_value(self.follow, playback.follow)

    def show_time(self, t_s: float, duration_s: float) -> None:
        """The time slider at ``t_s`` over a run of ``duration_s``."""
        top = round(max(duration_s, 0.01), 2)
        if self.time.max != top:
            self.time.max = top
        set_value(self.time, round(t_s, 2))


def _force_legend(scale_m_per_n: float) -> str:
    return f"Arrows: 1 N = **{scale_m_per_n * 100:.3g} cm** (force of each beam on the body)"
