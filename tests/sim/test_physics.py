"""Physics checks of the MuJoCo world against analytic answers (docs/model.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from planner.params import GRAVITY
from sim.config import BeamsConfig, OscillationConfig, RunConfig
from sim.run import simulate
from sim.sensing import Observation
from sim.strategies.base import Command, Strategy
from sim.world import (
    YZ_KP,
    YZ_KV,
    XServo,
    build_world,
    servo_ctrl,
    world_contact_forces,
)


def _hold(world, data, *, x_force=None, v_ref=0.05, seconds=2.0, level=False):
    """Step with the Z servo holding H_o, X driven by a servo (v_ref) or a constant force, and
    optionally roll and pitch held level by a stiff PD (so the passive body does not rock)."""
    servo = XServo(x_ref=float(data.qpos[0]))
    ff = world.body.mass * GRAVITY
    for _ in range(int(seconds / 0.002)):
        if x_force is None:
            fx = servo.force(float(data.qpos[0]), float(data.qvel[0]), v_ref, None)
        else:
            fx = x_force - 20.0 * data.qvel[0]  # a damper: no static force, settles quickly
        data.ctrl[world.act_x_motor] = fx
        data.ctrl[world.act_z] = servo_ctrl(world.body.centre_height, 0, YZ_KP, YZ_KV, ff)
        if level:
            data.ctrl[world.act_roll] = -5.0 * data.qpos[3] - 0.2 * data.qvel[3]
            data.ctrl[world.act_pitch] = -5.0 * data.qpos[4] - 0.2 * data.qvel[4]
        mujoco.mj_step(world.model, data, 2)


def test_beam_static_deflection_under_a_known_force():
    """A horizontal force F at height r along the beam: k theta = F r cos(theta) + (1/2) m g L
    sin(theta) (eq 3 without the body)."""
    k, force, r = 0.2, 0.5, 0.12
    world = build_world(RunConfig(strategy="push", beams=BeamsConfig(k1=k, k2=k)))
    m, data = world.model, world.new_data()
    body = world.beam_bodies[0]
    for _ in range(3000):
        data.qfrc_applied[:] = 0
        point = data.xpos[body] + data.xmat[body].reshape(3, 3) @ np.array([0, 0, r])
        mujoco.mj_applyFT(
            m, data, np.array([force, 0, 0]), np.zeros(3), point, body, data.qfrc_applied
        )
        mujoco.mj_step(m, data)
    theta = float(data.qpos[5])
    beams = world.beams
    torque = force * r * math.cos(theta) + 0.5 * beams.mass * GRAVITY * beams.length * math.sin(
        theta
    )
    assert theta > math.radians(10)
    assert abs(data.qvel[5]) < 1e-6
    assert k * theta == pytest.approx(torque, rel=0.05)
    assert data.qpos[6] == pytest.approx(0.0, abs=1e-9)  # the other beam is untouched


def test_beam_pressed_by_the_body_balances_the_contact_torque():
    """The body pressing both beams: the spring holds the measured contact torque (eq 3)."""
    k = 0.2
    world = build_world(RunConfig(strategy="push", beams=BeamsConfig(k1=k, k2=k)))
    data = world.new_data()
    _hold(world, data, v_ref=0.05, seconds=1.9, level=True)  # advance into the beams
    _hold(world, data, v_ref=0.0, seconds=2.0, level=True)  # then hold still until static
    forces = world_contact_forces(world, data)
    beams = world.beams
    for i in range(2):
        theta = float(data.qpos[5 + i])
        assert theta > math.radians(5), "the body should be pressing the beam"
        hinge = np.array([beams.hinge_x, beams.centre_y(i + 1), 0.0])
        on_beam = -forces[i, 0]
        torque = np.cross(forces[i, 1] - hinge, on_beam)[1]
        gravity = 0.5 * beams.mass * GRAVITY * beams.length * math.sin(theta)
        assert abs(data.qvel[5 + i]) < 1e-3
        assert k * theta == pytest.approx(torque + gravity, rel=0.05)


def test_body_at_rest_stays_level_and_returns_when_tipped():
    world = build_world(RunConfig(strategy="push"))
    data = world.new_data()
    _hold(world, data, v_ref=0.0, seconds=1.0)
    assert abs(data.qpos[3]) < 1e-6 and abs(data.qpos[4]) < 1e-6

    for joint in (3, 4):  # roll, pitch
        data = world.new_data()
        data.qpos[joint] = math.radians(20)
        mujoco.mj_forward(world.model, data)
        angles = []
        servo = XServo(x_ref=float(data.qpos[0]))
        for _ in range(1500):
            data.ctrl[world.act_x_motor] = servo.force(data.qpos[0], data.qvel[0], 0.0, None)
            data.ctrl[world.act_z] = servo_ctrl(0.105, 0, YZ_KP, YZ_KV, GRAVITY)
            mujoco.mj_step(world.model, data, 2)
            angles.append(data.qpos[joint])
        angles = np.degrees(angles)
        # Bottom-heavy: pushed back through level, oscillating about 0 without growing.
        assert angles.min() < -15 and angles.max() <= 20.5
        assert abs(angles.mean()) < 3.0


def test_contact_is_frictionless_and_shallow_at_1_5_newton():
    """Press stiff beams with a constant 1.5 N; the contact force is purely normal and the
    penetration stays under 1 mm."""
    world = build_world(RunConfig(strategy="push", beams=BeamsConfig(k1=5.0, k2=5.0)))
    data = world.new_data()
    _hold(world, data, v_ref=0.05, seconds=1.5, level=True)
    _hold(world, data, x_force=1.5, seconds=2.0, level=True)
    assert data.ncon >= 2
    wrench = np.zeros(6)
    push_back = 0.0
    for i in range(data.ncon):
        con = data.contact[i]
        mujoco.mj_contactForce(world.model, data, i, wrench)
        f = con.frame.reshape(3, 3).T @ wrench[:3]
        normal = con.frame[:3]
        tangential = f - (f @ normal) * normal
        assert np.linalg.norm(tangential) <= 1e-9 * max(np.linalg.norm(f), 1.0)
        assert -con.dist < 1e-3
        push_back += f[0] if con.geom2 == world.body_geom else -f[0]
    assert push_back == pytest.approx(-1.5, rel=0.02)  # static: the beams hold the 1.5 N push


def test_energy_equals_integral_of_positive_power_from_series():
    result = simulate(RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.2), record_hz=500))
    s = result.series
    dt = 0.002
    # Independent of the loop's accounting: power from recorded force and rate.
    px = s["force_x_n"] * s["vx_m_s"]
    pr = s["torque_roll_nm"] * s["roll_rate_rad_s"]
    pp = s["torque_pitch_nm"] * s["pitch_rate_rad_s"]
    by = [1e3 * np.sum(np.maximum(p, 0.0)) * dt for p in (px, pr, pp)]
    assert result.energy.x_mj == pytest.approx(by[0], rel=1e-9)
    assert result.energy.roll_mj == pytest.approx(by[1], rel=1e-6) or by[1] < 1e-9
    assert result.energy.total_mj == pytest.approx(sum(by), rel=1e-9)
    assert s["energy_mj"][-1] == pytest.approx(result.energy.total_mj, rel=1e-9)
    assert np.all(np.diff(s["energy_mj"]) >= 0)


@dataclass
class _Spin(Strategy):
    """A deliberately broken strategy: unbounded torque makes the integration blow up."""

    name = "spin"

    def control(self, obs: Observation) -> Command:
        return Command(roll_torque=1e9)


def test_diverging_simulation_fails_with_a_reason():
    result = simulate(RunConfig(strategy="push", time_limit_s=2.0), strategy=_Spin())
    assert result.outcome == "failed"
    assert "diverged" in result.reason


def test_same_config_and_seed_give_the_same_result():
    config = RunConfig(
        strategy="push",
        beams=BeamsConfig(k1=0.5, k2=0.5),
        time_limit_s=3.0,
        oscillation=OscillationConfig(lateral_amplitude_mm=2.0, frequency_hz=4.0, vertical=True),
    )
    a, b = simulate(config), simulate(config)
    for name in a.series:
        np.testing.assert_array_equal(a.series[name], b.series[name])
    assert a.energy == b.energy
    c = simulate(config.replace(seed=1))
    assert not np.array_equal(a.series["z_m"], c.series["z_m"])


def _point_mass(servo: XServo, *, v0: float, v_ref: float, load, ff: float, seconds: float):
    """A 1 kg mass on X under the servo (limit 1 N) and an external force ``load(x)``, explicit
    at the 2 ms control tick, from x = 0; returns (x, v) per tick."""
    x, v, out = 0.0, v0, []
    for _ in range(int(seconds / 0.002)):
        f = servo.force(x, v, v_ref, 1.0, ff)
        v += (f + load(x)) * 0.002
        x += v * 0.002
        out.append((x, v))
    return np.array(out)


def test_x_servo_brakes_hard_even_with_a_feed_forward():
    """Told to hold (v_ref = 0) while a feed-forward balances the beams' push-back (0.7 N), the
    body moving at v_X stops within a millimetre: the +-1 N clamp applies to the sum, and x_ref
    is never moved ahead to cancel the braking (it crept 5-7 mm into stiff beams when it was)."""
    servo = XServo(x_ref=0.0)
    xv = _point_mass(servo, v0=0.05, v_ref=0.0, load=lambda x: -0.7, ff=0.7, seconds=0.5)
    assert xv[:, 0].max() < 1.0e-3
    assert abs(xv[-1, 1]) < 1e-3


def test_x_servo_does_not_wind_up_when_stuck():
    """Against a wall stiffer than the 1 N limit can push (2000 N/m at x = 0.2 mm), the position
    error stays bounded, so when the wall goes the body resumes v_X without lunging after a
    reference that ran ahead."""
    servo = XServo(x_ref=0.0)

    def wall(x):
        return -2000.0 * max(x - 2e-4, 0.0)

    stuck = _point_mass(servo, v0=0.0, v_ref=0.05, load=wall, ff=0.0, seconds=2.0)
    assert stuck[-1, 0] < 3e-3  # held at the wall (1 N presses it 0.5 mm in)
    assert servo.x_ref - stuck[-1, 0] < 1e-3  # not 2 s x 0.05 m/s = 0.1 m ahead
    servo.x_ref -= stuck[-1, 0]  # carry on from the stuck state, re-origined at x = 0
    free = _point_mass(servo, v0=stuck[-1, 1], v_ref=0.05, load=lambda x: 0.0, ff=0.0, seconds=1)
    assert free[:, 1].max() < 0.05 * 1.05
    assert free[-1, 1] == pytest.approx(0.05, abs=1e-4)


def test_a_realtime_run_that_stalls_goes_on_at_real_time():
    """A stall (here 1 s in a hook; in practice a cold planner cache at control start) must not
    make the rest of a realtime run race to catch up: the live viewer would see it flash past.
    Behind by more than MAX_REALTIME_LAG, the run re-anchors to the wall clock."""
    import time

    from sim.hooks import RunHooks

    stalled = []

    def progress(t: float, fraction: float) -> None:
        if t >= 0.5 and not stalled:
            stalled.append(t)
            time.sleep(1.0)

    t0 = time.perf_counter()
    result = simulate(
        RunConfig(strategy="push", pace="realtime", time_limit_s=2.0),
        hooks=RunHooks(progress=progress),
    )
    wall = time.perf_counter() - t0
    assert stalled and result.sim_time_s == pytest.approx(2.0, abs=0.01)
    # 2 s simulated at wall-clock pace plus the 1 s stall, less the 0.5 s it may fall behind;
    # racing to catch up would finish in ~2 s
    assert wall > 2.4
