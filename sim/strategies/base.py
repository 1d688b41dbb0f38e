"""The strategy interface: a small object mapping an observation to a command, with no stepping."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

from planner.params import FORWARD_SPEED, GRAVITY, BodyParams
from sim.sensing import Observation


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
    that u balances; ``accel`` the reference's angular acceleration, fed forward through I
    (an addition to eq 7: without it a critically damped K_p = 0.1 lags a reference that starts
    or stops turning and then overshoots it by ~Delta omega / (e omega_n), about 2 deg for a
    30 deg/s turn, which costs ~2 mJ of roll against gravity)."""
    i_roll, i_pitch = joint_inertia(body)
    q, qd = obs.q, obs.qd
    roll = (
        -load[0]
        + i_roll * accel[0]
        + kp * (target[0] - q[3])
        + 2 * math.sqrt(kp * i_roll) * (rate[0] - qd[3])
    )
    pitch = (
        -load[1]
        + i_pitch * accel[1]
        + kp * (target[1] - q[4])
        + 2 * math.sqrt(kp * i_pitch) * (rate[1] - qd[4])
    )
    return float(roll), float(pitch)
