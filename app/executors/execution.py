"""One attempt at a claimed job: simulate its config and say what the job records.

The local worker processes and the Dask task both call :func:`run_attempt` with their own hooks
(how cancellation, progress and live frames travel differs), so both map a run's end to a
:class:`~app.jobqueue.Completion` the same way (docs/queue.md).
"""

from __future__ import annotations

import gzip
import logging
import math
import time
import traceback
from collections.abc import Callable
from typing import Any

import pydantic_core

from app.jobqueue import Completion
from app.models import AttemptOutcome, JobStatus
from app.schemas.common import iso
from sim.config import RunConfig
from sim.hooks import RunCancelled, RunHooks
from sim.result import RunResult

log = logging.getLogger("beamsense.execution")


def run_attempt(
    config: dict[str, Any], hooks: RunHooks, *, run_id: str, created_at: float | None = None
) -> Completion | None:
    """Simulate ``config`` (a stored job config) with ``hooks`` for job ``run_id`` (accepted at
    Unix time ``created_at``), which the result records.

    Returns what the job records: succeeded, or failed with the reason when the run diverged or
    raised (deterministic, so not retried). Returns None when ``hooks.cancelled`` stopped the run:
    whether that was a cancellation or a hand-back at shutdown is the caller's to decide.
    """
    # Imported here: the API process imports this module for its executors but never simulates.
    from sim.run import simulate

    try:
        result = simulate(RunConfig.from_dict(config), hooks=hooks)
    except RunCancelled:
        return None
    except Exception as exc:  # a broken simulation fails its job, never the worker
        log.exception("run %s raised", run_id)
        return completion_for_error(exc)
    result.run_id = run_id
    result.created_at = None if created_at is None else iso(created_at).isoformat()
    try:
        return completion_for(result)
    except Exception as exc:  # an unserialisable result fails its job, never the worker
        log.exception("run %s: recording its result raised", run_id)
        return completion_for_error(exc)


def finite(obj: Any) -> Any:
    """A copy with NaN/inf floats as None, so the stored JSON is standard JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


# gzip's fastest level: the worker encodes every result it stores, and higher levels shrink the
# rounded JSON little more for several times the time (bench/result_size.py prints both).
RESULT_GZIP_LEVEL = 1


def encode_result(result_json: dict[str, Any]) -> tuple[bytes, int]:
    """Result JSON -> (gzip bytes, uncompressed size). NaN and infinities are stored as null (as
    :func:`finite` does), so the stored JSON is standard JSON.

    Encoded by pydantic-core's serializer: the worker encodes every result, and for tens of
    thousands of floats the standard library's encoder takes many times longer
    (``bench/result_size.py`` prints both); the text parses to the same values. (It would also
    encode what ``json.dumps`` refuses, such as datetimes, sets or bytes; a result's JSON
    holds only JSON's types.)"""
    raw = pydantic_core.to_json(result_json, inf_nan_mode="null")
    return gzip.compress(raw, compresslevel=RESULT_GZIP_LEVEL, mtime=0), len(raw)


def completion_for(result: RunResult) -> Completion:
    """A RunResult -> what the job records. A diverged run (outcome "failed") fails the job."""
    summary = finite(result.summary())
    blob, size = encode_result(result.to_json())
    if result.outcome == "failed":
        return Completion(
            status=JobStatus.failed,
            outcome=AttemptOutcome.failed,
            error=f"simulation failed: {result.reason}",
            summary=summary,
            result_gzip=blob,
            result_size=size,
        )
    return Completion(
        status=JobStatus.succeeded,
        outcome=AttemptOutcome.succeeded,
        summary=summary,
        result_gzip=blob,
        result_size=size,
    )


def completion_for_error(exc: BaseException) -> Completion:
    """The run raised: record the error (deterministic, so not retried)."""
    tail = "".join(traceback.format_exception(exc, limit=-4))[-4000:]
    return Completion(
        status=JobStatus.failed,
        outcome=AttemptOutcome.failed,
        error=f"{type(exc).__name__}: {exc}\n{tail}",
    )


def cancelled_completion() -> Completion:
    return Completion(
        status=JobStatus.cancelled, outcome=AttemptOutcome.cancelled, error="cancelled"
    )


class Throttled:
    """Call ``check`` at most every ``interval_s`` of wall time; remember the last answer.

    hooks.cancelled is polled every 0.1 s of *simulated* time, which in fast pace is far more
    often than the database needs to be asked."""

    def __init__(self, check: Callable[[], bool], interval_s: float = 0.25):
        self.check = check
        self.interval_s = interval_s
        self._next = 0.0
        self._answer = False

    def __call__(self) -> bool:
        now = time.monotonic()
        if not self._answer and now >= self._next:
            self._next = now + self.interval_s
            self._answer = bool(self.check())
        return self._answer
