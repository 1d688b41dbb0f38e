"""The result of one run and its JSON form (docs/api.md)."""

from __future__ import annotations

import gzip
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas

SCHEMA_VERSION = 2  # 2: beam fields (per-beam series past beam 2, ``rows``, energy by row)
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
AXES = ("x", "y", "z")


def beam_series(n_beams: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The series of a world's beams past the first two (a field's later rows), scalars and
    vectors, numbered as the beams are (``sim.world``): theta3_rad, omega3_rad_s, ...,
    contact3_point_m, contact3_force_n, ..."""
    extra = range(3, n_beams + 1)
    scalars = tuple(n for i in extra for n in (f"theta{i}_rad", f"omega{i}_rad_s"))
    vectors = tuple(n for i in extra for n in (f"contact{i}_point_m", f"contact{i}_force_n"))
    return scalars, vectors


def series_names(n_beams: int = 2) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Every series of a run in a world of ``n_beams`` beams: (scalars, vectors)."""
    scalars, vectors = beam_series(n_beams)
    return SERIES_SCALARS + scalars, SERIES_VECTORS + vectors


def n_beams_of(series: dict[str, Any]) -> int:
    """How many beams a result's series describe (2 for the paper's, 2 per row for fields)."""
    n = 2
    while f"theta{n + 1}_rad" in series:
        n += 1
    return n


# The unit each series name ends in (longest suffix first), for exports that name units apart.
UNIT_SUFFIXES = (
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_rad", "rad"),
    ("_nm", "N m"),
    ("_mj", "mJ"),
    ("_s", "s"),
    ("_m", "m"),
    ("_n", "N"),
    ("_w", "W"),
)


def series_unit(name: str) -> str:
    """The unit a series name ends in: ``"pitch_rate_rad_s"`` -> ``"rad/s"``."""
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    raise ValueError(f"series name {name!r} ends in no known unit")


def vector_column(name: str, axis: str) -> str:
    """The flat column of one axis of a vector series, the axis before the unit:
    ``("force_total_n", "x")`` -> ``"force_total_x_n"``."""
    stem, unit = name.rsplit("_", 1)
    return f"{stem}_{axis}_{unit}"


def flat_series(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Series as columns of equal length (N,): scalars as they are, each (N, 3) vector as three
    columns (:func:`vector_column`), in the order of SERIES_SCALARS then SERIES_VECTORS."""
    out = {name: series[name] for name in SERIES_SCALARS if name in series}
    for name in SERIES_VECTORS:
        if name in series:
            for i, axis in enumerate(AXES):
                out[vector_column(name, axis)] = series[name][:, i]
    return out


@dataclass(frozen=True)
class Energy:
    """Eq 8 per actuator, mJ. ``by_phase_mj``: the total split at the protocol's marks, in order:
    ``approach`` (start to first contact), ``sensing_and_delay`` (first contact to control start,
    strategies with a control start only), ``traversal`` (the rest; a run without contact is all
    approach); in a field, each phase summed over the rows. ``by_row_mj``: the total split at
    the rows' starts (``sim.field.row_at``), one entry per row."""

    x_mj: float
    roll_mj: float
    pitch_mj: float
    by_phase_mj: dict[str, float] | None = None
    by_row_mj: list[float] | None = None

    @property
    def total_mj(self) -> float:
        return self.x_mj + self.roll_mj + self.pitch_mj

    def to_dict(self) -> dict[str, Any]:
        return {
            "total_mj": self.total_mj,
            "by_actuator_mj": {"x": self.x_mj, "roll": self.roll_mj, "pitch": self.pitch_mj},
            "by_phase_mj": self.by_phase_mj,
            "by_row_mj": self.by_row_mj,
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
    rows: list[dict[str, Any]] | None = None  # per row: its beams, energy, mode, estimate, plan
    run_id: str | None = None  # set by the service: the job it was run for
    created_at: str | None = None  # ISO 8601 UTC, when the service accepted the run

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
            "rows": 1 if self.rows is None else len(self.rows),
            "row_modes": None if self.rows is None else [r.get("mode") for r in self.rows],
        }

    def to_json(self) -> dict[str, Any]:
        return {
            "schema_version": SCHEMA_VERSION,
            "run_id": self.run_id,
            "created_at": self.created_at,
            "config": self.config,
            "versions": self.versions,
            "outcome": self.outcome,
            "reason": self.reason,
            "energy": self.energy.to_dict(),
            "estimate": self.estimate,
            "classification": self.classification,
            "mode": self.mode,
            "plan": self.plan,
            "rows": self.rows,
            "summary": self.summary(),
            "extras": self.extras,
            "series": {name: _jsonable(arr) for name, arr in self.series.items()},
            "wall_s": self.wall_s,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunResult:
        """The inverse of :meth:`to_json` (JSON nulls in the series back to NaN); reads every
        schema version up to SCHEMA_VERSION (a missing run_id or created_at is None)."""
        version = data.get("schema_version")
        if not isinstance(version, int) or not 1 <= version <= SCHEMA_VERSION:
            raise ValueError(
                f"not a beamsense result of schema 1..{SCHEMA_VERSION}: "
                f"schema_version = {version!r}"
            )
        energy = data["energy"]
        by_actuator = energy["by_actuator_mj"]
        summary = data.get("summary") or {}
        return cls(
            config=data["config"],
            versions=data.get("versions") or {},
            outcome=data["outcome"],
            reason=data["reason"],
            energy=Energy(
                x_mj=by_actuator["x"],
                roll_mj=by_actuator["roll"],
                pitch_mj=by_actuator["pitch"],
                by_phase_mj=energy.get("by_phase_mj"),
                by_row_mj=energy.get("by_row_mj"),
            ),
            series={k: np.array(v, dtype=float) for k, v in data["series"].items()},
            wall_s=data["wall_s"],
            sim_time_s=summary.get("sim_time_s", float("nan")),
            first_contact_s=summary.get("first_contact_s"),
            estimate=data.get("estimate"),
            classification=data.get("classification"),
            mode=data.get("mode"),
            plan=data.get("plan"),
            extras=data.get("extras") or {},
            rows=data.get("rows"),
            run_id=data.get("run_id"),
            created_at=data.get("created_at"),
        )

    def columns(self) -> dict[str, np.ndarray]:
        """The series as flat (N,) columns (:func:`flat_series`): what CSV and ``to_dataframe``
        hold."""
        return flat_series(self.series)

    def to_dataframe(self) -> pandas.DataFrame:
        """The series as a pandas DataFrame, one row per sample and one column per
        :meth:`columns` entry (units in the names). Needs pandas (``pip install
        'beamsense[pandas]'``)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError(
                "RunResult.to_dataframe needs pandas: pip install 'beamsense[pandas]'"
            ) from e
        return pd.DataFrame(self.columns())


def load_result(path: str | Path) -> RunResult:
    """A result file as the API serves it or ``beamsense run --json`` writes it (``.json``, or
    gzip-compressed ``.json.gz``) -> :class:`RunResult`."""
    raw = Path(path).read_bytes()
    if raw[:2] == b"\x1f\x8b":  # gzip's magic number
        raw = gzip.decompress(raw)
    return RunResult.from_json(json.loads(raw))


def _jsonable(arr: np.ndarray) -> list:
    """Arrays to nested lists, with NaN as null (JSON has no NaN)."""
    a = np.asarray(arr, dtype=float)
    out = np.round(a, 7).astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()
