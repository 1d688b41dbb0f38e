"""The API's run-config schema, generated from sim.config's dataclass tree and its tables.

Bounds come from ``sim.config.BOUNDS``, choices from ``CHOICES`` and units from ``UNITS``: nothing
numeric is restated here, so the API and the CLI cannot drift. Defaults are the dataclasses'.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, create_model

from sim.config import BOUNDS, CHOICES, UNITS, ConfigError, RunConfig
from sim.protocol import MAX_ROWS


class InvalidField(ValueError):
    """A request field failed a check beyond its own type and bounds (cross-field, sweep size)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def _reject_non_finite(value: Any) -> Any:
    # Python's JSON parser accepts the NaN / Infinity literals; JSON itself has no such numbers.
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"must be a finite number, got {value!r} (NaN and Infinity are rejected)")
    return value


def _integral(value: Any) -> Any:
    # JSON's integers include 338.0 (JSON Schema's "integer" does too): strict, not pedantic
    return int(value) if isinstance(value, float) and value.is_integer() else value


def _field_type(path: str, default: Any) -> Any:
    if path in CHOICES:
        return Literal[CHOICES[path]]
    if isinstance(default, bool):
        return Annotated[bool, Field(strict=True)]
    low_high = BOUNDS.get(path)
    limits: dict[str, Any] = {} if low_high is None else {"ge": low_high[0], "le": low_high[1]}
    if isinstance(default, int):
        return Annotated[int, Field(strict=True, **limits), BeforeValidator(_integral)]
    if isinstance(default, float):
        return Annotated[
            float,
            Field(strict=True, allow_inf_nan=False, **limits),
            BeforeValidator(_reject_non_finite),  # wraps the bounds check, so it runs first
        ]
    return Annotated[str, Field(strict=True, max_length=200)]


def _description(path: str) -> str | None:
    parts = []
    if path in BOUNDS:
        low, high = BOUNDS[path]
        parts.append(f"in [{low}, {high}]")
    if path in UNITS:
        parts.append(UNITS[path])
    if path in CHOICES:
        parts.append("one of " + ", ".join(CHOICES[path]))
    return " ".join(parts) or None


def _model_for(cls: type, prefix: str) -> type[BaseModel]:
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        path = f"{prefix}{f.name}"
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(default):
            sub = _model_for(type(default), f"{path}.")
            fields[f.name] = (sub, Field(default_factory=sub))
        elif "item" in f.metadata:
            item = _model_for(f.metadata["item"], f"{path}.")
            fields[f.name] = (
                list[item],  # type: ignore[valid-type]
                Field(default_factory=list, max_length=MAX_ROWS, description=f.metadata["help"]),
            )
        else:
            fields[f.name] = (
                _field_type(path, default),
                Field(default, description=_description(path)),
            )
    name = cls.__name__ + "In"
    doc = f"The {prefix.rstrip('.') or 'run'} part of a run config (sim.config.{cls.__name__})."
    return create_model(name, __config__=ConfigDict(extra="forbid"), __doc__=doc, **fields)


# The model is generated when this module is imported, so a type checker cannot see its fields:
# to it, the model is the BaseModel it derives from (FastAPI reads the generated one).
if TYPE_CHECKING:
    RunConfigIn = BaseModel
else:
    RunConfigIn = _model_for(RunConfig, "")


def _leaf_paths(cls: type, prefix: str = "") -> list[str]:
    paths = []
    for f in dataclasses.fields(cls):
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(default):
            paths += _leaf_paths(type(default), f"{prefix}{f.name}.")
        else:
            paths.append(prefix + f.name)
    return paths


CONFIG_PATHS: tuple[str, ...] = tuple(_leaf_paths(RunConfig))  # every settable dotted path


def to_run_config(model: BaseModel, *, prefix: str = "") -> RunConfig:
    """The validated dataclass for a parsed config; cross-field checks raise InvalidField."""
    try:
        return RunConfig.from_dict(model.model_dump())
    except ConfigError as err:
        raise InvalidField(prefix + err.field, err.message) from err


def unit_for(field: str) -> str:
    """The unit of a (possibly prefixed, e.g. ``configs[3].beams.k1``) config field path."""
    for path, unit in UNITS.items():
        if field == path or field.endswith("." + path):
            return unit
    return ""
