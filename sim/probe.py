"""Hold the simulated body at given poses and read what the beams do: the MuJoCo side of the
check that the PE landscape's beam deflections are right (docs/landscape.md).

The body is driven kinematically (its joint positions set every physics step, moving slowly
between poses), so the beams respond quasi-statically to a body that goes where the path says.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim.config import BeamsConfig, RunConfig
from sim.run import simulate
from sim.sensing import Observation, sensing_samples
from sim.strategies.base import PUSH, Command, Strategy
from sim.world import PITCH, ROLL, X, Y, Z, beam_angles, body_rates, build_world, force_limited


def beam_angles_along(
    poses: np.ndarray,
    *,
    k: float = 0.2,
    speed: float = 0.02,
    angular_speed: float = math.radians(30.0),
    settle_s: float = 0.05,
) -> np.ndarray:
    """Beam deflections (N, 2) in MuJoCo with the body held at each pose of ``poses`` (N, 3) =
    (X, alpha, beta) in turn, at Y = 0, Z = H_o, moving at most ``speed`` m/s and
    ``angular_speed`` rad/s between poses and settling ``settle_s`` at each."""
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise ValueError(f"poses must have shape (N, 3), got {poses.shape!r}")
    world = build_world(RunConfig(strategy="push", beams=BeamsConfig(k1=k, k2=k)))
    m, d = world.model, world.new_data()
    dt = m.opt.timestep
    out = np.zeros((len(poses), 2))
    current = poses[0].copy()
    _place(d, current, world.body.centre_height)
    mujoco.mj_forward(m, d)
    for i, target in enumerate(poses):
        delta = target - current
        steps = max(
            1,
            math.ceil(abs(delta[0]) / (speed * dt)),
            math.ceil(max(abs(delta[1]), abs(delta[2])) / (angular_speed * dt)),
        )
        for s in range(1, steps + 1):
            _place(d, current + delta * s / steps, world.body.centre_height)
            mujoco.mj_step(m, d)
        current = target.copy()
        for _ in range(max(1, round(settle_s / dt))):
            _place(d, current, world.body.centre_height)
            mujoco.mj_step(m, d)
        out[i] = beam_angles(d)
    return out


def _place(d: mujoco.MjData, pose: np.ndarray, height: float) -> None:
    d.qpos[X], d.qpos[Y], d.qpos[Z] = pose[0], 0.0, height
    d.qpos[ROLL], d.qpos[PITCH] = pose[1], pose[2]
    body_rates(d)[:] = 0.0


class Listener(Strategy):
    """A strategy that pushes like ``push`` and keeps the latest observation (and so the force
    log), for reading what the robot senses."""

    name = "push"

    def __init__(self) -> None:
        self.last: Observation | None = None

    def control(self, obs: Observation) -> Command:
        self.last = obs
        return PUSH


def sensed_window(config: RunConfig) -> dict[str, np.ndarray]:
    """The samples the force-feedback strategy would sense with ``config``: push until the first
    contact, then floor(T_s rate) + 1 samples at ``sensing.rate_hz``. Arrays as
    :meth:`sim.sensing.ForceLog.head` returns them."""
    listener = Listener()
    s = config.sensing
    limit = min(config.time_limit_s, 4.0 + s.sensing_time_s)
    # Push as the strategy does before it senses, under the same force limit (the approach from
    # rest, and so the phase of the oscillation at first contact, depends on it).
    push = "push_limited" if force_limited(config) else "push"
    simulate(config.replace(strategy=push, time_limit_s=limit), strategy=listener)
    if listener.last is None or not listener.last.sensor.t:
        raise ValueError("the body never touched the beams within the time limit")
    return listener.last.sensor.head(sensing_samples(s))
