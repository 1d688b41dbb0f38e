"""The planner's only I/O: an on-disk npz cache of the k-independent geometry grid.

Keyed by :meth:`planner.params.Geometry.key` and :meth:`planner.geometry.GridSpec.key` (and a
format version), so a change of body, beams or grid never reads a stale file. Writes are atomic
(temporary file, then rename), so concurrent workers never read a half-written file; a file that
fails to load is rebuilt.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from planner.geometry import (
    DEFAULT_DIRECTIONS,
    DEFAULT_GEOMETRY,
    DEFAULT_GRID,
    GeometryGrid,
    GridSpec,
    build_geometry_grid,
)
from planner.params import Geometry

FORMAT_VERSION = 1
CACHE_ENV = "BEAMSENSE_CACHE_DIR"
_ARRAYS = ("z_com", "theta_push", "cut", "in_reach")


def default_cache_dir() -> Path:
    """$BEAMSENSE_CACHE_DIR if set, else ~/.cache/beamsense."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "beamsense"


_LOADED: dict[tuple, GeometryGrid] = {}  # grids loaded in this process, oldest first
_LOADED_MAX = 4


def cached_geometry_grid(
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    *,
    cache_dir: str | os.PathLike[str] | None = None,
    n_directions: int = DEFAULT_DIRECTIONS,
) -> GeometryGrid:
    """Load the geometry grid from the cache, or build it and store it there.

    ``cache_dir`` defaults to :func:`default_cache_dir`. Returns the same arrays as
    :func:`planner.geometry.build_geometry_grid` with ``geometry`` attached (the masses that eq 6
    needs are not part of the key, so one file serves every mass).
    """
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    name = f"geometry-{geometry.key()}-{grid.key()}-d{n_directions}-v{FORMAT_VERSION}.npz"
    path = folder / name
    if path.exists():
        # Loaded before in this process, from the file as it is now: reuse it (a force-feedback
        # run plans once, but a worker runs many; the load and its derived terms take ~0.1 s).
        stat = path.stat()
        memo_key = (path, stat.st_mtime_ns, stat.st_size, geometry)
        if memo_key in _LOADED:
            return _LOADED[memo_key]
        try:
            with np.load(path) as data:
                arrays = {k: data[k] for k in _ARRAYS}
            loaded = GeometryGrid(geometry=geometry, grid=grid, **arrays)
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            pass  # unreadable or wrong shape: rebuild below and overwrite
        else:
            if len(_LOADED) >= _LOADED_MAX:
                _LOADED.pop(next(iter(_LOADED)))
            _LOADED[memo_key] = loaded
            return loaded
    built = build_geometry_grid(geometry=geometry, grid=grid, n_directions=n_directions)
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **{k: getattr(built, k) for k in _ARRAYS})
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return built


def cached_critical_stiffness(
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    *,
    cache_dir: str | os.PathLike[str] | None = None,
    pace: tuple[float, float] | None = None,
) -> dict:
    """:func:`planner.critical.numeric_critical_stiffness` (about 10 s) stored as JSON beside the
    geometry grid, keyed by the *whole* geometry (masses included: eq 6 weighs them) and the grid,
    and with a ``pace`` (the damping-aware cost) by the pace and the beams' damping too.
    Returns the :meth:`CriticalStiffness.to_dict` record."""
    import dataclasses
    import hashlib
    import json

    from planner.critical import numeric_critical_stiffness

    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    params = dataclasses.asdict(geometry)
    for per_run in ("k1", "k2"):  # a run's stiffness is what k0 is compared with
        params["beams"].pop(per_run)
    if pace is None:
        params["beams"].pop("damping")  # the quasi-static cost does not see it
    else:
        params["pace"] = [float(v) for v in pace]
    blob = json.dumps(params, sort_keys=True) + grid.key()
    key = hashlib.sha256(blob.encode()).hexdigest()[:16]
    path = folder / f"critical-{key}-v{FORMAT_VERSION}.json"
    if path.exists():
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            pass  # unreadable: recompute and overwrite
    record = numeric_critical_stiffness(
        geometry, grid=grid, cache_dir=cache_dir, pace=pace
    ).to_dict()
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(record, fh)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return record
