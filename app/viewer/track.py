"""A run's time series as numpy arrays: built from a stored result or grown from live frames.

Names and units are the result's (``sim.result.SERIES_SCALARS`` / ``SERIES_VECTORS``, and a
field's later beams ``theta3_rad``, ``contact3_point_m`` ... from ``sim.result.beam_series``);
JSON null (a beam not in contact) becomes NaN. A track holds every beam of its run: 2 for the
paper's row, 2 per row for a field (beam 2r+1 is row r's left, 2r+2 its right). A live track grows by appending frames from the run loop's
``RunHooks.frame`` (one dict of scalars and 3-lists per recorded sample); readers take consistent
snapshots under a lock, so the producer thread and the viewer's playback thread never race.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.result import beam_series, n_beams_of

# The series the viewer draws: a subset of the result's, not all of them (a live track
# grows every column per frame). A missing one reads as NaN.
SCALARS = (
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "roll_rad",
    "pitch_rad",
    "theta1_rad",
    "theta2_rad",
    "contact_force_n",
    "energy_mj",
)
VECTORS = ("contact1_point_m", "contact1_force_n", "contact2_point_m", "contact2_force_n")


@dataclass(frozen=True)
class Sample:
    """The robot's state at one recorded instant (SI units, world frame)."""

    index: int
    t_s: float
    position: tuple[float, float, float]  # body geometric centre
    roll: float
    pitch: float
    theta: tuple[float, ...]  # per beam: beam 1 (left), beam 2 (right), then the later rows'
    contact_points: np.ndarray  # (n_beams, 3), NaN rows where a beam is not in contact
    contact_forces: np.ndarray  # (n_beams, 3), force of each beam on the body


def _as_float(value: Any) -> float:
    return float("nan") if value is None else float(value)


def _as_vec(value: Any) -> list[float]:
    if value is None:
        return [float("nan")] * 3
    return [_as_float(v) for v in value]


def track_names(n_beams: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The scalar and vector series a track of ``n_beams`` beams keeps."""
    scalars, vectors = beam_series(n_beams)
    return SCALARS + tuple(n for n in scalars if n.startswith("theta")), VECTORS + vectors


class Track:
    """Growable columns of samples of a run with ``n_beams`` beams. ``n`` is the number of
    valid rows."""

    def __init__(self, capacity: int = 1024, *, n_beams: int = 2) -> None:
        if n_beams < 2 or n_beams % 2:
            raise ValueError(f"n_beams must be an even number >= 2, got {n_beams!r}")
        self.n_beams = n_beams
        self._scalars, self._vectors = track_names(n_beams)
        self._lock = threading.Lock()
        self._n = 0
        self._cols: dict[str, np.ndarray] = {}
        self._alloc(max(capacity, 16))
        self.version = 0  # bumps on every append; cheap change detection for readers

    def _alloc(self, capacity: int) -> None:
        cols: dict[str, np.ndarray] = {}
        for name in self._scalars:
            cols[name] = np.full(capacity, np.nan)
        for name in self._vectors:
            cols[name] = np.full((capacity, 3), np.nan)
        for name, old in self._cols.items():
            cols[name][: self._n] = old[: self._n]
        self._cols = cols

    @classmethod
    def from_series(cls, series: dict[str, list[Any]]) -> Track:
        """A complete track from a result's ``series`` (lists, nulls allowed), with as many
        beams as the series describe."""
        n = len(series.get("t_s", []))
        track = cls(capacity=n, n_beams=n_beams_of(series))
        for name in track._scalars:
            if name in series:
                track._cols[name][:n] = np.array(series[name], dtype=float)
        for name in track._vectors:
            if name in series and n:
                track._cols[name][:n] = np.array(
                    [_as_vec(v) for v in series[name]], dtype=float
                ).reshape(n, 3)
        track._n = n
        track.version = 1
        return track

    def append(self, frame: dict[str, Any]) -> None:
        """Add one live frame (a dict of scalars and 3-lists keyed by series name)."""
        with self._lock:
            if self._n == len(self._cols["t_s"]):
                self._alloc(2 * self._n)
            i = self._n
            for name in self._scalars:
                self._cols[name][i] = _as_float(frame.get(name))
            for name in self._vectors:
                self._cols[name][i] = _as_vec(frame.get(name))
            self._n += 1
            self.version += 1

    @property
    def n(self) -> int:
        return self._n

    @property
    def duration_s(self) -> float:
        with self._lock:
            if self._n == 0:
                return 0.0
            return float(self._cols["t_s"][self._n - 1])

    def columns(self, names: tuple[str, ...]) -> dict[str, np.ndarray]:
        """Copies of the valid rows of the named columns (a consistent snapshot)."""
        with self._lock:
            return {name: self._cols[name][: self._n].copy() for name in names}

    def index_at(self, t_s: float) -> int:
        """Index of the last sample at or before ``t_s`` (0 if before the first)."""
        with self._lock:
            if self._n == 0:
                return 0
            i = int(np.searchsorted(self._cols["t_s"][: self._n], t_s, side="right")) - 1
            return min(max(i, 0), self._n - 1)

    def sample(self, index: int) -> Sample | None:
        with self._lock:
            if self._n == 0:
                return None
            i = min(max(index, 0), self._n - 1)
            c = self._cols
            beams = range(1, self.n_beams + 1)
            return Sample(
                index=i,
                t_s=float(c["t_s"][i]),
                position=(float(c["x_m"][i]), float(c["y_m"][i]), float(c["z_m"][i])),
                roll=float(c["roll_rad"][i]),
                pitch=float(c["pitch_rad"][i]),
                theta=tuple(float(c[f"theta{b}_rad"][i]) for b in beams),
                contact_points=np.stack([c[f"contact{b}_point_m"][i] for b in beams]),
                contact_forces=np.stack([c[f"contact{b}_force_n"][i] for b in beams]),
            )

    def path(self, end_index: int, max_points: int) -> np.ndarray:
        """Body centre positions (M, 3) from the start to ``end_index``, at most ``max_points``."""
        return self._rows(("x_m", "y_m", "z_m"), end_index, max_points)

    def configuration_path(self, end_index: int, max_points: int) -> np.ndarray:
        """(X, roll, pitch) rows (M, 3) from the start to ``end_index``, at most ``max_points``."""
        return self._rows(("x_m", "roll_rad", "pitch_rad"), end_index, max_points)

    def _rows(self, names: tuple[str, str, str], end_index: int, max_points: int) -> np.ndarray:
        """The named scalar columns side by side (M, 3), decimated from the start to
        ``end_index``."""
        with self._lock:
            end = min(end_index + 1, self._n)
            if end <= 0:
                return np.zeros((0, 3))
            idx = decimate(end, max_points)
            return np.stack([self._cols[name][idx] for name in names], axis=1)


def decimate(n: int, max_points: int) -> np.ndarray:
    """Up to ``max_points`` indices spread over range(n), always keeping the last one."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))
