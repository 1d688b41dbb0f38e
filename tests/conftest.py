"""Suite-wide settings.

- Property tests are derandomized under CI, so a CI run is reproducible (locally they keep
  exploring new examples).
- The planner's cache is a fresh directory per test session (``BEAMSENSE_CACHE_DIR``, inherited by
  the servers and workers the tests start), so a changed algorithm can never pass on files an
  older one wrote. The session warms it first, as the service image does, and records what that
  took, so the warm-up is itself checked (``test_warm_caches_holds_what_a_run_reads``).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import settings

from planner.cache import CACHE_ENV

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@dataclass(frozen=True)
class CacheWarmUp:
    folder: Path
    before: list[str]  # files in the cache directory before the warm-up
    after: list[str]
    held: list[str]  # what warm_caches() says it holds
    seconds: float


def pytest_configure(config: pytest.Config) -> None:
    folder = tempfile.mkdtemp(prefix="beamsense-test-cache-")
    config.stash[_CACHE_KEY] = (folder, os.environ.get(CACHE_ENV))
    os.environ[CACHE_ENV] = folder


def pytest_unconfigure(config: pytest.Config) -> None:
    folder, previous = config.stash[_CACHE_KEY]
    shutil.rmtree(folder, ignore_errors=True)
    if previous is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = previous


_CACHE_KEY = pytest.StashKey[tuple[str, "str | None"]]()


NEEDS_WARM_CACHE = ("sim", "app", "browser")  # test folders that run strategies or servers


@pytest.fixture(scope="session")
def planner_cache() -> CacheWarmUp:
    """The session's cache directory, warmed (module docstring)."""
    from sim.warmup import warm_caches

    folder = Path(os.environ[CACHE_ENV])
    before = sorted(os.listdir(folder))
    t0 = time.perf_counter()
    held = warm_caches()
    return CacheWarmUp(
        folder=folder,
        before=before,
        after=sorted(os.listdir(folder)),
        held=held,
        seconds=time.perf_counter() - t0,
    )


@pytest.fixture(scope="session", autouse=True)
def _warm_before_strategies_and_servers(request: pytest.FixtureRequest) -> None:
    """Warm the cache first in a session that runs strategies or servers (a cold cache would
    stall a realtime run); a session of pure planner tests does not pay for it."""
    here = Path(__file__).parent
    folders = {Path(item.path).relative_to(here).parts[0] for item in request.session.items}
    if folders & set(NEEDS_WARM_CACHE):
        request.getfixturevalue("planner_cache")
