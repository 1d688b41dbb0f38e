"""The optimiser's results on disk, keyed by the config and the optimiser's version (the same
config gives the same answer, so it is computed once). Beside the planner's cache
(``BEAMSENSE_CACHE_DIR``); writes are atomic, an unreadable file is recomputed."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from planner.cache import cache_folder, write_atomic
from sim.config import RunConfig
from sim.optimal.search import OPTIMISER_VERSION, Optimum

_NOT_IN_KEY = ("strategy", "pace", "record_hz")  # do not change what the optimiser finds


def optimum_key(config: RunConfig) -> str:
    data = {k: v for k, v in config.to_dict().items() if k not in _NOT_IN_KEY}
    blob = json.dumps(data, sort_keys=True) + f"-v{OPTIMISER_VERSION}"
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def optimum_path(config: RunConfig, cache_dir: Path | None = None) -> Path:
    return cache_folder(cache_dir) / f"optimal-{optimum_key(config)}-v{OPTIMISER_VERSION}.json"


def load_optimum(config: RunConfig, cache_dir: Path | None = None) -> Optimum | None:
    """The stored optimum of ``config``, or None."""
    path = optimum_path(config, cache_dir)
    try:
        return Optimum.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def store_optimum(config: RunConfig, optimum: Optimum, cache_dir: Path | None = None) -> Path:
    path = optimum_path(config, cache_dir)
    write_atomic(path, lambda fh: json.dump(optimum.to_dict(), fh), binary=False)
    return path
