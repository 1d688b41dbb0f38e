"""Run configuration: one frozen dataclass tree shared by the CLI, the service, sweeps and studies.

The JSON shape (docs/api.md) maps 1:1 onto these dataclasses; every field is optional and
defaults to the paper's value. ``BOUNDS`` is the single table of numeric bounds: the CLI validates
with it here and the API's pydantic schemas are generated from it, so the two cannot drift.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from sim.protocol import CONTROL_RATE_HZ

STRATEGIES = ("push", "push_limited", "avoid", "force_feedback")
ESTIMATORS = ("direct", "nelder_mead")
POSITION_ERRORS = ("none", "y_zero")
PACES = ("fast", "realtime")


@dataclass(frozen=True)
class BeamsConfig:
    k1: float = 0.2  # N m/rad, left beam (+Y)
    k2: float = 0.2  # N m/rad, right beam (-Y)
    damping: float = 0.01  # N m s/rad
    gap: float = 0.138  # m, between inner edges


@dataclass(frozen=True)
class OscillationConfig:
    lateral_amplitude_mm: float = 0.0  # triangle wave amplitude A
    frequency_hz: float = 2.0  # f: triangle frequency; vertical sines at j f / 50
    vertical: bool = False  # sum of 30 seeded sines, amplitudes U(-0.5, 0.5) mm


@dataclass(frozen=True)
class SensingConfig:
    sensing_time_s: float = 0.1  # T_s
    rate_hz: float = 40.0  # force sampling rate
    position_error: str = "none"  # "none" | "y_zero"
    # force_feedback: past T_s, keep sensing until each beam has been pushed (deflected > 0.5
    # deg); false keeps the paper's fixed window of floor(T_s rate) + 1 samples
    adaptive: bool = True


@dataclass(frozen=True)
class ControlConfig:
    sensorimotor_delay_s: float = 0.32  # Delta_t, from first contact to control start
    kp: float = 0.1  # eq 7 gain as printed; see the force-feedback strategy for the gains used
    limits: bool = True  # |F_X| <= 1 N, |tau_roll|, |tau_pitch| <= 0.1 N m for limited strategies
    # force_feedback: rate of the reference's in-place turns (X_d holds while it turns)
    turn_rate_deg_s: float = 30.0
    # force_feedback: plan with the beams' damping at the reference's pace as well as the rise in
    # E; false plans on the paper's cost, the rise in E alone
    plan_damping: bool = True


@dataclass(frozen=True)
class ContactConfig:
    """Body-beam contact: linear spring-damper mapped from the paper's material (sim.world)."""

    stiffness_n_per_m: float = 3000.0
    damping_ratio: float = 1.0  # CoR = 0 -> critically damped


@dataclass(frozen=True)
class RunConfig:
    strategy: str = "force_feedback"
    beams: BeamsConfig = field(default_factory=BeamsConfig)
    oscillation: OscillationConfig = field(default_factory=OscillationConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    estimator: str = "direct"
    seed: int = 0
    pace: str = "fast"
    time_limit_s: float = 20.0
    record_hz: float = 100.0  # time-series sampling rate in the result; divides the control rate

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> RunConfig:
        """Build and validate a config from its JSON shape; unknown keys are errors."""
        config = _build(cls, data or {}, "")
        validate(config)
        return config

    def replace(self, **changes: Any) -> RunConfig:
        """A copy with dotted-path changes, e.g. ``replace(**{"beams.k1": 0.5})``."""
        data = self.to_dict()
        for path, value in changes.items():
            node = data
            *parents, leaf = path.split(".")
            for p in parents:
                node = node[p]
            if leaf not in node:
                raise ConfigError(path, f"unknown field; valid: {sorted(node)}")
            node[leaf] = value
        return RunConfig.from_dict(data)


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
    "oscillation.lateral_amplitude_mm": (0.0, 10.0),
    "oscillation.frequency_hz": (0.1, 20.0),
    "sensing.sensing_time_s": (0.025, 1.0),
    "sensing.rate_hz": (10.0, 500.0),
    "control.sensorimotor_delay_s": (0.025, 2.0),
    "control.kp": (0.0, 1.0e4),
    "control.turn_rate_deg_s": (1.0, 720.0),
    "contact.stiffness_n_per_m": (500.0, 1.0e5),
    "contact.damping_ratio": (0.0, 5.0),
    "seed": (0, 2**31 - 1),
    "time_limit_s": (1.0, 60.0),
    "record_hz": (10.0, 500.0),
}
CHOICES: dict[str, tuple[str, ...]] = {
    "strategy": STRATEGIES,
    "estimator": ESTIMATORS,
    "sensing.position_error": POSITION_ERRORS,
    "pace": PACES,
}
UNITS: dict[str, str] = {
    "beams.k1": "N m/rad",
    "beams.k2": "N m/rad",
    "beams.damping": "N m s/rad",
    "beams.gap": "m",
    "oscillation.lateral_amplitude_mm": "mm",
    "oscillation.frequency_hz": "Hz",
    "sensing.sensing_time_s": "s",
    "sensing.rate_hz": "Hz",
    "control.sensorimotor_delay_s": "s",
    "control.kp": "N m/rad",
    "control.turn_rate_deg_s": "deg/s",
    "contact.stiffness_n_per_m": "N/m",
    "contact.damping_ratio": "1",
    "time_limit_s": "s",
    "record_hz": "Hz",
}


def _build(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(prefix or "config", f"expected an object, got {type(data).__name__}")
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
        else:
            kwargs[name] = _coerce(value, default, path)
    return cls(**kwargs)


def _coerce(value: Any, default: Any, path: str) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(path, f"expected true or false, got {value!r}")
        return value
    if isinstance(default, int):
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


def validate(config: RunConfig) -> None:
    """Raise :class:`ConfigError` naming the first field out of its bounds or choices."""
    for path, (low, high) in BOUNDS.items():
        value = _get(config, path)
        if not math.isfinite(value):
            raise ConfigError(path, f"must be a finite number, got {value!r}")
        if not low <= value <= high:
            unit = UNITS.get(path, "")
            raise ConfigError(path, f"must be in [{low}, {high}] {unit}, got {value!r}".strip())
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
