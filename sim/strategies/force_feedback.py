"""Force feedback (paper sections 2.4-2.7): sense, estimate, plan, then track with eq 7.

Phases, measured from the first contact t_c:
1. until t_c: feedforward pushing (v_X held, roll and pitch passive);
2. sensing: the total contact force at 40 Hz for T_s, i.e. floor(T_s rate) + 1 samples from t_c
   on. With ``sensing.adaptive`` (default), if a beam has not been pushed in that window (in
   contact and deflected > 0.5 deg; lateral oscillation can keep one side off, or let it only
   touch), sensing goes on, sample by sample, until it has been or control starts; the time
   actually used is reported. The paper's fixed window is ``adaptive=False``. With Y assumed 0
   (``position_error="y_zero"``) the contact rule accepts a 5 mm gap for every beam. Then eq 5 gives k-hat (``planner.estimation``);
3. until t_s = t_c + Delta_t (the sensorimotor delay): still pushing, as the paper's robot does;
4. at t_s: the PE landscape with k-hat, A* from the current state (``planner.astar``) and the
   reference q_d(t) at constant forward speed. With ``control.plan_damping`` (default) the edge
   costs add, to the rise in E, the beams' damping at the reference's pace and M v^2 per step
   back in X: on the quasi-static cost, near the critical stiffness, rolling in place, pushing
   the beams half over while rolling and a 60 mm back-off all tie (their peak is the same roll),
   and A* took the latter two, costing ~31 mJ at k = 0.02 against ~21 for rolling in place;
5. tracking with eq 7, u = F_ext(q) - K_p (q - q_d), q = (X, alpha, beta): F_ext is the actuator
   effort that balances the *modelled* external load (beams' contact force from the physics model
   with k-hat, eqs 3-4, and gravity on the bottom-heavy body); the feedback is a PD on roll and
   pitch with K_p = ``control.kp`` (the paper's 0.1 N m/rad by default) and critical damping
   K_d = 2 sqrt(K_p I), plus the reference's angular acceleration fed forward through the joint
   inertia, and the X velocity servo (v_X, position term toward X_d). Limits as the world sets
   them (|F_X| <= 1 N, |tau| <= 0.1 N m).
   The planner is quasi-static: its roll-mode paths start by rolling in place while the beams are
   still pressed. The reference (``planner.reference.plan_reference``) times the path by arc
   length: X steps at v_X, orientation steps with X_d holding, at ``control.turn_rate_deg_s``
   (runs of in-place turns below 10 deg are folded into the next X step: stopping and restarting
   the body for every 2 deg step costs (1/2) M v^2 each time), and bounds its roll and pitch
   rates by that turn rate, rounding the corners (``planner.reference.rate_limited``).
   Rotating while moving on at v_X instead (torque-limited, the roll takes ~1 s) keeps pushing
   stiff beams: ~50 mJ against ~29 for rolling in place, measured before the rate bound and the
   acceleration feed-forward (rolling in place now costs 21.5 mJ).
After the path's end, the reference holds level and v_X until the run ends.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.contact import DEFAULT_RULE, ContactRule, contact_model
from planner.estimation import Estimate, estimate
from planner.params import FORWARD_SPEED, BeamParams, BodyParams, Geometry
from sim.config import ControlConfig, RunConfig
from sim.sensing import Observation, sensing_samples
from sim.strategies.base import (
    PUSH,
    Command,
    attitude_torques,
    gravity_torques,
)

ENGAGED_THETA = math.radians(1.0)  # a beam deflected more than this counts as engaged at t_s
MIN_TURN_IN_PLACE = math.radians(10.0)  # shorter in-place turns are taken while moving on
MODEL_EVERY = 5  # control ticks between evaluations of the contact model for F_ext (100 Hz)


def plan_pace(control: ControlConfig) -> tuple[float, float] | None:
    """The pace (v_X m/s, turn rate rad/s) the planner prices the beams' damping and back-offs
    at, or None for the paper's quasi-static cost (``control.plan_damping`` false)."""
    if not control.plan_damping:
        return None
    return (FORWARD_SPEED, math.radians(control.turn_rate_deg_s))


def warm_caches() -> list[str]:
    """Build, into the planner's cache directory, what a force-feedback run with the default
    geometry reads on first use: the geometry grid and the critical stiffness on both costs
    (quasi-static and at the default pace), about 20 s cold. Returns what it holds."""
    from planner.cache import cached_critical_stiffness, cached_geometry_grid

    cached_geometry_grid()
    held = ["geometry grid"]
    for pace in (None, plan_pace(ControlConfig())):
        k0 = cached_critical_stiffness(pace=pace)
        held.append(f"k0 = {k0.numeric:.4f} N m/rad (pace {pace})")
    return held


@dataclass
class ForceFeedback:
    config: RunConfig
    body: BodyParams
    beams: BeamParams
    name: str = "force_feedback"
    estimate: Estimate | None = None
    estimate_t: float | None = None
    sensing_used_s: float | None = None
    plan: Any = None
    plan_wall_s: float | None = None
    reference: Any = None  # planner.reference.Reference once planned
    control_start_t: float | None = None
    _ticks: int = 0
    _tried_at: int = 0  # samples in the log at the last estimation attempt
    _f_ext: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _errors: list[tuple[float, float, float, float]] = field(default_factory=list)

    @property
    def samples_needed(self) -> int:
        return sensing_samples(self.config.sensing)

    # -- control -------------------------------------------------------------------------------
    def control(self, obs: Observation) -> Command:
        t_c = obs.first_contact_t
        if t_c is None:
            return PUSH
        if self.estimate is None:
            self._try_estimate(obs, final=False)
        t_s = t_c + self.config.control.sensorimotor_delay_s
        if obs.t < t_s - 1e-9:
            return PUSH
        if self.reference is None:
            if self.estimate is None:
                self._try_estimate(obs, final=True)
            self._plan(obs)
        return self._track(obs)

    def _try_estimate(self, obs: Observation, *, final: bool) -> None:
        log = obs.sensor
        n = len(log.t)
        if n == 0 or (not final and (n < self.samples_needed or n == self._tried_at)):
            return  # nothing new to learn from since the last try
        self._tried_at = n
        window = log.head()
        model = self._model(window["pose"], window["theta"], window["omega"])
        # A beam informs k only once it is in contact *and* visibly deflected: touching an
        # upright beam says nothing about its spring, and a few hundredths of a degree make k
        # hinge on noise (seen: k-hat at the 5 N m/rad bound).
        pushed = model.contact & (model.theta > self.rule.deflection_evidence)
        seen = pushed.any(axis=0)
        if self.config.sensing.adaptive and not seen.all() and not final:
            return  # keep sensing until both beams have been pushed (or control starts)
        rng = np.random.default_rng(self.config.seed)
        self.estimate = estimate(
            model.A, model.b, window["force"], method=self.config.estimator, rng=rng
        )
        self.estimate_t = obs.t
        self.sensing_used_s = float(log.t[-1] - log.t[0])

    @property
    def rule(self) -> ContactRule:
        """The contact rule of the physics model. With Y assumed 0 the model cannot place the
        body laterally better than the oscillation, so it accepts the deflected-beam gap for every
        beam (harmless for a beam that is not pushed: its column of A is -theta n / lever ~ 0)."""
        if self.config.sensing.position_error == "y_zero":
            loose = DEFAULT_RULE.deflected_tolerance
            return dataclasses.replace(DEFAULT_RULE, tolerance=loose)
        return DEFAULT_RULE

    def _model(self, pose: np.ndarray, theta: np.ndarray, omega: np.ndarray):
        return contact_model(
            pose,
            theta,
            omega,
            body=self.body,
            beams=self.beams,
            position_error=self.config.sensing.position_error,  # type: ignore[arg-type]
            rule=self.rule,
        )

    def _stiffness_hat(self) -> tuple[float, float]:
        """k-hat per beam; a beam never touched while sensing takes the other beam's value."""
        if self.estimate is None:
            return (float("nan"), float("nan"))
        k1, k2 = self.estimate.k1, self.estimate.k2
        if math.isnan(k1) and math.isnan(k2):
            return (float("nan"), float("nan"))
        if math.isnan(k1):
            k1 = k2
        if math.isnan(k2):
            k2 = k1
        return (k1, k2)

    def _plan(self, obs: Observation) -> None:
        from planner.astar import plan_path
        from planner.cache import cached_geometry_grid
        from planner.landscape import build_landscape
        from planner.reference import plan_reference

        t0 = time.perf_counter()
        k1, k2 = self._stiffness_hat()
        if math.isnan(k1):  # never sensed a beam: nothing to plan around, keep pushing forward
            k1 = k2 = 0.0
        geometry = Geometry(body=self.body, beams=self.beams)
        grid = cached_geometry_grid(geometry)
        landscape = build_landscape(grid, k1=max(k1, 0.0), k2=max(k2, 0.0))
        q = obs.q
        engaged = tuple(bool(th > ENGAGED_THETA) for th in obs.theta)
        x = float(np.clip(q[0], grid.grid.x[0], grid.grid.x[-1]))
        pace = plan_pace(self.config.control)
        self.plan = plan_path(
            landscape, x=x, alpha=float(q[3]), beta=float(q[4]), engaged=engaged, pace=pace
        )
        turn_rate = math.radians(self.config.control.turn_rate_deg_s)
        self.reference = plan_reference(
            self.plan,
            t_start=obs.t,
            x_start=float(q[0]),
            length_per_radian=FORWARD_SPEED / turn_rate,
            min_turn_in_place=MIN_TURN_IN_PLACE,
            max_turn_rate=turn_rate,
        )
        self.control_start_t = obs.t
        self.plan_wall_s = time.perf_counter() - t0

    def _lookup_critical_stiffness(self) -> float | None:
        """k0 of the cost the plan was made on, for the classification: reporting only (the plan
        already chose the mode), so it is looked up after the run, not at control start, where
        a cold cache (~8 s per cost) would stall a realtime run."""
        from planner.cache import cached_critical_stiffness

        geometry = Geometry(body=self.body, beams=self.beams)
        try:
            k0 = cached_critical_stiffness(geometry, pace=plan_pace(self.config.control))
        except ValueError:
            return None
        return k0.numeric

    def _external_load(self, obs: Observation) -> tuple[float, float, float]:
        """Modelled generalized external force on (X, roll, pitch): contact (eqs 3-4, k-hat)
        plus gravity on the CoM h_c below the centre."""
        q = obs.q
        k = self._stiffness_hat()
        model = self._model(q[None, :], obs.theta[None, :], obs.omega[None, :])
        force = model.force(k)[0]
        torque = model.torque(k)[0]
        alpha, beta = float(q[3]), float(q[4])
        pitch_axis = np.array([0.0, math.cos(alpha), math.sin(alpha)])
        g_roll, g_pitch = gravity_torques(self.body, alpha, beta)
        return (
            float(force[0]),
            float(torque[0]) + g_roll,
            float(torque @ pitch_axis) + g_pitch,
        )

    def _track(self, obs: Observation) -> Command:
        assert self.reference is not None
        if self._ticks % MODEL_EVERY == 0:
            self._f_ext = self._external_load(obs)
        self._ticks += 1
        h = 0.01  # the reference is piecewise linear on 5 ms samples: difference over two
        (x_d, a_d, b_d), (x_h, a_h, b_h), (_, a_l, b_l) = self.reference(
            np.array([obs.t, obs.t + h, obs.t - h])
        )
        ad_d, bd_d = (a_h - a_l) / (2 * h), (b_h - b_l) / (2 * h)
        add_d, bdd_d = (a_h - 2 * a_d + a_l) / h**2, (b_h - 2 * b_d + b_l) / h**2
        moving = FORWARD_SPEED if x_h > x_d + 1e-12 else 0.0
        q = obs.q
        fx, froll, fpitch = self._f_ext
        roll, pitch = attitude_torques(
            obs,
            body=self.body,
            kp=self.config.control.kp,
            target=(a_d, b_d),
            rate=(ad_d, bd_d),
            accel=(add_d, bdd_d),
            load=(froll, fpitch),
        )
        if self._ticks % 5 == 1:
            self._errors.append((obs.t, float(q[0] - x_d), float(q[3] - a_d), float(q[4] - b_d)))
        return Command(x_velocity=moving, x_force=-fx, roll_torque=roll, pitch_torque=pitch)

    def deliberate_pause(self, t: float) -> bool:
        """True during the reference's in-place turns (X_d holds)."""
        if self.reference is None:
            return False
        return bool(self.reference(t + 1e-3)[0] <= self.reference(t)[0] + 1e-12)

    # -- result --------------------------------------------------------------------------------
    def report(self) -> dict[str, Any]:
        k_true = (self.beams.k1, self.beams.k2)
        est = None
        classification = None
        if self.estimate is not None:
            est = self.estimate.as_dict()
            est["sensing_time_used_s"] = self.sensing_used_s
            est["estimated_at_s"] = self.estimate_t
            rel = self.estimate.relative_error(k_true)
            est["relative_error"] = [None if math.isnan(e) else float(e) for e in rel]
            k_crit = self._lookup_critical_stiffness()
            if k_crit is not None:
                khat = self._stiffness_hat()
                classification = {
                    f"beam{i + 1}": ("stiff" if khat[i] > k_crit else "flimsy")
                    for i in range(2)
                    if not math.isnan(khat[i])
                }
                classification["critical_stiffness"] = k_crit  # type: ignore[assignment]
        extras: dict[str, Any] = {
            "control_start_s": self.control_start_t,
            "plan_wall_s": self.plan_wall_s,
        }
        if self._errors:
            e = np.array(self._errors)
            extras["tracking_error"] = {
                "x_rms_m": float(np.sqrt(np.mean(e[:, 1] ** 2))),
                "roll_rms_deg": math.degrees(float(np.sqrt(np.mean(e[:, 2] ** 2)))),
                "pitch_rms_deg": math.degrees(float(np.sqrt(np.mean(e[:, 3] ** 2)))),
                "roll_max_deg": math.degrees(float(np.max(np.abs(e[:, 2])))),
                "pitch_max_deg": math.degrees(float(np.max(np.abs(e[:, 3])))),
            }
        return {
            "estimate": est,
            "classification": classification,
            "mode": None if self.plan is None else self.plan.mode,
            "plan": None if self.plan is None else self.plan.to_dict(),
            "extras": extras,
        }
