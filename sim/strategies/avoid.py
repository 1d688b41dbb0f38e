"""Obstacle avoidance (paper section 3.1.3): from geometry alone, roll to the least angle at which
the body passes the gap without touching a beam (plus a margin, ``planner.avoidance``), hold it
while passing, roll back. Forward speed v_X throughout; roll by eq 7's structure with gravity
balanced; limits as the world sets them. The beams' stiffness plays no part, so flimsy and stiff
beams are passed the same way. The plan's X marks and the controller's gains are fixed when the
strategy is built; a control tick is then float arithmetic alone."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.avoidance import AvoidancePlan
from planner.params import FORWARD_SPEED, BodyParams
from sim.protocol import START_X
from sim.sensing import Observation
from sim.strategies.attitude import AttitudeControl
from sim.strategies.base import Command, Strategy, StrategyReport
from sim.world import PITCH, ROLL, X

LEAD = 0.01  # m: reach the roll this far before the body could first touch a plate
ROLL_BACK = 0.03  # m of travel over which it rolls back to level after passing


@dataclass
class Avoid(Strategy):
    plan: AvoidancePlan
    body: BodyParams
    kp: float
    name: str = "avoid"
    attitude: AttitudeControl = field(init=False)
    _marks: tuple[float, float, float, float] = field(init=False)  # up0, up1, down0, down1

    def __post_init__(self) -> None:
        self.attitude = AttitudeControl.of(self.body, self.kp)
        p = self.plan
        self._marks = (START_X, p.x_start - LEAD, p.x_end, p.x_end + ROLL_BACK)

    def roll_reference(self, x: float) -> tuple[float, float, float]:
        """(alpha_d, d alpha_d / dX, d^2 alpha_d / dX^2) as functions of the body's X: a
        smoothstep up from the start to x_start - LEAD, hold to x_end, a smoothstep down over
        ROLL_BACK."""
        roll = self.plan.roll
        up0, up1, down0, down1 = self._marks
        if x <= up0 or x >= down1:
            return 0.0, 0.0, 0.0
        if x < up1:
            span = up1 - up0
            s, ds, dds = _smoothstep((x - up0) / span)
            return roll * s, roll * ds / span, roll * dds / span**2
        if x <= down0:
            return roll, 0.0, 0.0
        span = down1 - down0
        s, ds, dds = _smoothstep((x - down0) / span)
        return roll * (1 - s), -roll * ds / span, -roll * dds / span**2

    def control(self, obs: Observation) -> Command:
        q, qd = obs.q, obs.qd
        roll, pitch = q[ROLL], q[PITCH]
        alpha_d, slope, curvature = self.roll_reference(q[X])
        roll_torque, pitch_torque = self.attitude.balanced(
            roll,
            pitch,
            qd[ROLL],
            qd[PITCH],
            alpha_d,
            0.0,
            slope * FORWARD_SPEED,
            0.0,
            curvature * FORWARD_SPEED**2,
            0.0,
        )
        return Command(roll_torque=roll_torque, pitch_torque=pitch_torque)

    def report(self) -> StrategyReport:
        p = self.plan
        return StrategyReport(
            mode="avoid",
            extras={
                "avoid_roll_deg": float(np.degrees(p.roll)),
                "clearance_roll_deg": float(np.degrees(p.clearance_roll)),
                "hold_x_m": [p.x_start, p.x_end],
            },
        )


def _smoothstep(u: float) -> tuple[float, float, float]:
    """3u^2 - 2u^3 on [0, 1] and its first two derivatives."""
    u = 0.0 if u < 0.0 else 1.0 if u > 1.0 else u
    return u * u * (3 - 2 * u), 6 * u * (1 - u), 6 - 12 * u
