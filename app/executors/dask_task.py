"""The function a Dask worker runs: simulate one config, return what the job records.

It never touches the database (a cluster node may not reach it); cancellation arrives through a
``distributed.Event`` that the dispatcher sets when the job's cancel flag is raised. A run at
``pace = realtime`` publishes its live frames, batched every 0.1 s, into a ``distributed.Queue``
that the dispatcher drains into the viewer, as a local worker's frame queue is.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

from app.executors.execution import Throttled, run_attempt
from app.jobqueue import Claim, Completion
from sim.hooks import SIMULATING, Phase, RunHooks


def cancel_event_name(token: str) -> str:
    return f"beamsense-cancel-{token}"


def progress_variable_name(token: str) -> str:
    return f"beamsense-progress-{token}"


def frames_queue_name(token: str) -> str:
    return f"beamsense-frames-{token}"


FRAME_BATCH_S = 0.1  # s between frame batches: one scheduler round trip per batch, not per frame


class _FramePublisher:
    """hooks.frame for a Dask task: frames collected and put into the run's queue as one list
    every ``interval_s`` (best effort: a failed put drops that batch, never the run)."""

    def __init__(self, queue: Any, interval_s: float = FRAME_BATCH_S):
        self.queue = queue
        self.interval_s = interval_s
        self.pending: list[dict[str, Any]] = []
        self._next = time.monotonic() + interval_s

    def __call__(self, frame: dict[str, Any]) -> None:
        self.pending.append(frame)
        if time.monotonic() >= self._next:
            self.flush()

    def flush(self) -> None:
        self._next = time.monotonic() + self.interval_s
        if not self.pending:
            return
        batch, self.pending = self.pending, []
        with contextlib.suppress(Exception):
            self.queue.put(batch)


class _ProgressPublisher:
    """hooks.progress and hooks.phase for a Dask task: ``[t, fraction, phase, message]``,
    published at most once a second, and at once when the phase changes (a wait for the
    planner cache shows while it lasts)."""

    def __init__(self, variable: Any, interval_s: float = 1.0):
        self.variable = variable
        self.interval_s = interval_s
        self._next = 0.0
        self.t, self.fraction = 0.0, 0.0
        self.phase: tuple[Phase, str | None] = (SIMULATING, None)

    def __call__(self, t: float, fraction: float) -> None:
        self.t, self.fraction = float(t), float(fraction)
        if time.monotonic() >= self._next:
            self.publish()

    def set_phase(self, phase: Phase, message: str | None) -> None:
        self.phase = (phase, message)
        self.publish()

    def publish(self) -> None:
        self._next = time.monotonic() + self.interval_s
        with contextlib.suppress(Exception):  # progress is best effort
            self.variable.set([self.t, self.fraction, *self.phase])


def run_on_dask(claim: Claim, stream_frames: bool = False) -> Completion | None:
    """One attempt at ``claim`` (:func:`~app.executors.execution.run_attempt`, as a local
    worker makes it) with hooks that talk through the scheduler; None if it was cancelled.

    ``stream_frames``: the dispatcher holds the run's frame queue open and drains it (it has a
    viewer to feed)."""
    from distributed import Event, Queue, Variable

    config, token = claim.config, claim.token
    event = Event(cancel_event_name(token))
    frames = None
    if stream_frames and config.get("pace") == "realtime":
        with contextlib.suppress(Exception):  # no live frames is better than no run
            frames = _FramePublisher(Queue(frames_queue_name(token)))
    progress = _ProgressPublisher(Variable(progress_variable_name(token)))
    hooks = RunHooks(
        progress=progress,
        phase=progress.set_phase,
        cancelled=Throttled(event.is_set, interval_s=0.5),
        frame=frames,
    )
    try:
        return run_attempt(config, hooks, run_id=claim.job_id, created_at=claim.created_at)
    finally:
        if frames is not None:
            frames.flush()
            with contextlib.suppress(Exception):  # drop this side's reference to the queue
                frames.queue.close()
