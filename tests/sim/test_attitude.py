"""The per-tick attitude controller (sim.strategies.attitude) is eq 7 of sim.strategies.base with
its constants computed once: the same torques, bit for bit."""

from __future__ import annotations

import numpy as np

from planner.params import BodyParams
from sim.sensing import ForceLog, Observation
from sim.strategies.attitude import AttitudeControl
from sim.strategies.base import attitude_torques, gravity_torques


def test_attitude_control_equals_eq7_of_base_bit_for_bit():
    rng = np.random.default_rng(5)
    for body, kp in ((BodyParams(), 0.1), (BodyParams(mass=1.7, com_offset=0.02), 0.37)):
        control = AttitudeControl.of(body, kp)
        for _ in range(300):
            q, qd = rng.normal(size=5), rng.normal(size=5)
            obs = Observation(
                t=0.0,
                q=q,
                qd=qd,
                theta=np.zeros(2),
                omega=np.zeros(2),
                first_contact_t=None,
                sensor=ForceLog(rate_hz=40.0),
            )
            target, rate, accel = (tuple(rng.normal(size=2).tolist()) for _ in range(3))
            gravity = gravity_torques(body, obs.roll, obs.pitch)
            assert control.gravity(obs.roll, obs.pitch) == gravity
            load = (gravity[0] + rng.normal(), gravity[1] + rng.normal())
            expected = attitude_torques(
                obs, body=body, kp=kp, target=target, rate=rate, accel=accel, load=load
            )
            got = control.torques(
                obs.roll, obs.pitch, obs.roll_rate, obs.pitch_rate, *target, *rate, *accel, *load
            )
            assert got == expected
