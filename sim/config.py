"""Run configuration: one frozen dataclass tree shared by the CLI, the service, sweeps and studies.

The JSON shape (docs/api.md) maps 1:1 onto these dataclasses; every field is optional and
defaults to the paper's value. Each field carries its help text (and, where it differs from the
field's name, its CLI flag); ``BOUNDS``, ``CHOICES`` and ``UNITS`` are the single tables of bounds,
choices and units. :func:`config_fields` walks the tree, and the API's pydantic schema, the CLI's
flags and the error messages are all generated from it, so they cannot drift.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from planner.params import FORWARD_SPEED
from sim.protocol import CONTROL_RATE_HZ, MAX_ROWS, ROW_SPACING_MIN

STRATEGIES = ("push", "push_limited", "avoid", "force_feedback", "optimal")
ESTIMATORS = ("direct", "nelder_mead")
POSITION_ERRORS = ("none", "y_zero")
PACES = ("fast", "realtime")
OPTIMAL_PROBLEMS = ("free", "after_sensing")
TRACKERS = ("eq7", "refined")


def param(default: Any, help: str, *, flag: str | None = None) -> Any:
    """A config field with its help text and, where the field's own name is not used, its CLI
    flag (without the dashes). A boolean's flag is a switch to the other value."""
    return field(default=default, metadata={"help": help, "flag": flag})


@dataclass(frozen=True)
class BeamsConfig:
    k1: float = param(0.2, "stiffness of beam 1 (left, +Y)")
    k2: float = param(0.2, "stiffness of beam 2 (right, -Y)")
    damping: float = param(0.01, "the beams' torsion damping c_d")
    gap: float = param(0.138, "gap d between the beams' inner edges")
    offset_y: float = param(
        0.0, "lateral offset of the gap's centre from the robot's path (+Y left)", flag="offset-y"
    )


@dataclass(frozen=True)
class RowConfig:
    """One row of a beam field (sim.field): a pair of beams like the ``beams`` section's, and
    the distance from its hinges to the next row's."""

    k1: float = param(0.2, "stiffness of the row's left beam (+Y)")
    k2: float = param(0.2, "stiffness of the row's right beam (-Y)")
    gap: float = param(0.138, "gap between the row's beams' inner edges")
    offset_y: float = param(0.0, "lateral offset of the row's gap centre (+Y left)")
    spacing: float = param(0.45, "from this row's hinges to the next row's (unused on the last)")


@dataclass(frozen=True)
class FieldConfig:
    """A field of beam rows (sim.field, docs/model.md#beam-fields): explicit ``rows``, or
    ``count`` rows drawn with each beam's k log-uniform in [k_min, k_max] from ``seed``, at the
    ``beams`` section's gap, ``spacing`` apart. Neither: the ``beams`` section is the one row."""

    rows: tuple[RowConfig, ...] = field(
        default=(),
        metadata={
            "help": "explicit rows, a JSON list of row objects (k1, k2, gap, offset_y, spacing)",
            "flag": "field",
            "item": RowConfig,
        },
    )
    count: int = param(0, "rows to draw at random (0: none)", flag="field-rows")
    k_min: float = param(0.005, "least stiffness a drawn beam may have", flag="field-k-min")
    k_max: float = param(1.0, "greatest stiffness a drawn beam may have", flag="field-k-max")
    spacing: float = param(0.45, "hinge-to-hinge distance of drawn rows", flag="field-spacing")
    seed: int = param(0, "seed of the drawn rows' stiffness", flag="field-seed")


@dataclass(frozen=True)
class OscillationConfig:
    lateral_amplitude_mm: float = param(
        0.0, "amplitude A of the lateral triangle wave", flag="amplitude-mm"
    )
    frequency_hz: float = param(2.0, "f: the triangle's frequency; the vertical sines' j f / 50")
    vertical: bool = param(False, "add the vertical sum of 30 seeded sines (U(-0.5, 0.5) mm)")


@dataclass(frozen=True)
class SensingConfig:
    sensing_time_s: float = param(
        0.1, "T_s, the sensing window after first contact", flag="sensing-time"
    )
    rate_hz: float = param(40.0, "force sampling rate")
    position_error: str = param("none", "position sensing: exact, or Y assumed 0 (y_zero)")
    adaptive: bool = param(
        True,
        "force_feedback: past T_s, keep sensing until each beam has been pushed; the switch "
        "estimates from exactly floor(T_s rate) + 1 samples (the paper's protocol)",
        flag="fixed-window",
    )


@dataclass(frozen=True)
class ControlConfig:
    sensorimotor_delay_s: float = param(
        0.32, "Delta_t, from first contact to control start", flag="delay"
    )
    kp: float = param(0.1, "eq 7's gain K_p on roll and pitch")
    limits: bool = param(
        True,
        "|F_X| <= 1 N, |tau_roll|, |tau_pitch| <= 0.1 N m (avoid, force_feedback); the switch "
        "lifts them",
        flag="no-limits",
    )
    turn_rate_deg_s: float = param(
        30.0, "force_feedback: rate of the reference's in-place turns", flag="turn-rate"
    )
    tracker: str = param(
        "refined",
        "force_feedback: from control start, eq7 tracks the A* plan (the paper's controller); "
        "refined first searches, in a model with the estimated k, for a cheaper way through",
    )
    refine_budget: int = param(
        64, "force_feedback: simulated traversals the refinement may spend at control start"
    )
    plan_damping: bool = param(
        True,
        "force_feedback: plan with the beams' damping at the reference's pace and a price on "
        "backing off; the switch plans on the rise in potential energy alone (the paper's cost)",
        flag="quasi-static-plan",
    )


def plan_pace(control: ControlConfig) -> tuple[float, float] | None:
    """The pace (v_X m/s, turn rate rad/s) force feedback's planner prices the beams' damping and
    back-offs at, or None for the paper's quasi-static cost (``control.plan_damping`` false).
    Here, beside the config it reads, so the warm-up can ask it without importing a strategy."""
    if not control.plan_damping:
        return None
    return (FORWARD_SPEED, math.radians(control.turn_rate_deg_s))


@dataclass(frozen=True)
class ContactConfig:
    """Body-beam contact: a linear spring-damper mapped from the paper's material (sim.world)."""

    stiffness_n_per_m: float = param(
        3000.0, "body-beam contact stiffness", flag="contact-stiffness"
    )
    damping_ratio: float = param(
        1.0, "body-beam contact damping ratio (1: critical, CoR = 0)", flag="contact-damping-ratio"
    )


@dataclass(frozen=True)
class OptimalConfig:
    """The trajectory optimiser behind the ``optimal`` strategy (sim.optimal, docs/optimal.md)."""

    problem: str = param(
        "free",
        "free: known k from rest, the least any strategy could spend; after_sensing: force "
        "feedback's protocol (push until first contact + Delta_t), free from control start",
        flag="optimal-problem",
    )
    budget: int = param(
        240, "the optimiser's budget, in simulated traversals", flag="optimal-budget"
    )


@dataclass(frozen=True)
class RunConfig:
    strategy: str = param("force_feedback", "the strategy to run")
    beams: BeamsConfig = field(default_factory=BeamsConfig)
    oscillation: OscillationConfig = field(default_factory=OscillationConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    optimal: OptimalConfig = field(default_factory=OptimalConfig)
    field: FieldConfig = dataclasses.field(default_factory=FieldConfig)
    estimator: str = param("direct", "eq 5's solver: direct (convex) or nelder_mead (the paper's)")
    seed: int = param(0, "seed of the oscillation and of the estimator's random starts")
    pace: str = param("fast", "fast, or realtime (wall-clock pace, streamed to the viewer)")
    time_limit_s: float = param(
        20.0, "the run ends stuck at this simulated time, per row of beams", flag="time-limit"
    )
    record_hz: float = param(
        100.0, "time-series sampling rate of the result; divides the control rate"
    )

    def to_dict(self) -> dict[str, Any]:
        """The JSON shape: sections as dicts, lists (``field.rows``) as lists."""
        return dataclasses.asdict(self, dict_factory=_json_dict)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> RunConfig:
        """Build and validate a config from its JSON shape; unknown keys are errors."""
        config = _build(cls, data or {}, "")
        validate(config)
        return config

    def replace(self, **changes: Any) -> RunConfig:
        """A validated copy with changes: a field by name (``strategy="push"``), a section by a
        mapping of some of its fields or by a section object (``beams={"k1": 0.5}``,
        ``beams=BeamsConfig(k1=0.5)``), or a dotted path (``**{"beams.k1": 0.5}``)."""
        data = self.to_dict()
        for path, value in changes.items():
            _set(data, path, value)
        return RunConfig.from_dict(data)


def row_count(field: dict[str, Any]) -> int:
    """How many rows of beams a ``field`` section (its JSON shape) makes: its explicit rows, its
    drawn rows, or the ``beams`` section's one row (sim.field)."""
    return len(field.get("rows") or ()) or int(field.get("count") or 0) or 1


def run_time_limit(data: dict[str, Any]) -> float:
    """The simulated time a run of a (validated) config's JSON shape ends stuck at:
    ``time_limit_s`` per row of beams."""
    return float(data["time_limit_s"]) * row_count(data.get("field") or {})


def _json_dict(items: list[tuple[str, Any]]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in items}


def _set(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` (dotted) in the config's JSON shape; a mapping merges into a section."""
    node = data
    *parents, leaf = path.split(".")
    for p in parents:
        if not isinstance(node.get(p), dict):
            raise ConfigError(path, f"unknown section {p!r}; valid: {sorted(node)}")
        node = node[p]
    if leaf not in node:
        raise ConfigError(path, f"unknown field; valid: {sorted(node)}")
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(node[leaf], dict) and isinstance(value, dict):
        for name, v in value.items():
            _set(data, f"{path}.{name}", v)
    else:
        node[leaf] = value


class ConfigError(ValueError):
    """A config field is missing a bound, has the wrong type or is unknown."""

    def __init__(self, field_path: str, message: str):
        super().__init__(f"{field_path}: {message}")
        self.field = field_path
        self.message = message


# field path -> (low, high, inclusive-low); the single source of numeric bounds.
BOUNDS: dict[str, tuple[float, float]] = {
    "beams.k1": (0.001, 5.0),
    "beams.k2": (0.001, 5.0),
    "beams.damping": (0.0, 1.0),
    "beams.gap": (0.05, 0.3),
    "beams.offset_y": (-0.03, 0.03),
    "field.rows.k1": (0.001, 5.0),
    "field.rows.k2": (0.001, 5.0),
    "field.rows.gap": (0.05, 0.3),
    "field.rows.offset_y": (-0.03, 0.03),
    "field.rows.spacing": (ROW_SPACING_MIN, 2.0),
    "field.count": (0, MAX_ROWS),
    "field.k_min": (0.001, 5.0),
    "field.k_max": (0.001, 5.0),
    "field.spacing": (ROW_SPACING_MIN, 2.0),
    "field.seed": (0, 2**31 - 1),
    "oscillation.lateral_amplitude_mm": (0.0, 10.0),
    "oscillation.frequency_hz": (0.1, 20.0),
    "sensing.sensing_time_s": (0.025, 1.0),
    "sensing.rate_hz": (10.0, 500.0),
    "control.sensorimotor_delay_s": (0.025, 2.0),
    "control.kp": (0.0, 1.0e4),
    "control.turn_rate_deg_s": (1.0, 720.0),
    "contact.stiffness_n_per_m": (500.0, 1.0e5),
    "contact.damping_ratio": (0.0, 5.0),
    "optimal.budget": (16, 20000),
    "control.refine_budget": (0, 2000),
    "seed": (0, 2**31 - 1),
    "time_limit_s": (1.0, 60.0),
    "record_hz": (10.0, 500.0),
}
CHOICES: dict[str, tuple[str, ...]] = {
    "strategy": STRATEGIES,
    "estimator": ESTIMATORS,
    "sensing.position_error": POSITION_ERRORS,
    "pace": PACES,
    "optimal.problem": OPTIMAL_PROBLEMS,
    "control.tracker": TRACKERS,
}
UNITS: dict[str, str] = {
    "beams.k1": "N m/rad",
    "beams.k2": "N m/rad",
    "beams.damping": "N m s/rad",
    "beams.gap": "m",
    "beams.offset_y": "m",
    "field.rows.k1": "N m/rad",
    "field.rows.k2": "N m/rad",
    "field.rows.gap": "m",
    "field.rows.offset_y": "m",
    "field.rows.spacing": "m",
    "field.count": "rows",
    "field.k_min": "N m/rad",
    "field.k_max": "N m/rad",
    "field.spacing": "m",
    "oscillation.lateral_amplitude_mm": "mm",
    "oscillation.frequency_hz": "Hz",
    "sensing.sensing_time_s": "s",
    "sensing.rate_hz": "Hz",
    "control.sensorimotor_delay_s": "s",
    "control.kp": "N m/rad",
    "control.turn_rate_deg_s": "deg/s",
    "contact.stiffness_n_per_m": "N/m",
    "contact.damping_ratio": "1",
    "optimal.budget": "runs",
    "control.refine_budget": "runs",
    "time_limit_s": "s",
    "record_hz": "Hz",
}


@dataclass(frozen=True)
class ConfigField:
    """One settable leaf of the config tree, with what the API, the CLI and errors say of it."""

    path: str  # dotted, e.g. "beams.k1"
    default: Any
    help: str
    flag: str  # CLI flag without the dashes

    @property
    def bounds(self) -> tuple[float, float] | None:
        return BOUNDS.get(self.path)

    @property
    def unit(self) -> str:
        return UNITS.get(self.path, "")

    @property
    def choices(self) -> tuple[str, ...] | None:
        return CHOICES.get(self.path)


def config_fields(cls: type = RunConfig, prefix: str = "") -> list[ConfigField]:
    """Every leaf field of the config tree (depth first, in declaration order)."""
    out: list[ConfigField] = []
    for f in dataclasses.fields(cls):
        path = prefix + f.name
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(default):
            out += config_fields(type(default), f"{path}.")
            continue
        flag = f.metadata.get("flag") or f.name.replace("_", "-")
        out.append(ConfigField(path=path, default=default, help=f.metadata["help"], flag=flag))
    return out


def _build(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(
            prefix.rstrip(".") or "config", f"expected an object, got {type(data).__name__}"
        )
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        path = f"{prefix}{unknown[0]}"
        raise ConfigError(path, f"unknown field; valid: {sorted(fields)}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        f = fields[name]
        path = f"{prefix}{name}"
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(default):
            kwargs[name] = _build(type(default), value, f"{path}.")
        elif "item" in f.metadata:
            kwargs[name] = _build_list(f.metadata["item"], value, path)
        else:
            kwargs[name] = _coerce(value, default, path)
    return cls(**kwargs)


def _build_list(item: type, data: Any, path: str) -> tuple[Any, ...]:
    """A list of ``item`` sections (JSON objects), at most MAX_ROWS of them."""
    if isinstance(data, tuple):
        data = list(data)
    if not isinstance(data, list):
        raise ConfigError(path, f"expected a list, got {type(data).__name__}")
    if len(data) > MAX_ROWS:
        raise ConfigError(path, f"at most {MAX_ROWS} rows, got {len(data)}")
    return tuple(
        x if isinstance(x, item) else _build(item, x, f"{path}[{i}].") for i, x in enumerate(data)
    )


def _coerce(value: Any, default: Any, path: str) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(path, f"expected true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, float) and value.is_integer():
            return int(value)  # JSON's integers include 338.0 (JSON Schema agrees)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, f"expected an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(path, f"expected a number, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(path, f"expected a string, got {value!r}")
        return value
    raise ConfigError(path, f"unsupported value {value!r}")


def _get(config: RunConfig, path: str) -> Any:
    node: Any = config
    for part in path.split("."):
        node = getattr(node, part)
    return node


# A run records at most what one row's longest run at the highest rate does: a field's rows
# share it (time_limit_s is per row), so its result is no larger than a one-row run's can be.
MAX_SAMPLES = round(BOUNDS["time_limit_s"][1] * BOUNDS["record_hz"][1])
ROW_PREFIX = "field.rows."  # BOUNDS' entries for each row of field.rows


def _check_bound(where: str, value: Any, path: str) -> None:
    low, high = BOUNDS[path]
    if not math.isfinite(value):
        raise ConfigError(where, f"must be a finite number, got {value!r}")
    if not low <= value <= high:
        unit = UNITS.get(path, "")
        raise ConfigError(where, f"must be in [{low}, {high}] {unit}, got {value!r}".strip())


def validate(config: RunConfig) -> None:
    """Raise :class:`ConfigError` naming the first field out of its bounds or choices."""
    for path in BOUNDS:
        if path.startswith(ROW_PREFIX):
            leaf = path[len(ROW_PREFIX) :]
            for i, row in enumerate(config.field.rows):
                _check_bound(f"field.rows[{i}].{leaf}", getattr(row, leaf), path)
        else:
            _check_bound(path, _get(config, path), path)
    for path, choices in CHOICES.items():
        value = _get(config, path)
        if value not in choices:
            raise ConfigError(path, f"must be one of {list(choices)}, got {value!r}")
    ticks = CONTROL_RATE_HZ / config.record_hz
    if abs(ticks - round(ticks)) > 1e-9:
        raise ConfigError(
            "record_hz",
            f"must divide the {CONTROL_RATE_HZ:g} Hz control rate, got {config.record_hz!r}",
        )
    if config.control.sensorimotor_delay_s < config.sensing.sensing_time_s:
        raise ConfigError(
            "control.sensorimotor_delay_s",
            f"must be >= sensing.sensing_time_s={config.sensing.sensing_time_s}, "
            f"got {config.control.sensorimotor_delay_s!r}",
        )
    f = config.field
    if f.rows and f.count:
        raise ConfigError("field.count", f"must be 0 with explicit field.rows, got {f.count!r}")
    if f.k_min > f.k_max:
        raise ConfigError("field.k_min", f"must be <= field.k_max={f.k_max}, got {f.k_min!r}")
    rows = row_count({"rows": f.rows, "count": f.count})
    samples = config.time_limit_s * rows * config.record_hz
    if samples > MAX_SAMPLES + 1e-6:
        raise ConfigError(
            "time_limit_s",
            f"time_limit_s x rows x record_hz must be <= {MAX_SAMPLES} samples "
            f"(one row's most, {BOUNDS['time_limit_s'][1]:g} s at {BOUNDS['record_hz'][1]:g} Hz), "
            f"got {config.time_limit_s!r} s x {rows} x {config.record_hz!r} Hz",
        )
