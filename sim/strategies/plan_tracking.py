"""Force feedback's tracker (paper section 2.7, eq 7; docs/strategies.md): follow a planned
reference q_d(t) = (X_d, alpha_d, beta_d) with u = F_ext(q) - K_p (q - q_d).

F_ext is the actuator effort that balances the *modelled* external load: the beams' contact force
from the physics model with the estimated stiffness (eqs 3-4) and gravity on the bottom-heavy
body. On roll and pitch the feedback is a PD with K_p = ``control.kp`` and critical damping, plus
the reference's angular acceleration fed forward through the joint inertia
(:func:`sim.strategies.base.attitude_torques`); on X, the velocity servo at v_X while the
reference moves forward, holding X while it turns in place, with -F_ext fed forward. The contact
model is evaluated every ``MODEL_EVERY`` ticks: the load changes slowly against the control rate.
A tick is float arithmetic on the observation read once: the gains and the body's constants are
fixed when the tracker is built (:class:`sim.strategies.attitude.AttitudeControl`), and the
reference's segments when it is first sampled (:meth:`planner.reference.Reference.at`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.contact import ContactLoad
from planner.params import FORWARD_SPEED, BodyParams
from planner.reference import Reference
from sim.sensing import Observation
from sim.strategies.attitude import AttitudeControl
from sim.strategies.base import Command
from sim.world import PITCH, ROLL, X

MODEL_EVERY = 5  # control ticks between evaluations of the contact model for F_ext
ERROR_EVERY = 5  # control ticks between samples of the tracking error
REFERENCE_H = 0.01  # s: the reference is piecewise linear on 5 ms samples; difference over two
_TWO_H, _H_SQUARED = 2 * REFERENCE_H, REFERENCE_H**2

# (pose, theta, omega, k) of one sample -> the contact model's force and torque on the body
ContactLoadFn = Callable[
    [
        tuple[float, float, float, float, float],
        tuple[float, float],
        tuple[float, float],
        tuple[float, float],
    ],
    ContactLoad,
]


@dataclass
class PlanTracker:
    """Eq 7 on ``reference`` with the load of ``model`` at stiffness ``k_hat`` (module docstring).

    ``model(pose, theta, omega, k)`` is the physics model's contact load of one sample."""

    reference: Reference
    model: ContactLoadFn
    k_hat: tuple[float, float]
    body: BodyParams
    kp: float
    _ticks: int = 0
    _load: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _errors: list[tuple[float, float, float, float]] = field(default_factory=list)
    _attitude: AttitudeControl = field(init=False)

    def __post_init__(self) -> None:
        self._attitude = AttitudeControl.of(self.body, self.kp)

    def external_load(self, obs: Observation) -> tuple[float, float, float]:
        """Modelled generalized external force on (X, roll, pitch): contact (eqs 3-4, k-hat)
        plus gravity on the CoM h_c below the centre."""
        x, y, z, alpha, beta = obs.q
        theta1, theta2 = obs.theta
        omega1, omega2 = obs.omega
        load = self.model((x, y, z, alpha, beta), (theta1, theta2), (omega1, omega2), self.k_hat)
        torque = load.torque
        g_roll, g_pitch = self._attitude.gravity(alpha, beta)
        return (
            load.force[0],
            torque[0] + g_roll,
            torque[1] * math.cos(alpha) + torque[2] * math.sin(alpha) + g_pitch,
        )

    def command(self, obs: Observation) -> Command:
        q = obs.q
        if self._ticks % MODEL_EVERY == 0:
            self._load = self.external_load(obs)
        self._ticks += 1
        h = REFERENCE_H
        t, at = obs.t, self.reference.at
        (x_d, a_d, b_d), (x_h, a_h, b_h), (_, a_l, b_l) = at(t), at(t + h), at(t - h)
        ad_d, bd_d = (a_h - a_l) / _TWO_H, (b_h - b_l) / _TWO_H
        add_d, bdd_d = (a_h - 2 * a_d + a_l) / _H_SQUARED, (b_h - 2 * b_d + b_l) / _H_SQUARED
        moving = FORWARD_SPEED if x_h > x_d + 1e-12 else 0.0
        fx, froll, fpitch = self._load
        qd = obs.qd
        roll, pitch = q[ROLL], q[PITCH]
        roll_torque, pitch_torque = self._attitude.torques(
            roll, pitch, qd[ROLL], qd[PITCH], a_d, b_d, ad_d, bd_d, add_d, bdd_d, froll, fpitch
        )
        if self._ticks % ERROR_EVERY == 1:
            self._errors.append((t, q[X] - x_d, roll - a_d, pitch - b_d))
        return Command(
            x_velocity=moving, x_force=-fx, roll_torque=roll_torque, pitch_torque=pitch_torque
        )

    def turning_in_place(self, t: float) -> bool:
        """True while the reference's X holds (an in-place turn) at time ``t``."""
        return self.reference.at(t + 1e-3)[0] <= self.reference.at(t)[0] + 1e-12

    def tracking_error(self) -> dict[str, Any] | None:
        """RMS and peak tracking errors over the sampled ticks, or None before tracking."""
        if not self._errors:
            return None
        e = np.array(self._errors)
        return {
            "x_rms_m": float(np.sqrt(np.mean(e[:, 1] ** 2))),
            "roll_rms_deg": math.degrees(float(np.sqrt(np.mean(e[:, 2] ** 2)))),
            "pitch_rms_deg": math.degrees(float(np.sqrt(np.mean(e[:, 3] ** 2)))),
            "roll_max_deg": math.degrees(float(np.max(np.abs(e[:, 2])))),
            "pitch_max_deg": math.degrees(float(np.max(np.abs(e[:, 3])))),
        }
