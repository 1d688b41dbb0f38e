"""The strategy interface: a small object mapping an observation to a command, with no stepping."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

from planner.params import GRAVITY, BodyParams
from sim.sensing import Observation

FORWARD_SPEED = 0.05  # v_X, m/s


@dataclass(frozen=True)
class Command:
    """Actuator command for one control tick.

    ``x_velocity`` is the X velocity servo's reference; ``None`` switches the servo off so that
    ``x_force`` alone drives X (eq 7). Torques are about the roll and pitch joints. Limits are
    applied by the world (joint actuator force ranges), not here."""

    x_velocity: float | None = FORWARD_SPEED
    x_force: float = 0.0
    roll_torque: float = 0.0
    pitch_torque: float = 0.0


PUSH = Command()


class Strategy(Protocol):
    name: str

    def control(self, obs: Observation) -> Command: ...

    def report(self) -> dict[str, Any]:
        """Strategy-specific result fields: any of estimate, classification, mode, plan, extras."""
        ...

    # Optional: ``deliberate_pause(t) -> bool``, true while the strategy holds X on purpose (an
    # in-place turn), so the run loop does not call that being stuck.


def gravity_torques(body: BodyParams, alpha: float, beta: float) -> tuple[float, float]:
    """Gravity's torque on the roll and pitch joints, N m: the CoM h_c below the centre restores
    the body to level (bottom-heavy). Roll axis world X, pitch axis Rx(alpha) e_y."""
    mgh = body.mass * GRAVITY * body.com_offset
    return (
        -mgh * math.sin(alpha) * math.cos(beta),
        -mgh * math.sin(beta) * math.cos(alpha),
    )


def attitude_torques(
    obs: Observation,
    *,
    body: BodyParams,
    kp: float,
    target: tuple[float, float],
    rate: tuple[float, float] = (0.0, 0.0),
    load: tuple[float, float] = (0.0, 0.0),
) -> tuple[float, float]:
    """Eq 7 on roll and pitch: u = -load - K_p (q - q_d) - K_d (qdot - qdot_d), with K_d the
    critical damping 2 sqrt(K_p I) of each axis. ``load`` is the modelled external torque
    (gravity, and contact where a strategy models it) that u balances."""
    ix, iy, _ = body.inertia
    q, qd = obs.q, obs.qd
    roll = -load[0] + kp * (target[0] - q[3]) + 2 * math.sqrt(kp * ix) * (rate[0] - qd[3])
    pitch = -load[1] + kp * (target[1] - q[4]) + 2 * math.sqrt(kp * iy) * (rate[1] - qd[4])
    return float(roll), float(pitch)
