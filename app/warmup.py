"""The planner cache's warm-up at start-up: no silent cold start.

On an empty cache the first force-feedback run would build the geometry grid and both critical
stiffnesses itself, seconds before it could go on. The service instead starts ``python -m
sim.warmup`` in a child process as it starts (the API process stays responsive), logs when it
starts and ends, and reports its state in ``GET /api/health`` (``warm``, ``planner_cache``). It
promises the child's files (``planner.cache.promise``) before the workers start, so a worker that
claims a force-feedback run meanwhile waits for them, even before the child has taken their
build locks, instead of building the same files again; its progress says so, naming the
builder (``BUILDER``, with which the child also signs its locks). On a warm cache it only reads
them.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from planner.cache import BUILDER_ENV, PROMISE_ENV, Promise, promise, withdraw
from sim.warmup import cache_files

log = logging.getLogger("beamsense")
BUILDER = "the start-up warm-up"  # as a run waiting for its build names it


class PlannerWarmup:
    """State of the start-up warm-up: ``status`` is "warming", "warm", "failed" or "off"."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.status = "off"
        self.held: list[str] = []
        self.error: str | None = None
        self.started: float | None = None
        self.wall_s: float | None = None
        self._process: subprocess.Popen[str] | None = None
        self._promise: Promise | None = None
        self._thread: threading.Thread | None = None

    @property
    def warm(self) -> bool:
        return self.status == "warm"

    @property
    def pid(self) -> int | None:
        """The child's process id, which is also its process group's."""
        return None if self._process is None else self._process.pid

    def start(self, *, nice: int = 0) -> None:
        """Start the child process, at niceness ``nice`` (the workers': it is batch work as
        they are, and a worker must not starve behind it), and a thread that waits for it."""
        try:
            promised = promise(cache_files(), builder=BUILDER)
        except OSError as exc:  # an unwritable cache: the child will say so; runs do not wait
            log.warning("planner cache: cannot promise the warm-up's files: %s", exc)
            promised = None
        with self._lock:
            self.status, self.started = "warming", time.perf_counter()
            self._promise = promised
            try:
                self._process = subprocess.Popen(
                    [sys.executable, "-m", "sim.warmup", "--nice", str(nice)],
                    # the child and its pool's process build what is promised, never wait on it
                    env={**os.environ, BUILDER_ENV: BUILDER, PROMISE_ENV: "1"},
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                    start_new_session=True,  # a group of its own, its pool's process with it
                    pass_fds=() if promised is None else (promised.fd,),  # the promise lives on
                )
            except BaseException:
                withdraw(promised)
                raise
        log.info("planner cache: warming in the background (geometry grid, critical stiffness)")
        self._thread = threading.Thread(target=self._wait, name="planner-warmup", daemon=True)
        self._thread.start()

    def _wait(self) -> None:
        assert self._process is not None and self.started is not None
        out, err = self._process.communicate()
        with self._lock:
            withdraw(self._promise)  # built, or it failed: a run that still needs a file builds it
            self.wall_s = time.perf_counter() - self.started
            if self._process.returncode == 0:
                self.status = "warm"
                self.held = [line for line in out.splitlines() if not line.startswith("warm in")]
            elif self.status != "off":
                self.status = "failed"
                self.error = (err.strip().splitlines() or [f"exit {self._process.returncode}"])[-1]
        if self.status == "warm":
            log.info("planner cache: warm after %.1f s (%s)", self.wall_s, "; ".join(self.held))
        elif self.status == "failed":
            log.error("planner cache: warm-up failed after %.1f s: %s", self.wall_s, self.error)

    def stop(self) -> None:
        """End the child process if it still runs (the service is stopping), and the process its
        pool spawned with it (the group's SIGTERM): a pool worker whose parent is terminated
        alone waits for work forever."""
        with self._lock:
            process = self._process
            if process is None or process.poll() is not None:
                return  # never started, or done (its pool shut down with it)
            self.status = "off"
            _signal_group(process, signal.SIGTERM)
            withdraw(self._promise)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:  # while it is unreaped, its group id is still its own
            _signal_group(process, signal.SIGKILL)
            process.wait()

    def describe(self) -> dict[str, Any]:
        with self._lock:
            return {
                "status": self.status,
                "held": list(self.held),
                "error": self.error,
                "wall_s": self.wall_s,
            }


def _signal_group(process: subprocess.Popen[str], sig: signal.Signals) -> None:
    """Send ``sig`` to the process group ``process`` leads, if any of it is left."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, sig)
