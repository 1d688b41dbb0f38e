"""The search space of the trajectory optimiser (docs/optimal.md): families of controllers, each a
:class:`~sim.strategies.base.Strategy` decoded from a parameter vector in [-1, 1]^dim.

Every family drives X with the run loop's own velocity servo along a reference speed v_ref(t)
(PCHIP through ``n_speed`` knots at uniform times over the profile's duration T, from the speed
the body has at its start), its acceleration M dv_ref/dt fed forward. Past ``x_release`` the
family lets go (no force, no torque: the body coasts over the frictionless ground, the roll falls
back for free) until the run ends.

- ``push``: attitude passive (zero torque): the body pushes the beams over.
- ``roll``: roll and pitch follow references given as functions of the X reference s(t) (PCHIP
  through knots at fixed X, from the attitude the body has); parametrising the attitude by X
  keeps it in step with the body's position whatever the speed profile does (in time, a change
  of speed would shift the roll against the gap). Tracking is eq 7's structure: gravity
  balanced, the reference's rate and acceleration fed forward, a PD of gain ``ROLL_KP`` with
  critical damping.
- ``lean``: for ``lean_s`` the attitude is left to the beams but for a small ``seed_torque`` on
  roll (pressed symmetrically, the body would not roll): pushing on, the pressed beams screw the
  body into the gap; then as ``roll``, from the roll reached, its knots taken on the side the
  body leans to.

A family starts at t0: 0 (the free problem, from rest) or the force-feedback protocol's control
start, first contact + Delta_t (the after-sensing problem); before t0 it pushes as the protocol
does. All references are precomputed on the control ticks, so a candidate costs the loop little
beyond the physics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from planner.params import FORWARD_SPEED, BodyParams
from planner.plan import path_mode
from sim.protocol import CONTROL_DT, START_X, TRAVERSED_X
from sim.sensing import Observation
from sim.strategies.attitude import AttitudeControl
from sim.strategies.base import (
    PUSH,
    Command,
    Strategy,
    StrategyReport,
)
from sim.world import PITCH, ROLL, X

Family = Literal["push", "roll", "lean"]
Problem = Literal["free", "after_sensing"]
FAMILIES: tuple[Family, ...] = ("push", "roll", "lean")

ROLL_KP = 1.0  # N m/rad, the families' attitude PD gain (critically damped)
MAX_SPEED = 0.15  # m/s, the largest reference speed a knot may take
DURATION = (1.0, 16.0)  # s, bounds of a profile's duration T
RELEASE_X = (0.0, 0.14)  # m, bounds of where a family lets go
MAX_ROLL = math.radians(60.0)  # rad, bounds of the roll knots (either way)
MAX_PITCH = math.radians(30.0)  # rad, bounds of the pitch knots (either way)
MAX_LEAN_S = 2.0  # s, the longest lean
MAX_SEED_TORQUE = 0.02  # N m, bounds of the lean's seed torque (either way)


Clock = Literal["x", "time"]
ROLL_KNOTS_X = (-0.10, -0.06, -0.04, -0.02, 0.0, 0.03, 0.06)  # m, where the roll knots sit
PITCH_KNOTS_X = (-0.06, 0.0, 0.06)  # m, where the pitch knots sit
ROLL_KNOTS_T = (0.04, 0.08, 0.15, 0.25, 0.4, 0.6, 0.8)  # fractions of T, on the time clock
PITCH_KNOTS_T = (0.1, 0.4, 0.8)
KNOTS: dict[Clock, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "x": (ROLL_KNOTS_X, PITCH_KNOTS_X),
    "time": (ROLL_KNOTS_T, PITCH_KNOTS_T),
}


@dataclass(frozen=True)
class FamilySpec:
    """The shape of a family's parameter vector: speed knots, and where the roll and pitch knots
    sit on the attitude's ``clock``: the X reference (m; denser where the body enters the gap,
    whose clearance roll rises steeply), or time (fractions of T), which a start pressed into
    the beams needs (it may roll in place, X standing still)."""

    family: Family
    clock: Clock = "x"
    n_speed: int = 4

    @property
    def roll_at(self) -> tuple[float, ...]:
        return KNOTS[self.clock][0]

    @property
    def pitch_at(self) -> tuple[float, ...]:
        return KNOTS[self.clock][1]

    @property
    def n_roll(self) -> int:
        return len(self.roll_at)

    @property
    def n_pitch(self) -> int:
        return len(self.pitch_at)

    @property
    def attitude(self) -> bool:
        """Whether the family tracks an attitude reference (roll and lean)."""
        return self.family != "push"

    @property
    def dim(self) -> int:
        attitude = self.n_roll + self.n_pitch if self.attitude else 0
        lean = 2 if self.family == "lean" else 0
        return 2 + self.n_speed + lean + attitude  # T, x_release, speeds, lean, attitude

    def decode(self, theta: np.ndarray) -> Profile:
        """theta (dim,) in [-1, 1] -> the profile it stands for (clipped into the bounds)."""
        theta = np.clip(np.asarray(theta, dtype=float), -1.0, 1.0)
        if theta.shape != (self.dim,):
            raise ValueError(f"theta must have shape ({self.dim},), got {theta.shape!r}")
        unit = (theta + 1.0) / 2.0
        duration = DURATION[0] + unit[0] * (DURATION[1] - DURATION[0])
        release = RELEASE_X[0] + unit[1] * (RELEASE_X[1] - RELEASE_X[0])
        i = 2 + self.n_speed
        speeds = MAX_SPEED * unit[2:i]
        lean_s = seed = 0.0
        if self.family == "lean":
            lean_s, seed = MAX_LEAN_S * unit[i], MAX_SEED_TORQUE * theta[i + 1]
            i += 2
        roll = pitch = np.zeros(0)
        if self.attitude:
            roll = MAX_ROLL * theta[i : i + self.n_roll]
            pitch = MAX_PITCH * theta[i + self.n_roll : i + self.n_roll + self.n_pitch]
        return Profile(
            self.family,
            duration,
            release,
            speeds,
            roll,
            pitch,
            self.clock,
            lean_s=float(lean_s),
            seed_torque=float(seed),
        )

    def encode(self, profile: Profile) -> np.ndarray:
        """The inverse of :meth:`decode` (values outside the bounds are clipped)."""
        unit = [
            (profile.duration - DURATION[0]) / (DURATION[1] - DURATION[0]),
            (profile.release_x - RELEASE_X[0]) / (RELEASE_X[1] - RELEASE_X[0]),
            *(np.asarray(profile.speeds) / MAX_SPEED),
        ]
        theta = 2.0 * np.asarray(unit) - 1.0
        if self.family == "lean":
            lean = [2.0 * profile.lean_s / MAX_LEAN_S - 1.0, profile.seed_torque / MAX_SEED_TORQUE]
            theta = np.concatenate([theta, lean])
        if self.attitude:
            roll = np.asarray(profile.roll) / MAX_ROLL
            pitch = np.asarray(profile.pitch) / MAX_PITCH
            theta = np.concatenate([theta, roll, pitch])
        return np.clip(theta, -1.0, 1.0)


@dataclass(frozen=True)
class Profile:
    """A decoded candidate: ``duration`` T s, ``release_x`` m, ``speeds`` (n_speed,) m/s at
    :func:`speed_knot_fractions` of T after the start, ``roll`` and ``pitch`` (rad) at the
    knots of ``clock`` (:class:`FamilySpec`; knots behind the start are not used)."""

    family: Family
    duration: float
    release_x: float
    speeds: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    clock: Clock = "x"
    lean_s: float = 0.0  # s, the lean family's lean
    seed_torque: float = 0.0  # N m, on roll while leaning

    def to_dict(self) -> dict[str, object]:
        return {
            "family": self.family,
            "clock": self.clock,
            "lean_s": self.lean_s,
            "seed_torque_nm": self.seed_torque,
            "duration_s": self.duration,
            "release_x_m": self.release_x,
            "speeds_m_s": [float(v) for v in self.speeds],
            "roll_deg": [math.degrees(a) for a in self.roll],
            "pitch_deg": [math.degrees(b) for b in self.pitch],
        }


def speed_knot_fractions(n: int) -> np.ndarray:
    """Where the speed knots sit, as fractions of the duration: the first soon after the start
    (a start from rest, or a slow-down after sensing, is quick), the others spread to the end."""
    if n == 1:
        return np.ones(1)
    return np.concatenate([[0.05], np.linspace(0.05, 1.0, n)[1:]])


def _pchip(knots_x: np.ndarray, knots_y: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """Monotone cubic through the knots (no overshoot between them) and its first two
    derivatives at x, held flat outside the knots."""
    from scipy.interpolate import PchipInterpolator  # here: the module costs a process's start

    f = PchipInterpolator(knots_x, knots_y, extrapolate=False)
    xc = np.clip(x, knots_x[0], knots_x[-1])
    inside = (x >= knots_x[0]) & (x <= knots_x[-1])
    return (
        f(xc),
        np.where(inside, f.derivative(1)(xc), 0.0),
        np.where(inside, f.derivative(2)(xc), 0.0),
    )


@dataclass
class ProfileController(Strategy):
    """A family's controller for one :class:`Profile` (module docstring)."""

    profile: Profile
    body: BodyParams
    after_sensing: bool
    delay_s: float  # the protocol's sensorimotor delay, for the after-sensing start
    horizon_s: float  # the run's time limit: references are precomputed up to it
    name: str = "optimal"
    control_start_t: float | None = None
    peak_roll: float = 0.0  # rad, the largest |roll| seen from the start on
    _j0: int = 0
    _last: int = 0
    _lean_ticks: int = 0
    _x: dict[str, np.ndarray] = field(default_factory=dict)
    _ref: dict[str, list[float]] = field(default_factory=dict)
    # per control tick from _j0 on: (v, force), and once the attitude is prepared (v, force,
    # roll, pitch, their rates and accelerations), so that a tick reads one tuple
    _rows: list[tuple[float, ...]] = field(default_factory=list)
    _attitude: bool = False
    _gains: AttitudeControl = field(init=False)

    def __post_init__(self) -> None:
        self._gains = AttitudeControl.of(self.body, ROLL_KP)

    def _prepare(self, obs: Observation) -> None:
        """Precompute the X references on the control ticks from this start on."""
        p = self.profile
        n = max(2, math.ceil((self.horizon_s - obs.t) / CONTROL_DT) + 2)
        tau = CONTROL_DT * np.arange(n)
        v0 = max(obs.qd[0], 0.0)
        t_knots = np.concatenate([[0.0], p.duration * speed_knot_fractions(len(p.speeds))])
        v, a, _ = _pchip(t_knots, np.concatenate([[v0], p.speeds]), tau)
        # X reference: the integral of v_ref over each tick (trapezoid), from the body's X
        s = obs.x + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * CONTROL_DT)])
        self._x = {"v": v, "a": a, "s": s}
        self._ref = {"v": v.tolist(), "force": (self.body.mass * a).tolist()}
        self._rows = list(zip(self._ref["v"], self._ref["force"], strict=True))
        self._j0 = round(obs.t / CONTROL_DT)
        self._last = n - 1
        self._lean_ticks = round(p.lean_s / CONTROL_DT) if p.family == "lean" else 0

    def _prepare_attitude(self, obs: Observation, j: int) -> None:
        """Precompute the attitude references from tick ``j`` on, from the attitude the body has
        (for ``lean``, on the side it leans to)."""
        p = self.profile
        v, a, s = (self._x[k][j:] for k in ("v", "a", "s"))
        sign = 1.0
        if p.family == "lean":
            side = obs.roll if abs(obs.roll) > 1e-6 else p.seed_torque
            sign = 1.0 if side >= 0 else -1.0
        pad = np.zeros(j)
        spec = FamilySpec(p.family, p.clock)
        if p.clock == "x":
            clock, rate, at0 = s, v, obs.x
            scale = 1.0
        else:
            clock, rate, at0 = CONTROL_DT * (j + np.arange(len(v))), np.ones(len(v)), j * CONTROL_DT
            scale = p.duration
        for name, at, knots, now in (
            (
                "roll",
                spec.roll_at,
                sign * np.abs(p.roll) if p.family == "lean" else p.roll,
                obs.roll,
            ),
            ("pitch", spec.pitch_at, p.pitch, obs.pitch),
        ):
            xs = scale * np.asarray(at)
            ahead = xs > at0 + 1e-3
            xk = np.concatenate([[at0], xs[ahead]])
            yk = np.concatenate([[now], np.asarray(knots)[ahead]])
            if len(xk) < 2:  # every knot behind: hold the attitude the body has
                xk, yk = np.array([at0, at0 + 1.0]), np.array([now, now])
            q, dq, ddq = _pchip(xk, yk, clock)
            accel = ddq * rate * rate + (dq * a if p.clock == "x" else 0.0)
            self._ref[name] = np.concatenate([pad, q]).tolist()
            self._ref[name + "_rate"] = np.concatenate([pad, dq * rate]).tolist()
            self._ref[name + "_accel"] = np.concatenate([pad, accel]).tolist()
        names = ("v", "force", "roll", "pitch", "roll_rate", "pitch_rate")
        self._rows = list(
            zip(*(self._ref[k] for k in (*names, "roll_accel", "pitch_accel")), strict=True)
        )
        self._attitude = True

    def control(self, obs: Observation) -> Command:
        if self.after_sensing:
            t_c = obs.first_contact_t
            if t_c is None or obs.t < t_c + self.delay_s - 1e-9:
                return PUSH
        if not self._ref:
            self._prepare(obs)
            if self.after_sensing:
                self.control_start_t = obs.t
        q = obs.q
        roll = q[ROLL]
        peak = abs(roll)
        if peak > self.peak_roll:
            self.peak_roll = peak
        profile = self.profile
        if q[X] > profile.release_x:
            return Command(None, 0.0)
        j = min(round(obs.t / CONTROL_DT) - self._j0, self._last)
        if not self._attitude:
            v, force = self._rows[j][:2]
            if profile.family == "push":
                return Command(v, force)
            if j < self._lean_ticks:
                return Command(v, force, profile.seed_torque)
            self._prepare_attitude(obs, j)
        v, force, to_roll, to_pitch, rate_roll, rate_pitch, acc_roll, acc_pitch = self._rows[j]
        qd = obs.qd
        roll_torque, pitch_torque = self._gains.balanced(
            roll,
            q[PITCH],
            qd[ROLL],
            qd[PITCH],
            to_roll,
            to_pitch,
            rate_roll,
            rate_pitch,
            acc_roll,
            acc_pitch,
        )
        return Command(v, force, roll_torque, pitch_torque)

    def control_start(self) -> float | None:
        return self.control_start_t

    def report(self) -> StrategyReport:
        mode = path_mode(np.array([self.peak_roll]))
        return StrategyReport(mode=mode, extras={"profile": self.profile.to_dict()})


def profile_from_motion(
    spec: FamilySpec, series: Mapping[str, np.ndarray], *, t0: float
) -> Profile:
    """The family's profile nearest a recorded motion (a run's ``series`` from ``t0`` on):
    speeds sampled at the knot times, attitude at the knot positions, the duration until X
    reaches the traverse line, the release where the attitude is back to level past the beams.
    A warm start for the search, not an exact copy (the strategies themselves are the exact
    incumbents)."""
    t, x, vx = series["t_s"], series["x_m"], series["vx_m_s"]
    roll, pitch = series["roll_rad"], series["pitch_rad"]
    after = t >= t0 - 1e-9
    t, x, vx, roll, pitch = t[after] - t0, x[after], vx[after], roll[after], pitch[after]
    crossed = np.flatnonzero(x >= TRAVERSED_X)
    duration = float(t[crossed[0]]) if len(crossed) else float(t[-1])
    duration = min(max(duration, DURATION[0]), DURATION[1])
    t_knots = duration * speed_knot_fractions(spec.n_speed)
    speeds = np.clip(np.interp(t_knots, t, vx), 0.0, MAX_SPEED)
    level = (x > 0.0) & (np.abs(roll) < math.radians(1.0)) & (np.abs(pitch) < math.radians(1.0))
    release = float(x[np.flatnonzero(level)[0]]) if level.any() else RELEASE_X[1]
    release = min(max(release, max(float(x[0]) + 0.01, RELEASE_X[0])), RELEASE_X[1])
    roll_k = pitch_k = np.zeros(0)
    if spec.attitude:
        if spec.clock == "x":
            order = np.argsort(x, kind="stable")
            at, values = x[order], (roll[order], pitch[order])
            where = (np.asarray(spec.roll_at), np.asarray(spec.pitch_at))
        else:
            at, values = t, (roll, pitch)
            where = (duration * np.asarray(spec.roll_at), duration * np.asarray(spec.pitch_at))
        roll_k = np.clip(np.interp(where[0], at, values[0]), -MAX_ROLL, MAX_ROLL)
        pitch_k = np.clip(np.interp(where[1], at, values[1]), -MAX_PITCH, MAX_PITCH)
    lean_s, seed = (0.5, -0.005) if spec.family == "lean" else (0.0, 0.0)
    return Profile(
        spec.family,
        duration,
        release,
        speeds,
        roll_k,
        pitch_k,
        spec.clock,
        lean_s=lean_s,
        seed_torque=seed,
    )


def default_profile(spec: FamilySpec, *, speed: float = FORWARD_SPEED / 2) -> Profile:
    """A neutral start: a steady ``speed``, the attitude level; a push lets go only once the
    body is clear of beams it may still be pressing down."""
    duration = min(max((TRAVERSED_X - START_X) / speed, DURATION[0]), DURATION[1])
    speeds = np.full(spec.n_speed, speed)
    roll = pitch = np.zeros(0)
    if spec.attitude:
        roll = np.zeros(spec.n_roll)
        pitch = np.zeros(spec.n_pitch)
    lean_s, seed = (0.5, -0.005) if spec.family == "lean" else (0.0, 0.0)
    return Profile(
        spec.family,
        duration,
        RELEASE_X[1] if spec.family == "push" else RELEASE_X[1] / 2,
        speeds,
        roll,
        pitch,
        spec.clock,
        lean_s=lean_s,
        seed_torque=seed,
    )
