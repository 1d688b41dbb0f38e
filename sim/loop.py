"""The one run loop: every strategy runs through it, so all are compared on equal terms
(docs/architecture.md).

Per control tick (0.002 s): observe -> strategy.control -> actuate (+ oscillation servos) ->
mj_step x2 -> account energy (eq 8) -> sense/record -> check the end of the run.

In a beam field (``sim.field``) the loop keeps, per row, the first contact, the force log and the
energy's marks, and the strategy observes the current row only, in the row's frame: a field is
crossed as a sequence of one-row runs, each starting from the state the last one left.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from sim.config import RunConfig, validate
from sim.field import row_at
from sim.hooks import RunCancelled, RunHooks
from sim.oscillation import Oscillation, ServoTrack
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
from sim.result import Energy, RunResult, series_names
from sim.sensing import ForceLog, Observation
from sim.strategies.base import Command, Strategy, StrategyReport
from sim.versions import versions
from sim.world import (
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
    contact_forces,
    row_beams,
    servo_ctrl,
)

SUBSTEPS = round(CONTROL_DT / TIMESTEP)
MAX_PENETRATION = 0.005  # m; deeper means the contact solver has failed
MAX_SPEED = 50.0  # m/s or rad/s; faster means the integration has diverged
CHECK_EVERY = 25  # ticks between end-of-run checks (0.05 s)
HOOK_EVERY = 50  # ticks between progress/cancel hooks (0.1 s)
SETTLE_S = 3.0  # s a coasting run leaves pushed-over beams to come back upright (``settle``)
MAX_REALTIME_LAG = 0.5  # s a realtime run may fall behind the wall clock before it re-anchors
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


def _clamp(u: float, limit: float) -> float:
    """u within +-limit (NaN stays NaN, for the divergence check to see)."""
    return limit if u > limit else -limit if u < -limit else u


def traversal_fraction(x: float, last_hinge_x: float = 0.0) -> float:
    """How far body position ``x`` is along the run, from START_X (0) to TRAVERSED_X past the
    last row's hinges (1)."""
    end = last_hinge_x + TRAVERSED_X
    return min(1.0, max(0.0, (x - START_X) / (end - START_X)))


class _Recorder:
    """Preallocated series at ``record_hz``: one matrix of the scalar series and one of the
    vectors, their columns ordered as ``Loop.record`` writes them, so a sample is a few slice
    writes; the names map to views of their columns."""

    def __init__(self, capacity: int, n_beams: int):
        self.n = 0
        beams = range(1, n_beams + 1)
        scalars = (
            ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad")
            + tuple(f"theta{i}_rad" for i in beams)  # qpos
            + ("vx_m_s", "roll_rate_rad_s", "pitch_rate_rad_s")
            + tuple(f"omega{i}_rad_s" for i in beams)  # qvel[QD_INDEX]
            + ("force_x_n", "torque_roll_nm", "torque_pitch_nm")  # qfrc_actuator[EFFORT_INDEX]
            + ("power_x_w", "power_roll_w", "power_pitch_w", "energy_mj", "contact_force_n")
        )
        vectors = (
            ("force_total_n",)
            + tuple(f"contact{i}_force_n" for i in beams)
            + tuple(f"contact{i}_point_m" for i in beams)
        )
        names, vector_names = series_names(n_beams)
        if sorted(scalars) != sorted(names) or sorted(vectors) != sorted(vector_names):
            raise RuntimeError("the recorder's columns must be the result's series")
        self.matrix = np.full((capacity, len(scalars)), np.nan)
        self.vector_matrix = np.full((capacity, len(vectors), 3), np.nan)
        self.vector_rows = self.vector_matrix.reshape(capacity, 3 * len(vectors))  # a view
        columns = {name: self.matrix[:, j] for j, name in enumerate(scalars)}
        self.scalars = {name: columns[name] for name in names}  # in the result's order
        vector_columns = {name: self.vector_matrix[:, j] for j, name in enumerate(vectors)}
        self.vectors = {name: vector_columns[name] for name in vector_names}
        self.qd_index = (X, ROLL, PITCH, *range(5, 5 + n_beams))
        self.effort_index = (X, ROLL, PITCH)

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
    on. (A field's row strategy gives times on the row's clock: sim.strategies.field.)"""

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
        self.hinges = [r.hinge_x for r in world.rows]
        self.row = 0  # the row the body is at (sim.field.row_at)
        self.first_contact_t: float | None = None  # the current row's
        self.row_contact_t: list[float | None] = [None] * world.n_rows
        self.row_marks: list[dict[str, float]] = [{"start": 0.0}]  # per row: phase -> J
        self.row_start_t: list[float] = [0.0]  # s, when the body reached each row
        self.energy_marks = self.row_marks[0]  # the current row's: phase -> J when it began
        self.row_observed = True  # whether the strategy has been shown the current row
        self.sensors = [ForceLog(config.sensing.rate_hz) for _ in world.rows]
        self.sensor = self.sensors[0]
        self.beams = row_beams(0)
        self.record_every = round(CONTROL_RATE_HZ / config.record_hz)
        self.time_limit_s = config.time_limit_s * world.n_rows  # per row of beams
        ticks = math.ceil(self.time_limit_s / CONTROL_DT)
        self.max_ticks = ticks
        self.recorder = _Recorder(ticks // self.record_every + 2, world.n_beams)
        self.x_history: list[tuple[float, float]] = []
        self.x_servo = XServo(x_ref=START_X)
        self.force_limit = FORCE_LIMIT if world.limited else None
        self.z_feedforward = world.body.mass * -self.model.opt.gravity[2]
        # MjData arrays are views of fixed buffers: bind them once, off the per-tick path.
        d = self.data
        self.qpos, self.qvel, self.ctrl = d.qpos, d.qvel, d.ctrl
        self.qfrc_actuator = d.qfrc_actuator
        self.oscillating = oscillation.active
        self.servos = ServoTrack(  # references at the middle of the tick: see actuate
            oscillation,
            TIMESTEP,
            SUBSTEPS,
            CONTROL_DT / 2,
            centre_height=world.body.centre_height,
            feedforward=self.z_feedforward,
            gains=(YZ_KP, YZ_KV),
        )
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
            self.row_contact_t[0] = start.first_contact_t
            self.x_history = list(start.x_history)
            self.max_ticks = max(0, ticks - round(start.t / CONTROL_DT))

    # -- one tick -------------------------------------------------------------------------------
    def observe(self, t: float) -> Observation:
        """The strategy's view of the state at time ``t``, as floats of its own."""
        qpos, qvel = self.qpos.tolist(), self.qvel.tolist()
        row, beams = self.row, self.beams
        if row:
            qpos[X] -= self.hinges[row]  # the row's frame
        return Observation(  # positional: built every tick
            t,
            qpos[BODY],
            qvel[BODY],
            qpos[beams],
            qvel[beams],
            self.first_contact_t,
            self.sensor,
            row,
        )

    def next_row(self) -> None:
        """Move to the row the body has reached, if it is the next (``sim.field.row_at``)."""
        row = row_at(self.hinges, float(self.qpos[X]), self.row)
        if row == self.row:
            return
        self.row = row
        self.first_contact_t = None
        self.sensor = self.sensors[row]
        self.beams = row_beams(row)
        while len(self.row_marks) <= row:
            self.row_marks.append({"start": sum(self.energy)})
            self.row_start_t.append(float(self.data.time))
        self.energy_marks = self.row_marks[row]
        self.row_observed = False  # the strategy has not yet seen the row

    def actuate(self, cmd: Command, t: float) -> None:
        w, ctrl = self.world, self.ctrl
        fx = cmd.x_force
        if cmd.x_velocity is None:
            self.x_servo.x_ref = self.qpos.item(X)  # bumpless when the servo takes over again
        else:
            fx = self.x_servo.force(
                self.qpos.item(X), self.qvel.item(X), cmd.x_velocity, self.force_limit, fx
            )
        if self.force_limit is None:  # an unlimited world: nothing to clamp
            ctrl[w.act_x_motor] = fx
            ctrl[w.act_roll] = cmd.roll_torque
            ctrl[w.act_pitch] = cmd.pitch_torque
        else:
            ctrl[w.act_x_motor] = _clamp(fx, self.force_limit)
            ctrl[w.act_roll] = _clamp(cmd.roll_torque, TORQUE_LIMIT)
            ctrl[w.act_pitch] = _clamp(cmd.pitch_torque, TORQUE_LIMIT)
        if not self.oscillating:
            return
        # Oscillation references at the middle of the tick: the ripple of the held reference is
        # then symmetric (zero mean).
        ctrl[w.act_y], ctrl[w.act_z] = self.servos(t)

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

    def record(
        self,
        power: tuple[float, float, float],
        q: list[float],
        contact: tuple[list[float], list[float], list[float]],
    ) -> dict[str, Any]:
        """Write one sample: the state ``q`` (qpos as floats), ``power`` (eq 8's last tick) and
        ``contact`` (the total force on the body and the per-beam forces and points, flat)."""
        d, r = self.data, self.recorder
        i = r.row()
        v, f = self.qvel.tolist(), self.qfrc_actuator.tolist()
        total, forces, points = contact
        tx, ty, tz = total
        r.matrix[i] = [
            d.time,
            *q,
            *[v[k] for k in r.qd_index],
            *[f[k] for k in r.effort_index],
            *power,
            1e3 * sum(self.energy),
            math.sqrt(tx * tx + ty * ty + tz * tz),
        ]
        r.vector_rows[i] = total + forces + points
        if self.hooks.frame is None:
            return {}
        s, vs = r.scalars, r.vectors
        frame: dict[str, Any] = {k: float(a[i]) for k, a in s.items()}
        frame.update(
            {k: [None if math.isnan(x) else float(x) for x in a[i]] for k, a in vs.items()}
        )
        return frame

    # -- end of run ----------------------------------------------------------------------------
    def diverged(self) -> str | None:
        d = self.data
        q, v = self.qpos.tolist(), self.qvel.tolist()
        if not (all(map(math.isfinite, q)) and all(map(math.isfinite, v))):
            return "simulation diverged: non-finite state"
        if max(map(abs, v)) > MAX_SPEED:
            return f"simulation diverged: speed above {MAX_SPEED} (m/s or rad/s)"
        if d.warning.number[_BADQACC] > 0:
            return "simulation diverged: MuJoCo reported bad accelerations"
        if d.ncon:
            for dist in d.contact.dist.tolist():
                if -dist > MAX_PENETRATION:
                    return (
                        f"simulation diverged: penetration {-1e3 * dist:.1f} mm > "
                        f"{1e3 * MAX_PENETRATION} mm"
                    )
        return None

    def finished(self) -> tuple[str, str] | None:
        d = self.data
        t, x = d.time, float(d.qpos[X])
        theta = d.qpos[5:]
        if x >= self.hinges[-1] + TRAVERSED_X and d.ncon == 0 and np.all(np.abs(theta) < UPRIGHT):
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
        d, beams, body = self.data, self.world.rows[-1], self.world.body
        if self.row + 1 < self.world.n_rows:
            return False
        x, vx = float(d.qpos[X]), float(d.qvel[X])
        theta, omega = d.qpos[self.beams], d.qvel[self.beams]
        front = beams.hinge_x + beams.length * math.sin(float(np.max(theta))) + beams.thickness
        if d.ncon or vx <= 0.0 or x - body.a <= front or np.any(omega > 1e-9):
            return False
        arrival = d.time + max(0.0, beams.hinge_x + TRAVERSED_X - x) / vx
        settle_s = 0.0 if np.all(np.abs(theta) < UPRIGHT) else SETTLE_S
        return arrival + settle_s <= self.time_limit_s and vx * STUCK_WINDOW > STUCK_ADVANCE

    def energy_by_phase(self) -> dict[str, float]:
        """Total eq 8 energy (mJ) per protocol phase, summed over the rows; see
        :class:`sim.result.Energy`."""
        phases: dict[str, float] = {}
        for row in self.energy_by_row():
            for k, v in row["by_phase_mj"].items():
                phases[k] = phases.get(k, 0.0) + v
        if "sensing_and_delay" in phases:  # in protocol order
            phases = {k: phases.get(k, 0.0) for k in ("approach", "sensing_and_delay", "traversal")}
        return phases

    def energy_by_row(self) -> list[dict[str, Any]]:
        """Per row reached: its eq 8 energy (mJ), from its start to the next row's, and that
        split into the protocol's phases."""
        out = []
        total = sum(self.energy)
        for r, marks in enumerate(self.row_marks):
            end = self.row_marks[r + 1]["start"] if r + 1 < len(self.row_marks) else total
            start = marks["start"]
            contact = marks.get("contact", end)
            control = marks.get("control")
            phases = {"approach": contact - start}
            if control is None:
                phases["traversal"] = end - contact
            else:
                phases["sensing_and_delay"] = control - contact
                phases["traversal"] = end - control
            out.append(
                {
                    "energy_mj": 1e3 * (end - start),
                    "by_phase_mj": {k: 1e3 * v for k, v in phases.items()},
                }
            )
        return out

    def sample(
        self, t: float, recording: bool, sensing: bool, in_contact: bool, power: tuple
    ) -> None:
        """The contact forces, for the force log (``sensing``, in the row's frame) and the
        recorded series (``recording``) of this tick."""
        d, n_beams = self.data, self.world.n_beams
        q = self.qpos.tolist()
        if in_contact:
            forces, points = contact_forces(self.world, d)
            total = forces[:3]
            for j in range(3, 3 * n_beams, 3):  # beam by beam, as numpy sums them
                total[0] += forces[j]
                total[1] += forces[j + 1]
                total[2] += forces[j + 2]
            contact = (total, forces, points)
        else:
            contact = ([0.0, 0.0, 0.0], [0.0] * (3 * n_beams), [math.nan] * (3 * n_beams))
        if sensing:
            pose = q[:5]
            pose[X] -= self.hinges[self.row]  # the row's frame
            v, beams = self.qvel.tolist(), self.beams
            self.sensor.add(t, contact[0], pose, q[beams], v[beams])
        if recording:
            frame = self.record(power, q, contact)
            if frame and self.hooks.frame is not None:
                self.hooks.frame(frame)

    def run(self) -> tuple[str, str]:
        d, m, hooks = self.data, self.model, self.hooks
        realtime = self.config.pace == "realtime"
        wall0 = time.perf_counter()
        field = self.world.n_rows > 1
        last_hinge = self.hinges[-1]
        power = (0.0, 0.0, 0.0)
        strategy, constant = self.strategy, self.strategy.constant
        record_every, max_ticks, settle = self.record_every, self.max_ticks, self.settle
        actuate, account, step = self.actuate, self.account, mujoco.mj_step
        for tick in range(max_ticks + 1):
            t = d.time
            if field:
                self.next_row()
            in_contact = d.ncon > 0
            if in_contact and self.first_contact_t is None:
                self.first_contact_t = t
                self.row_contact_t[self.row] = t
                self.sensor.start(t)
                self.energy_marks["contact"] = sum(self.energy)
            if (
                self.row_observed
                and "control" not in self.energy_marks
                and strategy.control_start() is not None
            ):
                self.energy_marks["control"] = sum(self.energy)
            recording = tick % record_every == 0
            sensing = self.sensor.due(t)
            if recording or sensing:
                self.sample(t, recording, sensing, in_contact, power)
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
                    hooks.progress(t, traversal_fraction(float(d.qpos[X]), last_hinge))
                if realtime:
                    lag = t - (time.perf_counter() - wall0)
                    if lag > 0:
                        time.sleep(lag)
                    elif lag < -MAX_REALTIME_LAG:  # fell behind (a stall): go on at real time
                        wall0 -= lag  # from here, rather than race through to catch up

            if tick == max_ticks:
                break
            cmd = constant if constant is not None else strategy.control(self.observe(t))
            self.row_observed = True
            if settle:
                self.idle = (
                    cmd.x_velocity is None
                    and cmd.x_force == 0.0
                    and cmd.roll_torque == 0.0
                    and cmd.pitch_torque == 0.0
                )
            actuate(cmd, t)
            step(m, d, SUBSTEPS)
            power = account()
        x = float(d.qpos[X])
        return "stuck", f"time limit {self.time_limit_s:g} s reached at X = {x:.3f} m"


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
    by_row = loop.energy_by_row()
    row_reports = report.rows or [report]
    rows = []
    for r, beams in enumerate(loop.world.rows):
        inner = row_reports[r] if r < len(row_reports) else StrategyReport()
        rows.append(
            {
                "index": r,
                "hinge_x_m": beams.hinge_x,
                "offset_y_m": beams.offset_y,
                "gap_m": beams.gap,
                "k1": beams.k1,
                "k2": beams.k2,
                "reached": r < len(by_row),
                "start_s": loop.row_start_t[r] if r < len(by_row) else None,
                **(by_row[r] if r < len(by_row) else {"energy_mj": 0.0, "by_phase_mj": {}}),
                "first_contact_s": loop.row_contact_t[r],
                "mode": inner.mode,
                "estimate": inner.estimate,
                "classification": inner.classification,
                "plan": inner.plan,
                "extras": inner.extras,
            }
        )
    field = loop.world.n_rows > 1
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
            by_row_mj=[row["energy_mj"] for row in rows],
        ),
        series=loop.recorder.arrays(),
        wall_s=time.perf_counter() - wall_start,
        sim_time_s=float(loop.data.time),
        first_contact_s=loop.row_contact_t[0],
        estimate=None if field else report.estimate,
        classification=None if field else report.classification,
        mode=report.mode,
        plan=None if field else report.plan,
        extras=report.extras,
        rows=rows,
    )
