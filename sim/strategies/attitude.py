"""Eq 7 on roll and pitch with the body's constants worked out once, for the strategies that run it
every control tick (avoid, force feedback's tracker, the optimiser's families).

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
        target_roll: float,
        target_pitch: float,
        rate_roll: float = 0.0,
        rate_pitch: float = 0.0,
        accel_roll: float = 0.0,
        accel_pitch: float = 0.0,
        load_roll: float = 0.0,
        load_pitch: float = 0.0,
    ) -> tuple[float, float]:
        """(roll, pitch) torques of eq 7 for the measured attitude and rates and the reference's
        target, rate and acceleration, balancing the modelled external load
        (``attitude_torques``'s ``target``, ``rate``, ``accel``, ``load``, here as scalars)."""
        kp = self.kp
        return (
            -load_roll
            + self.i_roll * accel_roll
            + kp * (target_roll - roll)
            + self.kd_roll * (rate_roll - roll_rate),
            -load_pitch
            + self.i_pitch * accel_pitch
            + kp * (target_pitch - pitch)
            + self.kd_pitch * (rate_pitch - pitch_rate),
        )

    def balanced(self, roll: float, pitch: float, *motion: float) -> tuple[float, float]:
        """:meth:`torques` with gravity's torque (:meth:`gravity`) as the load balanced: eq 7
        for a controller that models no contact (avoid, the optimiser's families). ``motion``:
        the eight arguments of :meth:`torques` after ``pitch`` and before the load."""
        if len(motion) != 8:
            raise TypeError(f"balanced takes roll, pitch and 8 more arguments, got {len(motion)}")
        return self.torques(roll, pitch, *motion, *self.gravity(roll, pitch))
