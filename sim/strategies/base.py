"""The strategy interface: a small object mapping an observation to a command, with no stepping."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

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
