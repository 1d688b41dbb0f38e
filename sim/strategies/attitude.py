"""Eq 7 on roll and pitch with the body's constants worked out once, for the strategies that run it
every control tick (avoid, and force feedback's tracker).

The model is :func:`sim.strategies.base.attitude_torques` with gravity's torque from
:func:`sim.strategies.base.gravity_torques`: u = -load + I qddot_d + K_p (q_d - q) +
K_d (qdot_d - qdot), K_d = 2 sqrt(K_p I) about each joint. Here the joint inertias, the gains and
M g h_c are computed when the controller is built, and the arithmetic per tick is the same, in the
same order, on floats, so the torques are equal bit for bit; the per-tick path then costs a few
float operations instead of recomputing the body's constants and reading the observation's
arrays element by element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.params import GRAVITY, BodyParams
from sim.strategies.base import joint_inertia


@dataclass(frozen=True)
class AttitudeControl:
    """Eq 7's attitude PD of ``body`` at gain ``kp`` (module docstring)."""

    kp: float
    i_roll: float  # moment about the roll joint, kg m^2
    i_pitch: float
    kd_roll: float  # critical damping 2 sqrt(K_p I), N m s/rad
    kd_pitch: float
    mgh: float  # M g h_c, N m

    @classmethod
    def of(cls, body: BodyParams, kp: float) -> AttitudeControl:
        i_roll, i_pitch = joint_inertia(body)
        return cls(
            kp=kp,
            i_roll=i_roll,
            i_pitch=i_pitch,
            kd_roll=2 * math.sqrt(kp * i_roll),
            kd_pitch=2 * math.sqrt(kp * i_pitch),
            mgh=body.mass * GRAVITY * body.com_offset,
        )

    def gravity(self, alpha: float, beta: float) -> tuple[float, float]:
        """Gravity's torque on the roll and pitch joints (``gravity_torques``), N m."""
        mgh = self.mgh
        return (
            -mgh * math.sin(alpha) * math.cos(beta),
            -mgh * math.sin(beta) * math.cos(alpha),
        )

    def torques(
        self,
        roll: float,
        pitch: float,
        roll_rate: float,
        pitch_rate: float,
        target: tuple[float, float],
        rate: tuple[float, float],
        accel: tuple[float, float],
        load: tuple[float, float],
    ) -> tuple[float, float]:
        """(roll, pitch) torques of eq 7 for the measured attitude and rates and the reference's
        ``target``, ``rate`` and ``accel``, balancing the modelled external ``load``
        (``attitude_torques``)."""
        kp = self.kp
        return (
            -load[0]
            + self.i_roll * accel[0]
            + kp * (target[0] - roll)
            + self.kd_roll * (rate[0] - roll_rate),
            -load[1]
            + self.i_pitch * accel[1]
            + kp * (target[1] - pitch)
            + self.kd_pitch * (rate[1] - pitch_rate),
        )
