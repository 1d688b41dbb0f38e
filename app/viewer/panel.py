"""One client's control panel: run picker and comparison, playback, camera, slice, layers,
summary and plots.

The panel only builds widgets and forwards user actions to a :class:`Controls` implementation
(the client's session). Server-side assignments to a widget's value also fire viser's update
callbacks, with ``event.client`` None; those are ignored so the playback loop can move the time
slider without seeking.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import viser

from app.viewer.moments import Moment
from app.viewer.playback import Playback
from app.viewer.plots import PlotPanel

T = TypeVar("T")

SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
NO_RUNS = "(no runs yet)"
FORCE_SCALE = 0.05  # m/N: 1 N draws 5 cm
CAMERAS = ("Overview", "Follow", "Side", "Top", "Landscape", "Slice", "Field")
STYLES = ("isosurfaces", "points", "both")
SLICE_X_RANGE = (-0.12, 0.12)  # m: the planner's grid


class Controls(Protocol):
    def open_run(self, run_id: str) -> None: ...
    def refresh_runs(self) -> None: ...
    def toggle_play(self) -> None: ...
    def seek(self, t_s: float) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def set_follow(self, follow: bool) -> None: ...
    def set_force_scale(self, scale_m_per_n: float) -> None: ...
    def set_layers(self, *, landscape: bool, fraction: float, trail: bool) -> None: ...
    def compare(self, run_ids: list[str]) -> None: ...
    def set_camera(self, preset: str) -> None: ...
    def set_slice_x(self, x: float | None) -> None: ...
    def set_landscape_style(self, style: str) -> None: ...


def set_value(handle: viser.GuiInputHandle[T], value: T) -> None:
    """``handle.value = value`` (sent to the tab only if it changed)."""
    # viser declares the value setter apart from its getter, which mypy reads as read-only.
    handle.value = value  # type: ignore[misc]


def set_slider_marks(handle: viser.GuiSliderHandle[float], marks: tuple[float, ...]) -> None:
    """Marks under a slider after it was made. viser (1.1.1) takes ``marks`` only in
    ``add_slider``; the prop behind it, ``_marks``, is assignable like the public ones."""
    from viser._messages import GuiSliderMark  # internal: the mark type add_slider builds

    handle._marks = tuple(GuiSliderMark(value=float(v), label=None) for v in marks) or None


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
            self.compare_ids = gui.add_text("Compare with (run ids)", initial_value="")
            self.compare_button = gui.add_button("Compare")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            self.moments = gui.add_markdown("")
            self.speed = gui.add_button_group("Speed", options=SPEEDS)
            self.speed_value = gui.add_markdown("Speed: **1x**")
            self.follow = gui.add_checkbox("Follow latest", initial_value=True)
            self._follow_shown = self.follow.value
        with gui.add_folder("View"):
            self.camera = gui.add_button_group("Camera", options=CAMERAS)
        with gui.add_folder("Landscape slice"):
            self.slice_follow = gui.add_checkbox("Slice at the body's X", initial_value=True)
            self.slice_x = gui.add_slider(
                "Slice X (m)",
                min=SLICE_X_RANGE[0],
                max=SLICE_X_RANGE[1],
                step=0.002,
                initial_value=SLICE_X_RANGE[0],
            )
            self.slice_note = gui.add_markdown(
                "Roll left to right, pitch bottom to top; green: plan, red: executed path. "
                "Moving the slider pins the slice at its X (the slice's title names the X "
                "shown); the box returns it to the body's."
            )
        with gui.add_folder("Layers"):
            self.force_scale = gui.add_slider(
                "Force scale (m/N)", min=0.005, max=0.5, step=0.005, initial_value=FORCE_SCALE
            )
            self.force_legend = gui.add_markdown(_force_legend(FORCE_SCALE))
            self.trail = gui.add_checkbox("Body trail", initial_value=True)
            self.landscape = gui.add_checkbox("PE landscape", initial_value=True)
            self.style = gui.add_dropdown("Landscape 3D", options=STYLES, initial_value=STYLES[0])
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

        def compare(_: viser.GuiEvent) -> None:
            others = [r for r in self.compare_ids.value.replace(",", " ").split() if r]
            current = self.run_id.value.strip()
            if current and others:
                c.compare([current, *others])

        def slice_follow(follow: bool) -> None:
            c.set_slice_x(None if follow else self.slice_x.value)

        def slice_x(x: float) -> None:
            set_value(self.slice_follow, False)
            c.set_slice_x(x)

        self.compare_button.on_click(compare)
        self.camera.on_click(_user(c.set_camera))
        self.slice_follow.on_update(_user(slice_follow))
        self.slice_x.on_update(_user(slice_x))
        self.style.on_update(_user(c.set_landscape_style))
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

    def set_compared(self, run_ids: list[str]) -> None:
        set_value(self.compare_ids, " ".join(run_ids))

    def set_moments(self, moments: tuple[Moment, ...]) -> None:
        """The run's moments as marks on the time slider (unlabelled: they can lie a tenth of a
        second apart) and named with their times on a line under it."""
        set_slider_marks(self.time, tuple(m.t_s for m in moments))
        self.moments.content = " · ".join(f"{m.label} **{m.t_s:.2f} s**" for m in moments)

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
