"""One tab's playback clock: the time shown, play/pause, speed, seek and follow-latest.

Pure state (no viser, no threads): the tab's session changes it from GUI callbacks and advances
it from the viewer's tick, both under the session's lock, and the tab's view draws what it says
(docs/viewer.md). Times are simulated seconds of the run.

A stored run plays from its start when opened and stops at its end. A live run (frames still
arriving) follows its latest frame until the user pauses or seeks; it then plays like a stored
run but waits at the newest frame instead of stopping.
"""

from __future__ import annotations

from dataclasses import dataclass

END_TOLERANCE_S = 1e-9  # "at the end" for a clock that stopped exactly on the last sample


@dataclass
class Playback:
    t_s: float = 0.0
    playing: bool = False
    speed: float = 1.0  # simulated seconds per wall second
    follow: bool = True  # a live run: show its latest frame
    live: bool = False

    @property
    def running(self) -> bool:
        """Whether the clock moves on its own (the play button then offers Pause): playing, or
        following a live run's latest frame."""
        return self.playing or (self.live and self.follow)

    def open_stored(self) -> None:
        """A stored run, played from its start."""
        self.live = False
        self.t_s = 0.0
        self.playing = True

    def open_live(self) -> None:
        """A live run (or one waiting for its first frame), following its latest frame."""
        self.live = True
        self.follow = True
        self.playing = False
        self.t_s = 0.0

    def stored_at_last(self, duration_s: float) -> None:
        """The live run's result arrived: it becomes a stored run, at the time shown, playing
        only if the user had it playing."""
        self.live = False
        self.t_s = min(self.t_s, duration_s)

    def toggle(self, duration_s: float) -> None:
        """The play button: pause a followed live run; else play (from the start when at the
        end) or pause."""
        if self.live and self.follow:
            self.follow = False
            self.playing = False
            return
        if not self.playing and self.t_s >= duration_s - END_TOLERANCE_S:
            self.t_s = 0.0
        self.playing = not self.playing

    def seek(self, t_s: float) -> None:
        """Show ``t_s`` (clamped at the next advance); stops following a live run."""
        self.t_s = max(0.0, float(t_s))
        self.follow = False

    def advance(self, dt_s: float, duration_s: float) -> float:
        """Move on by ``dt_s`` wall seconds over a run of ``duration_s`` (a live run's grows);
        returns the new time, in [0, duration_s]."""
        if self.live and self.follow:
            self.t_s = duration_s
        elif self.playing:
            self.t_s += dt_s * self.speed
            if self.t_s >= duration_s and not self.live:
                self.playing = False
        self.t_s = min(max(self.t_s, 0.0), duration_s)
        return self.t_s
