"""The strategy contract (docs/strategies.md): a small object that maps each observation to a
command and never steps the physics; the one run loop (``sim.run``) drives every strategy alike.

The loop calls, per control tick, :meth:`Strategy.control` (unless the strategy declares one
``constant`` command: a feed-forward strategy never reads what it would be shown, so the loop
builds no observation for it); it asks :meth:`Strategy.control_start`
(to split the energy into phases) and :meth:`Strategy.deliberate_pause` (so a planned in-place
manoeuvre is not called stuck), and at the end :meth:`Strategy.report`. The last three have
defaults here, so a strategy overrides only what it uses.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from planner.params import FORWARD_SPEED, GRAVITY, BodyParams
from sim.sensing import Observation


class Command(NamedTuple):
    """Actuator command for one control tick.

    ``x_velocity`` is the X velocity servo's reference; ``None`` switches the servo off so that
    ``x_force`` alone drives X (eq 7). Torques are about the roll and pitch joints. The loop
    clamps them to the limits when the world is limited. A NamedTuple: immutable, and made every
    tick, it must be cheap."""

    x_velocity: float | None = FORWARD_SPEED
    x_force: float = 0.0
    roll_torque: float = 0.0
    pitch_torque: float = 0.0


PUSH = Command()


@dataclass(frozen=True)
class StrategyReport:
    """What a strategy adds to the result JSON (docs/api.md): its locomotor ``mode``
    (``"pitch"``, ``"roll"``, ``"avoid"``) and, where it made them, its stiffness ``estimate``,
    per-beam ``classification``, ``plan``, and ``extras`` (strategy-specific figures); in a
    field, ``rows`` holds each row's report (``sim.strategies.field``)."""

    mode: str | None = None
    estimate: dict[str, Any] | None = None
    classification: dict[str, Any] | None = None
    plan: dict[str, Any] | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    rows: list[StrategyReport] | None = None


class Strategy(ABC):
    """Base of every strategy (module docstring); ``name`` is its registry name."""

    name: str
    #: The command of every tick, for a strategy whose command never depends on what it
    #: observes; the loop then neither builds observations nor calls :meth:`control`.
    constant: Command | None = None

    @abstractmethod
    def control(self, obs: Observation) -> Command:
        """The command for the tick observed in ``obs``."""

    def control_start(self) -> float | None:
        """When active control began (s), for strategies with a sensing phase before it; the
        loop then splits the energy into approach, sensing and delay, and traversal."""
        return None

    def deliberate_pause(self, t: float) -> bool:
        """True while the strategy holds X still on purpose (an in-place turn) at time ``t``."""
        return False

    def report(self) -> StrategyReport:
        return StrategyReport()


def gravity_torques(body: BodyParams, alpha: float, beta: float) -> tuple[float, float]:
    """Gravity's torque on the roll and pitch joints, N m: the CoM h_c below the centre restores
    the body to level (bottom-heavy). Roll axis world X, pitch axis Rx(alpha) e_y."""
    mgh = body.mass * GRAVITY * body.com_offset
    return (
        -mgh * math.sin(alpha) * math.cos(beta),
        -mgh * math.sin(beta) * math.cos(alpha),
    )


def joint_inertia(body: BodyParams) -> tuple[float, float]:
    """Moments of inertia about the roll and pitch joints, which pass through the geometric
    centre h_c above the CoM (parallel axes; the Y/Z servos hold the centre)."""
    ix, iy, _ = body.inertia
    shift = body.mass * body.com_offset**2
    return ix + shift, iy + shift


def attitude_torques(
    obs: Observation,
    *,
    body: BodyParams,
    kp: float,
    target: tuple[float, float],
    rate: tuple[float, float] = (0.0, 0.0),
    accel: tuple[float, float] = (0.0, 0.0),
    load: tuple[float, float] = (0.0, 0.0),
) -> tuple[float, float]:
    """Eq 7 on roll and pitch: u = -load + I qddot_d + K_p (q_d - q) + K_d (qdot_d - qdot), with
    K_d the critical damping 2 sqrt(K_p I) of each axis and I the moment about the joint.
    ``load`` is the modelled external torque (gravity, and contact where a strategy models it)
    that u balances; ``accel`` the reference's angular acceleration, fed forward through I (an
    addition to eq 7: without it a critically damped K_p lags a reference that starts or stops
    turning, then overshoots it, and the overshoot is paid against gravity)."""
    i_roll, i_pitch = joint_inertia(body)
    roll = (
        -load[0]
        + i_roll * accel[0]
        + kp * (target[0] - obs.roll)
        + 2 * math.sqrt(kp * i_roll) * (rate[0] - obs.roll_rate)
    )
    pitch = (
        -load[1]
        + i_pitch * accel[1]
        + kp * (target[1] - obs.pitch)
        + 2 * math.sqrt(kp * i_pitch) * (rate[1] - obs.pitch_rate)
    )
    return float(roll), float(pitch)
