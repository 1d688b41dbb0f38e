"""Force feedback's sensing phase (paper section 2.4; docs/estimation.md): from the force log the
run loop keeps since first contact, estimate k1 and k2 with eq 5.

The paper's window is floor(T_s rate) + 1 samples from first contact (``sensing.adaptive``
false). The adaptive window (default) goes on past it, sample by sample, until each beam has been
pushed (in contact and deflected beyond the contact rule's evidence angle), or until control
starts: touching an upright beam says nothing about its spring, and a barely deflected one makes
k hinge on noise.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from planner.contact import (
    DEFAULT_RULE,
    ContactModel,
    ContactRule,
    PositionError,
    SampleContact,
    contact_model,
    sample_contact,
)
from planner.estimation import Estimate, Method, estimate
from planner.params import BeamParams, BodyParams
from sim.config import RunConfig
from sim.sensing import ForceLog, sensing_samples


@dataclass
class StiffnessSensing:
    """Eq 5 on the sensed window; ``estimate`` is set once the window is complete."""

    config: RunConfig
    body: BodyParams
    beams: BeamParams
    estimate: Estimate | None = None
    estimated_at: float | None = None  # s, simulated time of the estimate
    used_s: float | None = None  # s of force log the estimate used
    _tried_at: int = 0  # samples in the log at the last attempt

    @property
    def samples_needed(self) -> int:
        return sensing_samples(self.config.sensing)

    @property
    def position_error(self) -> PositionError:
        return "y_zero" if self.config.sensing.position_error == "y_zero" else "none"

    @property
    def rule(self) -> ContactRule:
        """The physics model's contact rule. With Y assumed 0 the model cannot place the body
        laterally better than the oscillation, so it accepts the deflected-beam gap for every
        beam (harmless for a beam that is not pushed: its column of A is -theta n / lever ~ 0)."""
        if self.position_error == "y_zero":
            return dataclasses.replace(DEFAULT_RULE, tolerance=DEFAULT_RULE.deflected_tolerance)
        return DEFAULT_RULE

    def model(self, pose: np.ndarray, theta: np.ndarray, omega: np.ndarray) -> ContactModel:
        """The affine contact model (eqs 3-4) of sensed samples: pose (N, 5), theta, omega (N, 2)."""
        return contact_model(
            pose,
            theta,
            omega,
            body=self.body,
            beams=self.beams,
            position_error=self.position_error,
            rule=self.rule,
        )

    @functools.cached_property
    def sample_contact(self) -> SampleContact:
        """The same model's force and torque on the body of one sample at a stiffness k, as a
        callable ``(pose, theta, omega, k) -> ContactLoad`` with the model's parameters bound
        once, for a controller that asks it for one sample at a time."""
        return sample_contact(self.body, self.beams, self.position_error, self.rule)

    def update(self, log: ForceLog, t: float, *, final: bool) -> None:
        """Estimate from ``log`` once its window is complete (module docstring); ``final`` at
        control start takes whatever has been sensed."""
        if self.estimate is not None:
            return
        n = len(log.t)
        if n == 0 or (not final and (n < self.samples_needed or n == self._tried_at)):
            return  # nothing new to learn from since the last try
        self._tried_at = n
        window = log.head()
        model = self.model(window["pose"], window["theta"], window["omega"])
        pushed = model.contact & (model.theta > self.rule.deflection_evidence)
        if self.config.sensing.adaptive and not pushed.any(axis=0).all() and not final:
            return
        method: Method = "nelder_mead" if self.config.estimator == "nelder_mead" else "direct"
        rng = np.random.default_rng(self.config.seed)
        self.estimate = estimate(model.A, model.b, window["force"], method=method, rng=rng)
        self.estimated_at = t
        self.used_s = float(log.t[-1] - log.t[0])

    def stiffness_hat(self) -> tuple[float, float]:
        """k-hat per beam; a beam never touched while sensing takes the other beam's value
        (NaN for both before an estimate, or when neither was seen)."""
        if self.estimate is None:
            return (math.nan, math.nan)
        k1, k2 = self.estimate.k1, self.estimate.k2
        if math.isnan(k1):
            k1 = k2
        if math.isnan(k2):
            k2 = k1
        return (k1, k2)
