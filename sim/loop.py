"""The one run loop: every strategy runs through it, so all are compared on equal terms
(docs/architecture.md).

Per control tick (0.002 s): observe -> strategy.control -> actuate (+ oscillation servos) ->
mj_step x2 -> account energy (eq 8) -> sense/record -> check the end of the run.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim.config import RunConfig, validate
from sim.hooks import RunCancelled, RunHooks
from sim.oscillation import Oscillation
from sim.protocol import (
    CONTROL_DT,
    CONTROL_RATE_HZ,
    FORCE_LIMIT,
    START_X,
    STUCK_ADVANCE,
    STUCK_WINDOW,
    TIMESTEP,
    TORQUE_LIMIT,
    TRAVERSED_X,
    UPRIGHT,
)
from sim.result import SERIES_SCALARS, SERIES_VECTORS, Energy, RunResult
from sim.sensing import ForceLog, Observation
from sim.strategies.base import Command, Strategy
from sim.versions import versions
from sim.world import (
    BEAMS,
    BODY,
    PITCH,
    ROLL,
    YZ_KP,
    YZ_KV,
    World,
    X,
    XServo,
    Y,
    Z,
    servo_ctrl,
    world_contact_forces,
)

SUBSTEPS = round(CONTROL_DT / TIMESTEP)
MAX_PENETRATION = 0.005  # m; deeper means the contact solver has failed
MAX_SPEED = 50.0  # m/s or rad/s; faster means the integration has diverged
CHECK_EVERY = 25  # ticks between end-of-run checks (0.05 s)
HOOK_EVERY = 50  # ticks between progress/cancel hooks (0.1 s)
SETTLE_S = 3.0  # s a coasting run leaves pushed-over beams to come back upright (``settle``)
MAX_REALTIME_LAG = 0.5  # s a realtime run may fall behind the wall clock before it re-anchors


def traversal_fraction(x: float) -> float:
    """How far body position ``x`` is along the run, from START_X (0) to TRAVERSED_X (1)."""
    return min(1.0, max(0.0, (x - START_X) / (TRAVERSED_X - START_X)))


class _Recorder:
    """Preallocated series at ``record_hz``."""

    def __init__(self, capacity: int):
        self.n = 0
        self.scalars = {name: np.full(capacity, np.nan) for name in SERIES_SCALARS}
        self.vectors = {name: np.full((capacity, 3), np.nan) for name in SERIES_VECTORS}

    def row(self) -> int:
        i = self.n
        self.n += 1
        return i

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: v[: self.n].copy() for k, v in self.scalars.items()}
        out.update({k: v[: self.n].copy() for k, v in self.vectors.items()})
        return out


@dataclass(frozen=True)
class LoopStart:
    """A state to start the loop from instead of the protocol's start: time (s), the joint
    positions and velocities (7,) in the order of ``sim.world.JOINTS``, and the first contact
    (s) if it happened, and the body's recent track ``x_history`` ((t, X) pairs), so the stuck
    criterion judges the same window as in the run the state came from. For a strategy's
    internal model, which predicts from what it senses; the energy then counts from this state
    on."""

    t: float
    qpos: np.ndarray
    qvel: np.ndarray
    first_contact_t: float | None
    x_history: tuple[tuple[float, float], ...] = ()


class Loop:
    def __init__(
        self,
        world: World,
        config: RunConfig,
        strategy: Strategy,
        oscillation: Oscillation,
        hooks: RunHooks,
        start: LoopStart | None = None,
        settle: bool = False,
    ):
        self.world, self.config, self.strategy = world, config, strategy
        self.settle = settle
        self.idle = False  # with settle: the last command applied no force and no torque
        self.oscillation, self.hooks = oscillation, hooks
        self.model = world.model
        self.data = world.new_data()
        self.energy = [0.0, 0.0, 0.0]  # J: x, roll, pitch
        self.first_contact_t: float | None = None
        self.energy_marks: dict[str, float] = {}  # phase -> total energy (J) when it began
        self.sensor = ForceLog(config.sensing.rate_hz)
        self.record_every = round(CONTROL_RATE_HZ / config.record_hz)
        ticks = math.ceil(config.time_limit_s / CONTROL_DT)
        self.max_ticks = ticks
        self.recorder = _Recorder(ticks // self.record_every + 2)
        self.x_history: list[tuple[float, float]] = []
        self.x_servo = XServo(x_ref=START_X)
        self.force_limit = FORCE_LIMIT if world.limited else None
        self.torque_limit = TORQUE_LIMIT if world.limited else math.inf
        self.z_feedforward = world.body.mass * -self.model.opt.gravity[2]
        # MjData arrays are views of fixed buffers: bind them once, off the per-tick path.
        d = self.data
        self.qpos, self.qvel, self.ctrl = d.qpos, d.qvel, d.ctrl
        self.qfrc_actuator = d.qfrc_actuator
        self.oscillating = oscillation.active
        if self.oscillating:  # start on the oscillation, not with a jump onto it
            (d.qpos[Y], d.qvel[Y]), (dz, d.qvel[Z]) = (
                oscillation.lateral(0.0),
                oscillation.vertical(0.0),
            )
            d.qpos[Z] += dz
            mujoco.mj_forward(self.model, d)
        d.ctrl[world.act_z] = servo_ctrl(
            world.body.centre_height, 0.0, YZ_KP, YZ_KV, self.z_feedforward
        )
        if start is not None:
            d.time = start.t
            d.qpos[:] = start.qpos
            d.qvel[:] = start.qvel
            mujoco.mj_forward(self.model, d)
            self.x_servo.x_ref = float(d.qpos[X])
            self.first_contact_t = start.first_contact_t
            self.x_history = list(start.x_history)
            self.max_ticks = max(0, ticks - round(start.t / CONTROL_DT))

    # -- one tick -------------------------------------------------------------------------------
    def observe(self) -> Observation:
        qpos, qvel = self.qpos.copy(), self.qvel.copy()  # one copy each; fields are views of it
        return Observation(
            t=self.data.time,
            q=qpos[BODY],
            qd=qvel[BODY],
            theta=qpos[BEAMS],
            omega=qvel[BEAMS],
            first_contact_t=self.first_contact_t,
            sensor=self.sensor,
        )

    def actuate(self, cmd: Command, t: float) -> None:
        w, ctrl = self.world, self.ctrl
        fx = cmd.x_force
        if cmd.x_velocity is None:
            self.x_servo.x_ref = float(self.qpos[X])  # bumpless when the servo takes over again
        else:
            fx = self.x_servo.force(
                float(self.qpos[X]), float(self.qvel[X]), cmd.x_velocity, self.force_limit, fx
            )
        if self.force_limit is not None:
            fx = min(max(fx, -self.force_limit), self.force_limit)
        lim = self.torque_limit
        ctrl[w.act_x_motor] = fx
        ctrl[w.act_roll] = min(max(cmd.roll_torque, -lim), lim)
        ctrl[w.act_pitch] = min(max(cmd.pitch_torque, -lim), lim)
        if not self.oscillating:
            return
        # Oscillation references at the middle of the tick: the ripple of the held reference is
        # then symmetric (zero mean).
        tm = t + CONTROL_DT / 2
        y, vy = self.oscillation.lateral(tm)
        z, vz = self.oscillation.vertical(tm)
        ctrl[w.act_y] = servo_ctrl(y, vy, YZ_KP, YZ_KV)
        ctrl[w.act_z] = servo_ctrl(w.body.centre_height + z, vz, YZ_KP, YZ_KV, self.z_feedforward)

    def account(self) -> tuple[float, float, float]:
        """Eq 8: positive actuator power of X, roll, pitch, accumulated over the control dt."""
        f, v = self.qfrc_actuator.tolist(), self.qvel.tolist()
        px, pr, pp = f[X] * v[X], f[ROLL] * v[ROLL], f[PITCH] * v[PITCH]
        e = self.energy
        if px > 0.0:
            e[0] += px * CONTROL_DT
        if pr > 0.0:
            e[1] += pr * CONTROL_DT
        if pp > 0.0:
            e[2] += pp * CONTROL_DT
        return px, pr, pp

    def record(self, power: tuple[float, float, float], forces: np.ndarray) -> dict[str, Any]:
        d, r = self.data, self.recorder
        i = r.row()
        s, v = r.scalars, r.vectors
        q, qd, f = d.qpos, d.qvel, d.qfrc_actuator
        theta, omega = q[BEAMS], qd[BEAMS]
        s["t_s"][i] = d.time
        s["x_m"][i], s["y_m"][i], s["z_m"][i] = q[X], q[Y], q[Z]
        s["roll_rad"][i], s["pitch_rad"][i] = q[ROLL], q[PITCH]
        s["vx_m_s"][i], s["roll_rate_rad_s"][i] = qd[X], qd[ROLL]
        s["pitch_rate_rad_s"][i] = qd[PITCH]
        s["theta1_rad"][i], s["theta2_rad"][i] = theta
        s["omega1_rad_s"][i], s["omega2_rad_s"][i] = omega
        s["force_x_n"][i], s["torque_roll_nm"][i] = f[X], f[ROLL]
        s["torque_pitch_nm"][i] = f[PITCH]
        s["power_x_w"][i], s["power_roll_w"][i], s["power_pitch_w"][i] = power
        s["energy_mj"][i] = 1e3 * sum(self.energy)
        total = forces[0, 0] + forces[1, 0]
        s["contact_force_n"][i] = float(np.linalg.norm(total))
        v["force_total_n"][i] = total
        v["contact1_force_n"][i], v["contact1_point_m"][i] = forces[0, 0], forces[0, 1]
        v["contact2_force_n"][i], v["contact2_point_m"][i] = forces[1, 0], forces[1, 1]
        if self.hooks.frame is None:
            return {}
        frame: dict[str, Any] = {k: float(a[i]) for k, a in s.items()}
        frame.update({k: [None if math.isnan(x) else float(x) for x in a[i]] for k, a in v.items()})
        return frame

    # -- end of run ----------------------------------------------------------------------------
    def diverged(self) -> str | None:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return "simulation diverged: non-finite state"
        if np.max(np.abs(d.qvel)) > MAX_SPEED:
            return f"simulation diverged: speed above {MAX_SPEED} (m/s or rad/s)"
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            return "simulation diverged: MuJoCo reported bad accelerations"
        for i in range(d.ncon):
            if -d.contact[i].dist > MAX_PENETRATION:
                depth = -1e3 * d.contact[i].dist
                return (
                    f"simulation diverged: penetration {depth:.1f} mm > {1e3 * MAX_PENETRATION} mm"
                )
        return None

    def finished(self) -> tuple[str, str] | None:
        d = self.data
        t, x = d.time, float(d.qpos[X])
        theta = d.qpos[BEAMS]
        if x >= TRAVERSED_X and d.ncon == 0 and np.all(np.abs(theta) < UPRIGHT):
            return "traversed", f"passed the beams at t = {t:.2f} s"
        if self.settle and self.idle and self.coasting_clear():
            return "traversed", f"coasting clear of the beams at t = {t:.2f} s (settled)"
        if self.strategy.deliberate_pause(t):
            self.x_history.clear()  # a planned in-place manoeuvre is not being stuck
        self.x_history.append((t, x))
        while self.x_history and self.x_history[0][0] < t - STUCK_WINDOW - 1e-9:
            self.x_history.pop(0)
        t0, x0 = self.x_history[0]
        if t - t0 >= STUCK_WINDOW - 1e-9 and x - x0 < STUCK_ADVANCE:
            return "stuck", (
                f"advanced {1e3 * (x - x0):.1f} mm in the last {STUCK_WINDOW:.0f} s "
                f"at X = {x:.3f} m, t = {t:.2f} s"
            )
        return None

    def coasting_clear(self) -> bool:
        """Whether, with no force and no torque from here on, the run must traverse at no
        further cost: the body out of contact, its rear ahead of both beams' front, moving
        forward fast enough to pass the line in time, the beams not swinging toward it and
        (unless already upright) given time to settle. For searches that only need the
        energy (``settle``); their best is then run in full."""
        d, beams, body = self.data, self.world.beams, self.world.body
        x, vx = float(d.qpos[X]), float(d.qvel[X])
        theta, omega = d.qpos[BEAMS], d.qvel[BEAMS]
        front = beams.hinge_x + beams.length * math.sin(float(np.max(theta))) + beams.thickness
        if d.ncon or vx <= 0.0 or x - body.a <= front or np.any(omega > 1e-9):
            return False
        arrival = d.time + max(0.0, TRAVERSED_X - x) / vx
        settle_s = 0.0 if np.all(np.abs(theta) < UPRIGHT) else SETTLE_S
        return arrival + settle_s <= self.config.time_limit_s and vx * STUCK_WINDOW > STUCK_ADVANCE

    def energy_by_phase(self) -> dict[str, float]:
        """Total eq 8 energy (mJ) per protocol phase; see :class:`sim.result.Energy`."""
        total = sum(self.energy)
        contact = self.energy_marks.get("contact", total)
        control = self.energy_marks.get("control")
        phases = {"approach": contact}
        if control is None:
            phases["traversal"] = total - contact
        else:
            phases["sensing_and_delay"] = control - contact
            phases["traversal"] = total - control
        return {k: 1e3 * v for k, v in phases.items()}

    def run(self) -> tuple[str, str]:
        d, m, hooks = self.data, self.model, self.hooks
        realtime = self.config.pace == "realtime"
        wall0 = time.perf_counter()
        no_contact = np.zeros((2, 2, 3))
        no_contact[:, 1] = np.nan
        power = (0.0, 0.0, 0.0)
        forces = no_contact
        for tick in range(self.max_ticks + 1):
            t = d.time
            in_contact = d.ncon > 0
            if in_contact and self.first_contact_t is None:
                self.first_contact_t = t
                self.sensor.start(t)
                self.energy_marks["contact"] = sum(self.energy)
            if "control" not in self.energy_marks and self.strategy.control_start() is not None:
                self.energy_marks["control"] = sum(self.energy)
            recording = tick % self.record_every == 0
            sensing = self.sensor.due(t)
            if recording or sensing:
                forces = world_contact_forces(self.world, d) if in_contact else no_contact
                if sensing:
                    self.sensor.add(
                        t, forces[0, 0] + forces[1, 0], d.qpos[BODY], d.qpos[BEAMS], d.qvel[BEAMS]
                    )
            if recording:
                frame = self.record(power, forces)
                if frame and hooks.frame is not None:
                    hooks.frame(frame)
            if tick % CHECK_EVERY == 0:
                reason = self.diverged()
                if reason:
                    return "failed", reason
                end = self.finished()
                if end:
                    return end
            if tick % HOOK_EVERY == 0:
                if hooks.cancelled is not None and hooks.cancelled():
                    raise RunCancelled(f"cancelled at t = {t:.2f} s")
                if hooks.progress is not None:
                    hooks.progress(t, traversal_fraction(float(d.qpos[X])))
                if realtime:
                    lag = t - (time.perf_counter() - wall0)
                    if lag > 0:
                        time.sleep(lag)
                    elif lag < -MAX_REALTIME_LAG:  # fell behind (a stall): go on at real time
                        wall0 -= lag  # from here, rather than race through to catch up

            if tick == self.max_ticks:
                break
            cmd = self.strategy.control(self.observe())
            if self.settle:
                self.idle = (
                    cmd.x_velocity is None
                    and cmd.x_force == 0.0
                    and cmd.roll_torque == 0.0
                    and cmd.pitch_torque == 0.0
                )
            self.actuate(cmd, t)
            mujoco.mj_step(m, d, SUBSTEPS)
            power = self.account()
        x = float(d.qpos[X])
        return "stuck", f"time limit {self.config.time_limit_s:g} s reached at X = {x:.3f} m"


def run_strategy(
    config: RunConfig,
    strategy: Strategy,
    *,
    world: World,
    hooks: RunHooks | None = None,
    wall_start: float | None = None,
    start: LoopStart | None = None,
    settle: bool = False,
) -> RunResult:
    """Run ``strategy`` through the loop on ``world`` (built from ``config``) and return the
    result; its ``wall_s`` counts from ``wall_start`` (a ``time.perf_counter()``, default now).
    ``start`` starts from a sensed state instead of the protocol's (:class:`LoopStart`);
    ``settle`` ends a run as traversed once it coasts clear of the beams with nothing left to
    pay (:meth:`Loop.coasting_clear`), for searches that need only the energy.
    Raises :class:`RunCancelled` when ``hooks.cancelled()`` turns true; a diverging simulation
    does not raise but ends with outcome ``failed`` and the reason."""
    validate(config)
    hooks = hooks or RunHooks()
    wall_start = time.perf_counter() if wall_start is None else wall_start
    rng = np.random.default_rng(config.seed)
    oscillation = Oscillation.from_config(config.oscillation, rng)
    loop = Loop(world, config, strategy, oscillation, hooks, start, settle)
    outcome, reason = loop.run()
    report = strategy.report()
    return RunResult(
        config=config.to_dict(),
        versions=versions(),
        outcome=outcome,
        reason=reason,
        energy=Energy(
            x_mj=1e3 * loop.energy[0],
            roll_mj=1e3 * loop.energy[1],
            pitch_mj=1e3 * loop.energy[2],
            by_phase_mj=loop.energy_by_phase(),
        ),
        series=loop.recorder.arrays(),
        wall_s=time.perf_counter() - wall_start,
        sim_time_s=float(loop.data.time),
        first_contact_s=loop.first_contact_t,
        estimate=report.estimate,
        classification=report.classification,
        mode=report.mode,
        plan=report.plan,
        extras=report.extras,
    )
