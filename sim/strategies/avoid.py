"""Obstacle avoidance (paper section 3.1.3): from geometry alone, roll to the least angle at which
the body passes the gap without touching a beam (plus a margin, ``planner.avoidance``), hold it
while passing, roll back. Forward speed v_X throughout; roll by eq 7's structure with gravity
balanced; limits as the world sets them. The beams' stiffness plays no part, so flimsy and stiff
beams are passed the same way."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.avoidance import AvoidancePlan
from planner.params import FORWARD_SPEED, BodyParams
from sim.protocol import START_X
from sim.sensing import Observation
from sim.strategies.base import (
    Command,
    Strategy,
    StrategyReport,
    attitude_torques,
    gravity_torques,
)

LEAD = 0.01  # m: reach the roll this far before the body could first touch a plate
ROLL_BACK = 0.03  # m of travel over which it rolls back to level after passing


@dataclass
class Avoid(Strategy):
    plan: AvoidancePlan
    body: BodyParams
    kp: float
    name: str = "avoid"

    def roll_reference(self, x: float) -> tuple[float, float, float]:
        """(alpha_d, d alpha_d / dX, d^2 alpha_d / dX^2) as functions of the body's X: a
        smoothstep up from the start to x_start - LEAD, hold to x_end, a smoothstep down over
        ROLL_BACK."""
        p = self.plan
        up0, up1 = START_X, p.x_start - LEAD
        down0, down1 = p.x_end, p.x_end + ROLL_BACK
        if x <= up0 or x >= down1:
            return 0.0, 0.0, 0.0
        if x < up1:
            span = up1 - up0
            s, ds, dds = _smoothstep((x - up0) / span)
            return p.roll * s, p.roll * ds / span, p.roll * dds / span**2
        if x <= down0:
            return p.roll, 0.0, 0.0
        span = down1 - down0
        s, ds, dds = _smoothstep((x - down0) / span)
        return p.roll * (1 - s), -p.roll * ds / span, -p.roll * dds / span**2

    def control(self, obs: Observation) -> Command:
        alpha_d, slope, curvature = self.roll_reference(obs.x)
        load = gravity_torques(self.body, obs.roll, obs.pitch)
        roll, pitch = attitude_torques(
            obs,
            body=self.body,
            kp=self.kp,
            target=(alpha_d, 0.0),
            rate=(slope * FORWARD_SPEED, 0.0),
            accel=(curvature * FORWARD_SPEED**2, 0.0),
            load=load,
        )
        return Command(roll_torque=roll, pitch_torque=pitch)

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
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u), 6 * u * (1 - u), 6 - 12 * u
