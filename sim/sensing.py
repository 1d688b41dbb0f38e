"""What the robot senses (paper sections 2.1, 2.4): pose, beam angles and rates every control tick,
and the total contact force on the body sampled at ``rate_hz`` from the first contact on."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from sim.config import SensingConfig
from sim.world import PITCH, ROLL, X


class Observation(NamedTuple):
    """The state a strategy sees at one control tick (true values; sensing errors are applied by
    the model that consumes them, e.g. ``position_error="y_zero"``). A NamedTuple of floats:
    built 500 times per simulated second, it must be cheap; the lists are the strategy's own
    copies.

    In a field (``sim.field``) it is the current row's: X from that row's hinges, its two beams,
    its first contact and its force log; ``row`` is the row's index."""

    t: float  # s
    q: list[float]  # (5) X, Y, Z (m), roll, pitch (rad)
    qd: list[float]  # (5) their rates
    theta: list[float]  # (2) beam deflections, rad
    omega: list[float]  # (2) beam rates, rad/s
    first_contact_t: float | None
    sensor: ForceLog
    row: int = 0

    @property
    def x(self) -> float:
        """X of the body's geometric centre, m."""
        return self.q[X]

    @property
    def roll(self) -> float:
        """alpha, rad."""
        return self.q[ROLL]

    @property
    def pitch(self) -> float:
        """beta, rad (> 0 tips the nose down)."""
        return self.q[PITCH]

    @property
    def roll_rate(self) -> float:
        return self.qd[ROLL]

    @property
    def pitch_rate(self) -> float:
        return self.qd[PITCH]


@dataclass
class ForceLog:
    """Force samples at ``rate_hz`` since the first contact, with the pose and beam state at each.

    Samples are taken at the first control tick at or after each 1/rate_hz mark (a 2 ms tick does
    not divide 25 ms), so ``t`` records the actual sample times."""

    rate_hz: float
    t: list[float] = field(default_factory=list)
    force: list[np.ndarray] = field(default_factory=list)  # (3,) total contact force on the body
    pose: list[np.ndarray] = field(default_factory=list)  # (5,)
    theta: list[np.ndarray] = field(default_factory=list)  # (2,)
    omega: list[np.ndarray] = field(default_factory=list)  # (2,)
    next_t: float | None = None

    def due(self, t: float) -> bool:
        return self.next_t is not None and t >= self.next_t - 1e-9

    def start(self, t: float) -> None:
        if self.next_t is None:
            self.next_t = t

    def add(self, t: float, force, pose, theta, omega) -> None:
        self.t.append(t)
        self.force.append(np.array(force, dtype=float))
        self.pose.append(np.array(pose, dtype=float))
        self.theta.append(np.array(theta, dtype=float))
        self.omega.append(np.array(omega, dtype=float))
        assert self.next_t is not None
        self.next_t += 1.0 / self.rate_hz

    def window(self, t0: float, t1: float) -> dict[str, np.ndarray]:
        """Samples with t0 <= t < t1 as arrays: t (N,), force (N, 3), pose (N, 5), theta (N, 2),
        omega (N, 2)."""
        t = np.asarray(self.t)
        return self._arrays(np.flatnonzero((t >= t0 - 1e-9) & (t < t1 - 1e-9)))

    def head(self, n: int | None = None) -> dict[str, np.ndarray]:
        """The first ``n`` samples (all with None), as :meth:`window` gives them."""
        return self._arrays(np.arange(len(self.t) if n is None else min(n, len(self.t))))

    def _arrays(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        def stack(rows: list[np.ndarray], width: int) -> np.ndarray:
            return np.array([rows[i] for i in idx]).reshape(len(idx), width)

        return {
            "t": np.asarray(self.t)[idx] if len(idx) else np.zeros(0),
            "force": stack(self.force, 3),
            "pose": stack(self.pose, 5),
            "theta": stack(self.theta, 2),
            "omega": stack(self.omega, 2),
        }


def sensing_samples(sensing: SensingConfig) -> int:
    """Samples in a sensing time T_s at ``rate_hz``, both ends included: floor(T_s rate) + 1."""
    return int(math.floor(sensing.sensing_time_s * sensing.rate_hz + 1e-9)) + 1
