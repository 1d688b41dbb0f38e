"""A local worker process: claim a job, run it with a heartbeat thread, record the end, repeat.

Runs in a 'spawn'ed child of the API process. It survives any failure of a simulation (recorded
as the job's failure) and stops when asked (its job is released back to the queue) or when its
parent dies.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.db import Database
from app.executors.execution import Throttled, cancelled_completion, run_attempt
from app.jobqueue import (
    Claim,
    Completion,
    cancel_requested,
    claim,
    complete,
    heartbeat,
    release,
    should_stop,
)
from planner.cache import BUILDER_ENV
from sim.hooks import SIMULATING, Phase, RunHooks

log = logging.getLogger("beamsense.worker")


@dataclass(frozen=True)
class WorkerSpec:
    database_url: str
    name: str
    lease_s: float
    heartbeat_s: float
    poll_s: float
    parent_pid: int
    nice: int = 10


class Heartbeat(threading.Thread):
    """Extends the lease and writes progress every ``interval_s``, and at once when the run's
    phase changes (a wait for the planner cache shows while it lasts, however short the
    beat); sets ``lost`` if fenced out."""

    def __init__(self, db: Database, job: Claim, *, lease_s: float, interval_s: float):
        super().__init__(name=f"heartbeat-{job.job_id[:8]}", daemon=True)
        self.db, self.job, self.lease_s, self.interval_s = db, job, lease_s, interval_s
        self.progress_s = 0.0
        self.progress_fraction = 0.0
        self.phase: tuple[Phase, str | None] = (SIMULATING, None)  # one attribute: never torn
        self.lost = threading.Event()
        self._done = threading.Event()
        self._wake = threading.Event()

    def set_phase(self, phase: Phase, message: str | None) -> None:
        self.phase = (phase, message)
        self._wake.set()

    def run(self) -> None:
        while True:
            self._wake.wait(self.interval_s)
            self._wake.clear()
            if self._done.is_set():
                return
            phase, message = self.phase
            try:
                with self.db.transaction() as session:
                    ok = heartbeat(
                        session,
                        self.job,
                        lease_s=self.lease_s,
                        progress_s=self.progress_s,
                        progress_fraction=self.progress_fraction,
                        phase=phase,
                        message=message,
                    )
            except Exception:  # a busy database: the lease outlives a few missed beats
                log.exception("heartbeat failed for job %s", self.job.job_id)
                continue
            if not ok:
                self.lost.set()
                return

    def stop(self) -> None:
        self._done.set()
        self._wake.set()
        self.join(timeout=5)


class Worker:
    def __init__(self, spec: WorkerSpec, *, stop: Any, wake: Any | None, frames: Any):
        self.spec = spec
        self.stop_event = stop
        self.wake = wake
        self.frames = frames
        self.name = f"{spec.name}:{os.getpid()}"
        self.db = Database.connect(spec.database_url, synchronous="NORMAL")
        self.terminated = threading.Event()  # SIGTERM received

    def stopping(self) -> bool:
        return (
            self.stop_event.is_set()
            or self.terminated.is_set()
            or os.getppid() != self.spec.parent_pid
        )

    def on_sigterm(self, signum: int, frame: object) -> None:
        """The first SIGTERM stops the worker as the executor's stop does: its running job is
        handed back at the run's next poll. A second one forces (the default action)."""
        if self.terminated.is_set():
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
        self.terminated.set()

    def serve_forever(self) -> None:
        try:
            while not self.stopping():
                job = self.claim_next()
                if job is None:
                    self.idle()
                else:
                    self.execute(job)
        finally:
            self.db.dispose()

    def claim_next(self) -> Claim | None:
        try:
            with self.db.transaction() as session:
                return claim(session, worker=self.name, lease_s=self.spec.lease_s)
        except Exception:
            log.exception("claim failed")
            return None

    def idle(self) -> None:
        """Sleep until poll_s passes, new work is announced, or we are asked to stop."""
        seen = self.wake.value if self.wake is not None else 0
        deadline = time.monotonic() + self.spec.poll_s
        while time.monotonic() < deadline and not self.stopping():
            if self.wake is not None and self.wake.value != seen:
                return
            time.sleep(0.02)

    def execute(self, job: Claim) -> None:
        beat = Heartbeat(self.db, job, lease_s=self.spec.lease_s, interval_s=self.spec.heartbeat_s)
        beat.start()

        def told_to_stop() -> bool:
            if self.stopping() or beat.lost.is_set():
                return True
            with self.db.read() as session:
                return should_stop(session, job)

        def progress(t: float, fraction: float) -> None:
            beat.progress_s, beat.progress_fraction = t, fraction

        def phase(name: Phase, message: str | None) -> None:
            if message is not None:
                log.info("run %s: %s", job.job_id, message)
            beat.set_phase(name, message)

        hooks = RunHooks(
            progress=progress,
            phase=phase,
            cancelled=Throttled(told_to_stop),
            frame=self.frame_sender(job) if job.config.get("pace") == "realtime" else None,
        )
        try:
            outcome = run_attempt(job.config, hooks, run_id=job.job_id, created_at=job.created_at)
        finally:
            beat.stop()
        self.record(job, outcome)

    def record(self, job: Claim, outcome: Completion | None) -> None:
        """Record the attempt's end; ``outcome`` None (the run was stopped) is a cancellation,
        or a hand-back to the queue when this worker is stopping and nobody cancelled."""
        for delay in (0.0, 0.5, 2.0):  # ride out a briefly locked database
            time.sleep(delay)
            try:
                with self.db.transaction() as session:
                    if outcome is not None:
                        complete(session, job, outcome)
                    elif self.stopping() and not self.cancel_requested(job):
                        release(session, job)
                    else:
                        complete(session, job, cancelled_completion())
                return
            except Exception:
                log.exception("recording job %s failed", job.job_id)

    def cancel_requested(self, job: Claim) -> bool:
        with self.db.read() as session:
            return cancel_requested(session, job.job_id)

    def frame_sender(self, job: Claim) -> Callable[[dict[str, Any]], None] | None:
        frames = self.frames
        if frames is None:
            return None

        def send(frame: dict[str, Any]) -> None:
            # Full: the viewer is behind, so drop the frame rather than slow the simulation.
            with contextlib.suppress(queue.Full, ValueError, OSError):
                frames.put_nowait((job.job_id, frame))

        return send


def worker_main(spec: WorkerSpec, stop: Any, wake: Any, frames: Any) -> None:
    """Entry point of a spawned worker process."""
    # One simulation per core: keep BLAS from oversubscribing.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    # Simulations are batch work: let the API process (same cores) answer requests first.
    if spec.nice:
        with contextlib.suppress(OSError):
            os.nice(spec.nice)
    # Ctrl-C in `make serve` reaches the whole process group: the API process shuts the pool down
    # (setting `stop`, so a running job is handed back), so a worker must not die mid-write here.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    worker = Worker(spec, stop=stop, wake=wake, frames=frames)
    os.environ[BUILDER_ENV] = f"worker {worker.name}"  # how a run waiting for its build names it
    # SIGTERM to the group (systemd, Kubernetes, kill -TERM -PGID) reaches the workers too: each
    # hands its job back and exits, as when the API process stops the pool.
    signal.signal(signal.SIGTERM, worker.on_sigterm)
    worker.serve_forever()
