"""The MuJoCo world: the ellipsoidal robot with 5 DOF, rows of two hinged spring beams, actuators.

Built from the frozen parameters in :mod:`planner.params` and a :class:`sim.config.RunConfig`.

Degrees of freedom (qpos indices): slide X, Y, Z (world frame, absolute coordinates of the body's
geometric centre), hinge roll about world X, hinge pitch about the body y axis (MuJoCo applies a
body's joints in order, so R = Rx(roll) Ry(pitch)), then the beams' deflections theta_i: beams
2r + 1 (left) and 2r + 2 (right) are row r's (``sim.field``); one row is the paper's two beams.

Actuators:
- ``x_motor``: the propulsive force F_X on X. The loop computes it each control tick, either from
  the X velocity servo (:class:`XServo`) or directly (eq 7), and clamps it to |F_X| <= 1 N when
  limits apply; the joint's actuatorfrcrange is a backstop. (A MuJoCo velocity actuator would be
  integrated implicitly, and its clamp then does not bound the force actually applied, so eq 8
  would be summed over forces that never acted.) F_X is constant over the tick, so eq 8's
  sampled power F_X v_X is exact.
- ``y_servo``, ``z_servo``: stiff servos holding Y = 0 and Z = H_o plus the oscillations; the Z one
  carries the body's weight through a feed-forward term. They do no accounted work (eq 8).
- ``roll_motor``, ``pitch_motor``: torque motors, clamped to |tau| <= 0.1 N m when limits apply
  (by the loop; actuatorfrcrange as a backstop).

Contact: only body-beam pairs, frictionless (condim 1). The paper's material (E = 1e6 Pa,
nu = 0.1, CoR = 0) gives a Hertz contact whose secant stiffness at 1.5 N for a contact radius of
~2 cm is ~2.4e3 N/m; we use a linear spring of ``contact.stiffness_n_per_m`` (default 3e3 N/m,
critically damped for CoR = 0). MuJoCo's soft contact with impedance d and direct solref
(-K, -B) has static stiffness K / (d (1 - d) A), with A the constraint's inverse inertia; we take A
at the reference contact (the beam's rear face at the body's centre height H_o), so the stiffness
is exact there and scales as A_ref / A elsewhere (a contact near the beam's top, on its lighter
lever, is somewhat softer).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from planner.params import GRAVITY, BeamParams, BodyParams
from sim.config import RunConfig
from sim.field import field_rows
from sim.protocol import CONTROL_DT, FORCE_LIMIT, START_X, TIMESTEP, TORQUE_LIMIT

IMPEDANCE = 0.9  # d of the contact's soft constraint (solimp dmin = dmax)

# Servo gains (N/m, N s/m). X: explicit at the 2 ms tick (kv T / M = 0.4); a 1.5 N load lags
# 0.75 mm in position and nothing in speed. Y, Z: MuJoCo actuators, damping integrated implicitly.
X_KP, X_KV = 2000.0, 200.0
YZ_KP, YZ_KV = 2.0e4, 300.0

# Generalised coordinates, in the order the MJCF declares the joints (checked by build_world):
# the body's pose q = (X, Y, Z, roll, pitch), then the beams' deflections (theta1, theta2, ...).
X, Y, Z, ROLL, PITCH = range(5)
BODY = slice(0, 5)
BEAMS = slice(5, 7)  # the first row's beams (the only ones of a one-row world)
JOINTS = ("x", "y", "z", "roll", "pitch", "theta1", "theta2")  # a one-row world's


def row_beams(row: int) -> slice:
    """qpos/qvel indices of row ``row``'s two beams."""
    return slice(5 + 2 * row, 7 + 2 * row)


@dataclass(frozen=True)
class World:
    """A compiled model with the ids the loop needs, resolved once."""

    model: mujoco.MjModel
    body: BodyParams
    beams: BeamParams  # the first row's (world frame)
    limited: bool
    body_geom: int
    beam_geoms: tuple[int, ...]  # every beam's, in the order of qpos
    beam_bodies: tuple[int, ...]
    act_x_motor: int
    act_y: int
    act_z: int
    act_roll: int
    act_pitch: int
    rows: tuple[BeamParams, ...] = ()  # every row's beams, world frame (hinge_x set)

    def new_data(self) -> mujoco.MjData:
        """State at the run's start: level body at rest at X0, beams upright."""
        data = mujoco.MjData(self.model)
        data.qpos[X] = START_X
        data.qpos[Z] = self.body.centre_height
        mujoco.mj_forward(self.model, data)
        return data

    @property
    def n_beams(self) -> int:
        return len(self.beam_geoms)

    @property
    def n_rows(self) -> int:
        return len(self.rows)


def body_rates(data: mujoco.MjData) -> np.ndarray:
    """(5,) view: the rates of :func:`body_pose`."""
    return data.qvel[BODY]


def beam_angles(data: mujoco.MjData) -> np.ndarray:
    """(2,) view: theta1, theta2 (rad, >= 0 tips a beam forward)."""
    return data.qpos[BEAMS]


def beam_params(config: RunConfig) -> BeamParams:
    """The first row's beams (world frame)."""
    return field_rows(config)[0]


def contact_solref(
    stiffness: float, damping_ratio: float, body: BodyParams, beams: BeamParams
) -> tuple[float, float]:
    """Direct solref (-K, -B) giving ``stiffness`` N/m at the reference contact (module doc)."""
    hinge_inertia = beams.mass * (beams.length**2 / 3 + beams.thickness**2 / 12)
    inv_inertia = 1 / body.mass + body.centre_height**2 / hinge_inertia
    k = stiffness * IMPEDANCE * (1 - IMPEDANCE) * inv_inertia
    b = 2 * damping_ratio * math.sqrt(k)
    return -k, -b


def build_mjcf(config: RunConfig, body: BodyParams | None = None) -> str:
    """MJCF text of the world for ``config`` (all angles in radians)."""
    body = body or BodyParams()
    rows = field_rows(config)
    limited = force_limited(config)
    K, B = contact_solref(
        config.contact.stiffness_n_per_m, config.contact.damping_ratio, body, rows[0]
    )
    ix, iy, iz = body.inertia
    fl = f'actuatorfrclimited="true" actuatorfrcrange="{-FORCE_LIMIT} {FORCE_LIMIT}"'
    tl = f'actuatorfrclimited="true" actuatorfrcrange="{-TORQUE_LIMIT} {TORQUE_LIMIT}"'
    x_lim = fl if limited else ""
    t_lim = tl if limited else ""
    beam_xml, pair_xml = [], []
    for r, beams in enumerate(rows):
        h, w, L = beams.thickness, beams.width, beams.length
        for side in (1, 2):
            i = 2 * r + side
            y = beams.centre_y(side)
            k = beams.k1 if side == 1 else beams.k2
            beam_xml.append(f"""
    <body name="beam{i}" pos="{beams.hinge_x} {y} 0">
      <joint name="theta{i}" type="hinge" axis="0 1 0" stiffness="{k}" springref="0"
             damping="{beams.damping}" limited="true" range="0 {math.pi / 2}"/>
      <geom name="beam{i}" type="box" size="{h / 2} {w / 2} {L / 2}" pos="0 0 {L / 2}"
            mass="{beams.mass}" rgba="0.35 0.7 0.3 1"/>
    </body>""")
            pair_xml.append(f"""
    <pair geom1="body" geom2="beam{i}" condim="1" solref="{K} {B}"
          solimp="{IMPEDANCE} {IMPEDANCE} 0.001 0.5 2"/>""")
    ground = max(1.0, rows[-1].hinge_x + 1.0)
    return f"""<mujoco model="beamsense">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast" gravity="0 0 {-GRAVITY}"/>
  <default>
    <geom contype="0" conaffinity="0" condim="1"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="{ground:g} 1 0.01" rgba="0.8 0.8 0.8 1"/>
    <body name="robot" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" {x_lim}/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="roll" type="hinge" axis="1 0 0" {t_lim}/>
      <joint name="pitch" type="hinge" axis="0 1 0" {t_lim}/>
      <geom name="body" type="ellipsoid" size="{body.a} {body.b} {body.c}" mass="0"
            rgba="0.85 0.5 0.2 1"/>
      <inertial pos="0 0 {-body.com_offset}" mass="{body.mass}" diaginertia="{ix} {iy} {iz}"/>
    </body>{"".join(beam_xml)}
  </worldbody>
  <contact>{"".join(pair_xml)}
  </contact>
  <actuator>
    <motor name="x_motor" joint="x" gear="1"/>
    <general name="y_servo" joint="y" biastype="affine" gainprm="{YZ_KP}" biasprm="0 {-YZ_KP} {-YZ_KV}"/>
    <general name="z_servo" joint="z" biastype="affine" gainprm="{YZ_KP}" biasprm="0 {-YZ_KP} {-YZ_KV}"/>
    <motor name="roll_motor" joint="roll" gear="1"/>
    <motor name="pitch_motor" joint="pitch" gear="1"/>
  </actuator>
</mujoco>
"""


def force_limited(config: RunConfig) -> bool:
    """Whether the force/torque limits apply: push is unlimited by definition, push_limited always
    limited, avoid and force_feedback as ``control.limits`` says."""
    if config.strategy == "push":
        return False
    if config.strategy == "push_limited":
        return True
    return config.control.limits


@functools.lru_cache(maxsize=64)
def compiled_model(mjcf: str) -> mujoco.MjModel:
    """The compiled model of ``mjcf``, kept per process: a worker or a reproduction runs many
    configs that differ only in what the MJCF does not hold (strategy, control, seed). Shared by
    every world built from the same text, so it must never be modified; each run steps its own
    ``MjData``."""
    return mujoco.MjModel.from_xml_string(mjcf)


def build_world(config: RunConfig, body: BodyParams | None = None) -> World:
    body = body or BodyParams()
    model = compiled_model(build_mjcf(config, body))
    name = mujoco.mj_name2id
    J = mujoco.mjtObj.mjOBJ_JOINT
    rows = field_rows(config)
    beams = tuple(f"beam{i}" for i in range(1, 2 * len(rows) + 1))
    joints = JOINTS[:5] + tuple(f"theta{i}" for i in range(1, len(beams) + 1))
    adr = [int(model.jnt_qposadr[name(model, J, j)]) for j in joints]
    if adr != list(range(len(joints))) or model.nq != len(joints):
        raise RuntimeError(f"joints {joints} must be qpos 0.. in order, got addresses {adr}")
    G, A, B = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_BODY
    return World(
        model=model,
        body=body,
        beams=rows[0],
        rows=rows,
        limited=force_limited(config),
        body_geom=name(model, G, "body"),
        beam_geoms=tuple(name(model, G, b) for b in beams),
        beam_bodies=tuple(name(model, B, b) for b in beams),
        act_x_motor=name(model, A, "x_motor"),
        act_y=name(model, A, "y_servo"),
        act_z=name(model, A, "z_servo"),
        act_roll=name(model, A, "roll_motor"),
        act_pitch=name(model, A, "pitch_motor"),
    )


@dataclass
class XServo:
    """X propulsion as a velocity servo with a position term plus a feed-forward force:
    F = ff + kp (x_ref - x) + kv (v_ref - v), x_ref advancing at v_ref, the total clamped to
    +-limit. The clamp applies to the sum, so a feed-forward that balances a modelled load never
    takes away the servo's authority to brake. While the force is clamped, x_ref is held back
    (anti-windup) so a body stuck in front of stiff beams does not build up a huge position
    error."""

    x_ref: float
    kp: float = X_KP
    kv: float = X_KV

    def force(
        self, x: float, v: float, v_ref: float, limit: float | None, feedforward: float = 0.0
    ) -> float:
        self.x_ref += v_ref * CONTROL_DT
        f = feedforward + self.kp * (self.x_ref - x) + self.kv * (v_ref - v)
        if limit is not None and abs(f) > limit:
            f = math.copysign(limit, f)
            # The position error that would just saturate; the error only ever shrinks toward
            # it. (Moving x_ref *ahead* while braking, to cancel the velocity term, would turn a
            # hard stop into a creep forward.) An overshoot while braking at the limit is thereby
            # forgotten, not pulled back: the body holds where it stopped, within a millimetre.
            e_sat = (f - feedforward - self.kv * (v_ref - v)) / self.kp
            e = min(max(self.x_ref - x, min(0.0, e_sat)), max(0.0, e_sat))
            self.x_ref = x + e
        return f


def servo_ctrl(target: Any, velocity: Any, kp: float, kv: float, feedforward: float = 0.0) -> Any:
    """ctrl for a general PD actuator (gain kp, bias -kp q - kv qdot) giving
    kp (target - q) + kv (velocity - qdot) + feedforward; of floats, or elementwise of arrays
    (``sim.oscillation.ServoTrack`` works a run's ticks out ahead with it)."""
    return target + (kv * velocity + feedforward) / kp


def contact_forces(world: World, data: mujoco.MjData) -> tuple[list[float], list[float]]:
    """Per-beam contact force ON THE BODY and contact point, world frame, as flat lists of
    floats: ``forces[3 j : 3 j + 3]`` (N) and ``points[3 j : 3 j + 3]`` (m, NaN without contact)
    of beam j. Read from MuJoCo's contact arrays at once and summed in Python floats: with a
    row's one or two contacts, small numpy operations per contact would cost more than the
    physics tick they are sampled in."""
    n_beams = world.n_beams
    forces = [0.0] * (3 * n_beams)
    points = [math.nan] * (3 * n_beams)
    n = data.ncon
    if n:
        con = data.contact
        geom1, geom2 = con.geom1.tolist(), con.geom2.tolist()
        frames, pos = con.frame.tolist(), con.pos.tolist()
        body, beams, model = world.body_geom, world.beam_geoms, world.model
        wrench = np.zeros(6)
        for i in range(n):
            g1, g2 = geom1[i], geom2[i]
            if g1 == body:
                j, sign = 3 * beams.index(g2), -1.0
            elif g2 == body:
                j, sign = 3 * beams.index(g1), 1.0
            else:
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            # Contact frame rows: normal first; the force is in the contact frame, on geom2 from
            # geom1 along the normal (normal points from geom1 to geom2): world = frame^T f.
            f0, f1, f2 = wrench.tolist()[:3]
            r = frames[i]
            forces[j] += sign * (r[0] * f0 + r[3] * f1 + r[6] * f2)
            forces[j + 1] += sign * (r[1] * f0 + r[4] * f1 + r[7] * f2)
            forces[j + 2] += sign * (r[2] * f0 + r[5] * f1 + r[8] * f2)
            points[j : j + 3] = pos[i]
    return forces, points


def world_contact_forces(world: World, data: mujoco.MjData) -> np.ndarray:
    """:func:`contact_forces` as one array (n_beams, 2, 3): [beam][0] force (N), [beam][1]
    point (m, NaN without contact)."""
    forces, points = contact_forces(world, data)
    return np.array((forces, points)).reshape(2, world.n_beams, 3).transpose(1, 0, 2)
