"""Expanding a sweep request into validated run configs (grid product, list, or named study).

Every value is checked with the same schema as a single run, so an error names the exact place:
``grid.beams.k1[2]: must be <= 5.0 N m/rad, got 7``.
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from app.errors import humane_errors
from app.schemas.run_config import CONFIG_PATHS, InvalidField, RunConfigIn, to_run_config
from app.schemas.sweeps import SweepCreate
from sim import studies
from sim.config import ConfigError, RunConfig


@dataclass(frozen=True)
class Expanded:
    configs: list[dict[str, Any]]
    varied: list[str]


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out |= flatten(value, f"{prefix}{key}.")
        else:
            out[prefix + key] = value
    return out


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    *parents, leaf = path.split(".")
    for part in parents:
        data = data[part]
    data[leaf] = value


def _varied(configs: list[dict[str, Any]]) -> list[str]:
    flat = [flatten(c) for c in configs]
    return [p for p in CONFIG_PATHS if len({repr(f.get(p)) for f in flat}) > 1]


def _check_cap(field: str, n: int, max_runs: int) -> None:
    if n > max_runs:
        raise InvalidField(field, f"the sweep would have {n} runs; the limit is {max_runs}")


def check_size(body: Any, *, max_runs: int) -> None:
    """The sweep's run count from the raw JSON, before any validation: a body of 100,000
    configs is refused in microseconds instead of being validated config by config first.
    Anything malformed is left to the schema, which reports it."""
    if not isinstance(body, dict):
        return
    configs, grid = body.get("configs"), body.get("grid")
    if isinstance(configs, list):
        _check_cap("configs", len(configs), max_runs)
    if isinstance(grid, dict):
        sizes = [len(v) for v in grid.values() if isinstance(v, list)]
        _check_cap("grid", math.prod(sizes), max_runs)


def expand(spec: SweepCreate, *, max_runs: int) -> Expanded:
    if spec.grid is not None:
        return _expand_grid(spec, max_runs)
    if spec.configs is not None:
        _check_cap("configs", len(spec.configs), max_runs)
        configs = [
            to_run_config(c, prefix=f"configs[{i}].").to_dict() for i, c in enumerate(spec.configs)
        ]
        return Expanded(configs, _varied(configs))
    return _expand_study(str(spec.study), max_runs)


def _expand_grid(spec: SweepCreate, max_runs: int) -> Expanded:
    grid = spec.grid or {}
    base = (spec.base or RunConfigIn()).model_dump()
    for key in grid:
        if key not in CONFIG_PATHS:
            raise InvalidField(f"grid.{key}", f"unknown config path; valid: {list(CONFIG_PATHS)}")
    _check_cap("grid", math.prod(len(v) for v in grid.values()), max_runs)
    for key, values in grid.items():
        for i, value in enumerate(values):
            trial = copy.deepcopy(base)
            _set_path(trial, key, value)
            try:
                RunConfigIn.model_validate(trial)
            except ValidationError as err:
                message = humane_errors(err.errors())[0]["message"]
                raise InvalidField(f"grid.{key}[{i}]", message) from err
    configs = []
    keys = list(grid)
    for n, combo in enumerate(itertools.product(*grid.values())):
        data = copy.deepcopy(base)
        for key, value in zip(keys, combo, strict=True):
            _set_path(data, key, value)
        try:
            configs.append(RunConfig.from_dict(data).to_dict())
        except ConfigError as err:
            where = ", ".join(f"{k}={v!r}" for k, v in zip(keys, combo, strict=True))
            raise InvalidField(err.field, f"{err.message} (grid run {n}: {where})") from err
    return Expanded(configs, keys)


def _expand_study(name: str, max_runs: int) -> Expanded:
    names = list(studies.study_names())
    if name not in names:
        raise InvalidField("study", f"unknown study {name!r}; valid: {names}")
    configs = [c.to_dict() for c in studies.study_configs(name)]
    _check_cap("study", len(configs), max_runs)
    for c in configs:  # studies are code, but their configs must still pass the bounds
        RunConfig.from_dict(c)
    return Expanded(configs, _varied(configs))
