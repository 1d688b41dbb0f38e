"""The result of one run and its JSON form (docs/api.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

SCHEMA_VERSION = 1
OUTCOMES = ("traversed", "stuck", "failed")

# Names of the recorded time series, units in the names. Vectors are (N, 3) world-frame arrays.
SERIES_SCALARS = (
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "roll_rad",
    "pitch_rad",
    "vx_m_s",
    "roll_rate_rad_s",
    "pitch_rate_rad_s",
    "theta1_rad",
    "theta2_rad",
    "omega1_rad_s",
    "omega2_rad_s",
    "force_x_n",
    "torque_roll_nm",
    "torque_pitch_nm",
    "power_x_w",
    "power_roll_w",
    "power_pitch_w",
    "energy_mj",
    "contact_force_n",  # magnitude of the total contact force on the body
)
SERIES_VECTORS = (
    "force_total_n",  # total contact force on the body, world frame
    "contact1_point_m",  # NaN where beam 1 is not in contact
    "contact1_force_n",  # force of beam 1 on the body
    "contact2_point_m",
    "contact2_force_n",
)


@dataclass(frozen=True)
class Energy:
    """Eq 8 per actuator, mJ. ``by_phase_mj``: the total split at the protocol's marks, in order:
    ``approach`` (start to first contact), ``sensing_and_delay`` (first contact to control start,
    strategies with a control start only), ``traversal`` (the rest; a run without contact is all approach)."""

    x_mj: float
    roll_mj: float
    pitch_mj: float
    by_phase_mj: dict[str, float] | None = None

    @property
    def total_mj(self) -> float:
        return self.x_mj + self.roll_mj + self.pitch_mj

    def to_dict(self) -> dict[str, Any]:
        return {
            "total_mj": self.total_mj,
            "by_actuator_mj": {"x": self.x_mj, "roll": self.roll_mj, "pitch": self.pitch_mj},
            "by_phase_mj": self.by_phase_mj,
        }


@dataclass
class RunResult:
    """Everything one run produced. ``series`` maps SERIES_* names to numpy arrays."""

    config: dict[str, Any]
    versions: dict[str, str]
    outcome: str
    reason: str
    energy: Energy
    series: dict[str, np.ndarray]
    wall_s: float
    sim_time_s: float
    first_contact_s: float | None = None
    estimate: dict[str, Any] | None = None
    classification: dict[str, str] | None = None
    mode: str | None = None
    plan: dict[str, Any] | None = None
    extras: dict[str, Any] = field(default_factory=dict)  # strategy-specific figures

    def summary(self) -> dict[str, Any]:
        """Scalar figures for listings and filters."""
        s = self.series
        return {
            "outcome": self.outcome,
            "reason": self.reason,
            "energy_mj": self.energy.total_mj,
            "sim_time_s": self.sim_time_s,
            "wall_s": self.wall_s,
            "first_contact_s": self.first_contact_s,
            "peak_contact_force_n": float(np.max(s["contact_force_n"], initial=0.0)),
            # the beams' force against the direction of travel (the paper's "resistive force")
            "peak_resistive_force_n": float(np.max(-s["force_total_n"][:, 0], initial=0.0)),
            "pitch_min_deg": math.degrees(float(np.min(s["pitch_rad"], initial=0.0))),
            "pitch_max_deg": math.degrees(float(np.max(s["pitch_rad"], initial=0.0))),
            "roll_min_deg": math.degrees(float(np.min(s["roll_rad"], initial=0.0))),
            "roll_max_deg": math.degrees(float(np.max(s["roll_rad"], initial=0.0))),
            "final_x_m": float(s["x_m"][-1]) if len(s["x_m"]) else None,
            "mode": self.mode,
            "k1_hat": None if self.estimate is None else self.estimate.get("k1"),
            "k2_hat": None if self.estimate is None else self.estimate.get("k2"),
        }

    def to_json(self) -> dict[str, Any]:
        return {
            "schema_version": SCHEMA_VERSION,
            "config": self.config,
            "versions": self.versions,
            "outcome": self.outcome,
            "reason": self.reason,
            "energy": self.energy.to_dict(),
            "estimate": self.estimate,
            "classification": self.classification,
            "mode": self.mode,
            "plan": self.plan,
            "summary": self.summary(),
            "extras": self.extras,
            "series": {name: _jsonable(arr) for name, arr in self.series.items()},
            "wall_s": self.wall_s,
        }


def _jsonable(arr: np.ndarray) -> list:
    """Arrays to nested lists, with NaN as null (JSON has no NaN)."""
    a = np.asarray(arr, dtype=float)
    out = np.round(a, 7).astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()
