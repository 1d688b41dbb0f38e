"""The planner's only I/O: an on-disk cache of what does not depend on a run's stiffness.

Two kinds of file, both keyed by what they depend on (and a format version each), so a change of body,
beams, grid or cost never reads a stale file:

- the geometry grid (:func:`cached_geometry_grid`, npz), keyed by
  :meth:`planner.params.Geometry.key` and :meth:`planner.geometry.GridSpec.key`;
- the critical stiffness (:func:`cached_critical_stiffness`, JSON), keyed by the whole geometry
  (masses included: eq 6 weighs them) and the grid, and with a pace by the pace and the beams'
  damping too.

Writes are atomic (temporary file, then rename), so concurrent workers never read a half-written
file; a file that fails to load is rebuilt. A build holds an exclusive lock on a file of its own
(in ``locks/``), so processes that need the same missing file at once (a reproduction's workers, the
service warming up while a worker claims a run) build it once: the others wait for the lock and
then read what the first wrote. The holder writes its name into the lock file
(``$BEAMSENSE_CACHE_BUILDER``, e.g. "the start-up warm-up"), and within :func:`reporting` a
caller is told when it waits for another's build (and whose) or builds a file itself, so it can
say why it stands still instead of freezing silently. A process that will build files soon, but
has yet to take their locks (the service's warm-up, started as the service starts, while a
worker may claim a run at once), can promise them (:func:`promise`): until they are there, or
it has ended, a process that needs one waits for it as for a lock. Within a process, a loaded
grid is kept (keyed by the file's identity), so a worker that plans many runs reads it once:
this module is the one holder of geometry grids, for the strategies, the API and the viewer
alike.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import tempfile
import threading
import time
import zipfile
from collections.abc import Callable, Iterator, Sequence
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import numpy as np

from planner.critical import CriticalStiffness, critical_stiffness
from planner.geometry import (
    DEFAULT_DIRECTIONS,
    DEFAULT_GEOMETRY,
    DEFAULT_GRID,
    ChunkMap,
    GeometryGrid,
    GridSpec,
    build_geometry_grid,
)
from planner.params import Geometry

GRID_FORMAT = 1  # bump when the grid file changes shape
CRITICAL_FORMAT = 3  # bump when the critical-stiffness record changes shape or value
CACHE_ENV = "BEAMSENSE_CACHE_DIR"
BUILDER_ENV = "BEAMSENSE_CACHE_BUILDER"  # who builds, as the processes waiting for it name it
PROMISE_ENV = "BEAMSENSE_CACHE_PROMISE"  # set in a promised builder's processes: they never wait
_PROMISE_POLL_S = 0.1  # how often a process waiting on a promise looks again
_ARRAYS = ("z_com", "theta_push", "cut", "in_reach")
_LOADED_MAX = 4  # grids kept per process, oldest dropped first

_loaded: dict[tuple[Any, ...], GeometryGrid] = {}
_loaded_lock = threading.Lock()

PathLike = str | os.PathLike[str]


def default_cache_dir() -> Path:
    """$BEAMSENSE_CACHE_DIR if set, else ~/.cache/beamsense."""
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "beamsense"


def cache_folder(cache_dir: PathLike | None) -> Path:
    return Path(cache_dir) if cache_dir is not None else default_cache_dir()


def write_atomic(path: Path, write: Any, *, binary: bool) -> None:
    """Write through ``write(file)`` into a temporary file beside ``path``, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    try:
        with os.fdopen(fd, "wb" if binary else "w") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


BuildReport = Callable[[str | None, str, str | None], None]
_report: ContextVar[BuildReport | None] = ContextVar("planner_cache_report", default=None)


@contextlib.contextmanager
def reporting(report: BuildReport) -> Iterator[None]:
    """Within the block (this thread's context), call ``report(activity, what, builder)`` when
    a missing cache file (``what``: "geometry grid", "critical stiffness") makes this process
    wait for another's build of it (activity "waiting", ``builder`` the name the holder wrote,
    None if it wrote none) or build it itself ("building"), and ``report(None, what, None)``
    once that is over: a caller can say why it stands still, for seconds, on a cold cache."""
    token = _report.set(report)
    try:
        yield
    finally:
        _report.reset(token)


@contextlib.contextmanager
def build_lock(path: Path, what: str = "file") -> Iterator[None]:
    """Hold an exclusive lock on ``path``'s lock file (``locks/<name>.lock`` beside it) while
    building it, with this process's name (``$BEAMSENSE_CACHE_BUILDER``, else its pid) in the
    lock file meanwhile; a wait for the lock and the build are reported (:func:`reporting`).
    First, while a promise of ``path`` stands, it waits for that (:func:`await_promise`), as
    for a lock not yet taken."""
    await_promise(path, what)
    folder = path.parent / "locks"
    folder.mkdir(parents=True, exist_ok=True)
    report = _report.get()
    reported = False
    with open(folder / (path.name + ".lock"), "a+") as lock:
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # another process builds it
            if report is not None:
                lock.seek(0)
                report("waiting", what, lock.read().strip() or None)
                reported = True
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        try:
            lock.truncate(0)
            lock.write(os.environ.get(BUILDER_ENV) or f"process {os.getpid()}")
            lock.flush()
            if report is not None and not path.exists():
                report("building", what, None)
                reported = True
            yield
        finally:
            lock.truncate(0)
            fcntl.flock(lock.fileno(), fcntl.LOCK_UN)
            if reported and report is not None:
                report(None, what, None)


@dataclasses.dataclass
class Promise:
    """A :func:`promise` of cache files: its file, and the descriptor whose lock on it says that
    the promise stands (-1 once :func:`withdraw` has closed it)."""

    path: Path
    fd: int


def promise(paths: Sequence[Path], *, builder: str) -> Promise | None:
    """Say that ``builder`` will build ``paths`` (files of one cache folder) soon: until a file is
    there, or the promise has ended, a process that needs it waits (:func:`await_promise`)
    instead of building it too. Only the missing files are promised; None if none is.

    The promise stands while its file (``locks/promise-<random>.json``) is locked, by this
    process and by every process that is handed ``Promise.fd`` (the builder's:
    ``subprocess.Popen(pass_fds=...)``), so it ends with :func:`withdraw` or when they have all
    exited, however they end: a killed service leaves no promise that a reused pid could keep
    alive. The builder's processes carry ``$BEAMSENSE_CACHE_PROMISE`` and never wait on a
    promise, their own or another builder's: between builders, the build locks decide."""
    missing = [p for p in paths if not p.exists()]
    if not missing:
        return None
    folder = missing[0].parent / "locks"
    folder.mkdir(parents=True, exist_ok=True)
    record = {"builder": builder, "pid": os.getpid(), "files": [p.name for p in missing]}
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".promise-", suffix=".json")
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # before the file has its name: never seen unlocked
        os.write(fd, json.dumps(record).encode())
        path = folder / f"promise-{Path(tmp).stem.removeprefix('.promise-')}.json"
        os.replace(tmp, path)
    except BaseException:
        os.close(fd)
        Path(tmp).unlink(missing_ok=True)
        raise
    return Promise(path=path, fd=fd)


def withdraw(promised: Promise | None) -> None:
    """End a :func:`promise` (its builder has ended), as far as this process holds it; again,
    it does nothing."""
    if promised is None or promised.fd < 0:
        return
    fd, promised.fd = promised.fd, -1
    with contextlib.suppress(OSError):
        promised.path.unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        os.close(fd)


def await_promise(path: Path, what: str) -> None:
    """While a promise of ``path`` stands and it is not there yet, wait, reported as a wait
    for that promise's builder (:func:`reporting`). A builder's process does not wait."""
    builder = _promised_by(path)
    if builder is None or path.exists():
        return
    report = _report.get()
    if report is not None:
        report("waiting", what, builder)
    try:
        while not path.exists() and _promised_by(path) is not None:
            time.sleep(_PROMISE_POLL_S)
    finally:
        if report is not None:
            report(None, what, None)


def _promised_by(path: Path) -> str | None:
    """The builder of a standing promise of ``path``, None if there is none or this process
    builds for a promise. A promise file that nobody holds locked is stale and removed."""
    if os.environ.get(PROMISE_ENV):
        return None
    for file in sorted((path.parent / "locks").glob("promise-*.json")):
        try:
            with open(file, "rb") as fh:
                record = json.loads(fh.read())
                if path.name not in record["files"]:
                    continue
                try:
                    fcntl.flock(fh.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
                except BlockingIOError:  # held: the promise stands
                    return str(record.get("builder") or "another process")
            file.unlink(missing_ok=True)  # nobody holds it: its builders have all ended
        except (OSError, ValueError, KeyError, TypeError):
            continue  # gone meanwhile, or not a promise
    return None


def geometry_grid_path(
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    *,
    cache_dir: PathLike | None = None,
    n_directions: int = DEFAULT_DIRECTIONS,
) -> Path:
    """Where :func:`cached_geometry_grid` keeps the grid of ``geometry``."""
    name = f"geometry-{geometry.key()}-{grid.key()}-d{n_directions}-v{GRID_FORMAT}.npz"
    return cache_folder(cache_dir) / name


def cached_geometry_grid(
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    *,
    cache_dir: PathLike | None = None,
    n_directions: int = DEFAULT_DIRECTIONS,
    map_chunks: ChunkMap | None = None,
) -> GeometryGrid:
    """The geometry grid of ``geometry``: kept in this process, else loaded from the cache, else
    built (:func:`planner.geometry.build_geometry_grid`, a few seconds; ``map_chunks`` as
    there, e.g. to share the build between processes) and stored there.

    The same arrays as a fresh build, with ``geometry`` attached (the masses that eq 6 needs are
    not part of the key, so one file serves every mass). Thread-safe.
    """
    path = geometry_grid_path(geometry, grid, cache_dir=cache_dir, n_directions=n_directions)
    with _loaded_lock:
        loaded = _load_grid(path, geometry, grid)
        if loaded is not None:
            return loaded
        with build_lock(path, "geometry grid"):
            loaded = _load_grid(path, geometry, grid)  # built by another process meanwhile
            if loaded is not None:
                return loaded
            built = build_geometry_grid(
                geometry=geometry, grid=grid, n_directions=n_directions, map_chunks=map_chunks
            )
            arrays = {k: getattr(built, k) for k in _ARRAYS}
            write_atomic(path, lambda fh: np.savez(fh, **arrays), binary=True)
            return built


def _load_grid(path: Path, geometry: Geometry, grid: GridSpec) -> GeometryGrid | None:
    """The grid in ``path`` (kept in this process once read), or None if absent or unreadable."""
    if not path.exists():
        return None
    stat = path.stat()
    memo_key = (path, stat.st_mtime_ns, stat.st_size, geometry)
    if memo_key in _loaded:
        return _loaded[memo_key]
    try:
        with np.load(path) as data:
            arrays = {k: data[k] for k in _ARRAYS}
        loaded = GeometryGrid(geometry=geometry, grid=grid, **arrays)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None  # unreadable or wrong shape: rebuilt and overwritten
    if len(_loaded) >= _LOADED_MAX:
        _loaded.pop(next(iter(_loaded)))
    _loaded[memo_key] = loaded
    return loaded


def critical_stiffness_path(
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    *,
    cache_dir: PathLike | None = None,
    pace: tuple[float, float] | None = None,
) -> Path:
    """Where :func:`cached_critical_stiffness` keeps the k0 of ``geometry`` on a cost."""
    params = dataclasses.asdict(geometry)
    for per_run in ("k1", "k2"):  # a run's stiffness is what k0 is compared with
        params["beams"].pop(per_run)
    if pace is None:
        params["beams"].pop("damping")  # the quasi-static cost does not see it
    else:
        params["pace"] = [float(v) for v in pace]
    blob = json.dumps(params, sort_keys=True) + grid.key()
    key = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return cache_folder(cache_dir) / f"critical-{key}-v{CRITICAL_FORMAT}.json"


def _critical_from_json(data: dict[str, Any]) -> CriticalStiffness:
    fields = dict(data)
    for name in ("bracket", "start", "pace"):
        if fields.get(name) is not None:
            fields[name] = tuple(float(v) for v in fields[name])
    return CriticalStiffness(**fields)


def cached_critical_stiffness(
    geometry: Geometry = DEFAULT_GEOMETRY,
    grid: GridSpec = DEFAULT_GRID,
    *,
    cache_dir: PathLike | None = None,
    pace: tuple[float, float] | None = None,
) -> CriticalStiffness:
    """:func:`planner.critical.critical_stiffness` on the cached geometry grid (many A* searches
    the first time), stored beside it (module docstring); ``pace`` selects the damping-aware cost."""
    path = critical_stiffness_path(geometry, grid, cache_dir=cache_dir, pace=pace)
    found = _load_critical(path)
    if found is not None:
        return found
    grid_ = cached_geometry_grid(geometry, grid, cache_dir=cache_dir)
    with build_lock(path, "critical stiffness"):
        found = _load_critical(path)  # computed by another process meanwhile
        if found is not None:
            return found
        result = critical_stiffness(grid_, pace=pace)
        record = dataclasses.asdict(result)
        write_atomic(path, lambda fh: json.dump(record, fh), binary=False)
        return result


def _load_critical(path: Path) -> CriticalStiffness | None:
    if not path.exists():
        return None
    try:
        return _critical_from_json(json.loads(path.read_text()))
    except (OSError, ValueError, TypeError):
        return None  # unreadable or another shape: recomputed and overwritten
